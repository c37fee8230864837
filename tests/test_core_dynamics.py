"""The C++ learning dynamics against the NumPy reference, and their classic convergence results."""

from __future__ import annotations

import numpy as np
import pytest

from pcpg import _core
from pcpg.testing.reference import ReferencePool

GAINS = dict(gamma=8.0, mu=1.0, epsilon=0.9, eta=0.5, tau=2.0)
INTEGRATORS = {"euler": _core.Integrator.EULER, "rk4": _core.Integrator.RK4}


def classic(t):
    return 0.8 * np.sin(15 * t) + np.cos(30 * t) - 1.4 * np.sin(45 * t)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("oscillators", [[1], [3], [7], [4, 2, 5]])
def test_core_matches_numpy_reference_step_by_step(integrator, oscillators):
    rng = np.random.default_rng(len(oscillators) * 10 + sum(oscillators))
    C = len(oscillators)
    ref_channel = C - 1
    core = _core.Learner(oscillators, _core.LearningGains(**GAINS), INTEGRATORS[integrator], ref_channel)
    ref = ReferencePool(oscillators, GAINS, ref_channel)
    n = sum(oscillators)
    state = dict(x=rng.normal(size=n), y=rng.normal(size=n), w=rng.uniform(5, 40, n), a=rng.normal(size=n) * 0.3,
                 p=rng.uniform(-3, 3, n), c=rng.normal(size=C) * 0.1)
    state["p"][ref.ref] = 0.0
    core.set_state(state["x"], state["y"], state["w"], state["a"], state["p"], state["c"])
    mean, scale = rng.normal(size=C), rng.uniform(0.5, 2.0, C)
    core.set_normalization(mean, scale)
    ref.state = {k: v.copy() for k, v in state.items()}
    ref.mean, ref.scale = mean, scale
    dt = 1e-3
    freqs = rng.uniform(5, 30, C)
    for k in range(1000):
        t = k * dt
        Pb, Pm, Pe = (mean + scale * np.sin(freqs * (t + h)) for h in (0.0, 0.5 * dt, dt))
        if integrator == "euler":
            core.step(Pb, dt)
        else:
            # The online step holds the value over the step: give the reference the same.
            core.step(Pb, dt)
            Pm = Pe = Pb
        ref.step(Pb, Pm, Pe, dt, integrator)
    for name, got in (("x", core.x), ("y", core.y), ("w", core.frequency), ("a", core.amplitude),
                      ("p", core.phase_offset), ("c", core.offset)):
        want = ref.state[name]
        err = np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want)))
        assert err <= 1e-9, f"{name}: relative difference {err:.2e}"


def test_reference_comparison_detects_a_wrong_equation():
    """The comparison is sharp enough to see r^2 in place of r in w' (a known bug)."""
    core = _core.Learner([3], _core.LearningGains(**GAINS))
    core.set_frequencies(np.array([10.0, 20.0, 55.0]))
    ref = ReferencePool([3], GAINS)
    ref.state["w"] = np.array([10.0, 20.0, 55.0])
    original = ref.derivative

    def buggy(s, P):
        d = original(s, P)
        r = np.sqrt(s["x"] ** 2 + s["y"] ** 2)
        d["w"] = d["w"] / r  # -eps F y / r^2
        return d

    ref.derivative = buggy
    for k in range(1000):
        v = np.array([classic(k * 1e-3)])
        core.step(v, 1e-3)
        ref.step(v, v, v, 1e-3)
    assert np.max(np.abs(core.frequency - ref.state["w"])) > 1e-9


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_classic_signal_converges(integrator):
    t = np.arange(0.0, 2 * np.pi / 15 * 40, 1e-3)  # 40 periods of the 15 rad/s fundamental
    learner = _core.Learner([3], _core.LearningGains(**GAINS), INTEGRATORS[integrator])
    learner.set_frequencies(np.array([10.0, 20.0, 55.0]))
    learner.integrate(t, classic(t)[:, None], duration=1000.0, dt=1e-3, record_interval=10.0)
    w = learner.frequency
    np.testing.assert_allclose(w, [15.0, 30.0, 45.0], rtol=1e-3)
    r = np.hypot(learner.x, learner.y)
    effective = np.abs(learner.amplitude) * r  # what each oscillator contributes
    np.testing.assert_allclose(effective, [0.8, 1.0, 1.4], rtol=0.02)


@pytest.mark.parametrize("f_hz, start_factor", [(0.3, 1.4), (0.7, 0.7), (1.5, 1.5), (3.0, 0.67), (5.0, 1.3), (5.0, 1.5)])
def test_single_sinusoid_converges_from_a_factor_1_5(f_hz, start_factor):
    # Frequency adaptation runs at a rate set by epsilon, not by w: a 5 Hz signal started 50 %
    # off needs about 1,200 s of simulated time with the default gains...
    w = 2 * np.pi * f_hz
    period = 2 * np.pi / w
    t = np.linspace(0.0, 10 * period, 501)  # whole periods: the loop has no seam
    learner = _core.Learner([1])
    learner.set_frequencies(np.array([w * start_factor]))
    learner.set_normalization(np.array([0.0]), np.array([1.0]))
    learner.integrate(t, np.sin(w * t)[:, None], duration=1500.0, dt=1e-3, record_interval=0)
    assert abs(learner.frequency[0] / w - 1) < 2e-3


def test_offset_is_learned():
    t = np.arange(0, 20, 0.01)
    signal = 2.5 + np.sin(2 * np.pi * t)
    learner = _core.Learner([1])
    learner.set_frequencies(np.array([2 * np.pi]))
    learner.integrate(t, signal[:, None], duration=100.0, dt=1e-3)
    assert learner.output.shape == (1,)
    assert abs(learner.offset[0] - 2.5) < 0.02


def test_history_is_decimated_and_bounded():
    t = np.arange(0, 10, 0.01)
    learner = _core.Learner([4])
    learner.set_frequencies(np.array([3.0, 6.0, 9.0, 12.0]))
    h = learner.integrate(t, np.sin(5 * t)[:, None], duration=50.0, dt=1e-3, record_interval=0.5)
    assert h.frequency.shape == (101, 4)
    assert h.time[-1] == pytest.approx(50.0)
    assert np.all(np.diff(h.time) > 0)


def test_non_finite_teaching_value_is_rejected_and_state_kept():
    learner = _core.Learner([2])
    learner.set_frequencies(np.array([5.0, 10.0]))
    learner.step(np.array([0.3]), 1e-3)
    before = learner.x.copy()
    with pytest.raises(ValueError, match="non-finite"):
        learner.step(np.array([np.nan]), 1e-3)
    np.testing.assert_array_equal(learner.x, before)


def test_dt_too_large_for_frequency_is_rejected():
    learner = _core.Learner([1])
    learner.set_frequencies(np.array([100.0]))
    with pytest.raises(ValueError, match="invalid argument"):
        learner.step(np.array([0.0]), 0.01)


def test_phases_stay_wrapped():
    t = np.arange(0, 10, 0.01)
    learner = _core.Learner([3])
    learner.set_frequencies(np.array([4.0, 8.1, 13.0]))
    h = learner.integrate(t, np.sin(4 * t)[:, None], duration=100.0, dt=1e-3, record_interval=0.1)
    assert np.all(np.abs(h.phase) <= np.pi)
