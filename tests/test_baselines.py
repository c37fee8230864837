"""Baselines behind pcpg.learn(method=...): AFS (adaptive Fourier series) and the least-squares fit."""

from __future__ import annotations

import numpy as np
import pytest

import pcpg
from pcpg import _core
from pcpg.baselines import estimate_period
from pcpg.testing import harmonic_signal, signal_error

W = 2 * np.pi * 1.3
THREE = harmonic_signal(W, (1, 2, 3), (0.8, 0.5, 0.3), (0.0, 1.0, 0.3), 0.2)



def _afs(channels, **options):
    """A core AdaptiveFourier with the given members of its AfsOptions."""
    o = _core.AfsOptions()
    for name, value in options.items():
        setattr(o, name, value)
    return _core.AdaptiveFourier(channels, o)

def _three_harmonics():
    t = np.arange(0.0, 20.0, 1 / 30)
    return t, THREE(t)


@pytest.fixture(scope="module")
def learned():
    t, x = _three_harmonics()
    return {m: pcpg.learn(t, x, method=m) for m in ("rsl", "pool", "afs", "fourier")}


@pytest.mark.parametrize("method", ["rsl", "afs", "fourier"])
def test_each_method_recovers_three_harmonics(learned, method):
    p = learned[method].pattern
    assert isinstance(p, pcpg.Pattern)
    assert abs(p.fundamental / W - 1) < 0.002
    assert signal_error(p, 0, THREE, W) < 0.02
    assert p.provenance["method"] == method


def test_fixed_pool_recovers_three_harmonics_when_started_near_them():
    """The fixed pool needs its oscillators started near the components (the value RSL adds is
    choosing them: tests/test_rsl.py::test_fixed_pool_misses_what_rsl_finds)."""
    t, x = _three_harmonics()
    r = pcpg.learn(t, x, method="pool", options=dict(oscillators=3, initial_frequencies=W * np.array([0.9, 2.1, 2.9]),
                                                     learn_time=300.0))
    assert abs(r.pattern.fundamental / W - 1) < 0.005
    assert signal_error(r.pattern, 0, THREE, W) < 0.1


def test_afs_and_rsl_agree_on_the_fundamental(learned):
    a, r = learned["afs"].pattern.fundamental, learned["rsl"].pattern.fundamental
    assert abs(a / r - 1) < 0.005


def test_afs_starts_at_1_hz_unless_the_band_excludes_it(learned):
    """The AFS baseline starts at 1 Hz (the tempo of a wave or a step), not at the default band's
    geometric middle (0.87 Hz since the band reaches 0.15 Hz); a band without 1 Hz starts at its
    middle."""
    assert learned["afs"].options["initial_frequency"] == pytest.approx(2 * np.pi)
    t, x = _three_harmonics()
    fast = pcpg.learn(t, x, method="afs", options={"band": (1.2, 4.8), "learn_time": 20.0})
    assert fast.options["initial_frequency"] == pytest.approx(2 * np.pi * 2.4)


def test_afs_history_converges_and_is_bounded(learned):
    h = learned["afs"].history
    assert h.frequency.shape == (h.time.size, 1)
    assert np.all(np.diff(h.time) > 0)
    late = h.frequency[h.time > 0.8 * h.time[-1], 0]
    assert np.all(np.abs(late / W - 1) < 0.01)


def test_missing_fundamental_fourier_finds_it_afs_does_not():
    """A 2w + 3w signal: the autocorrelation has its period; the AFS locks onto a harmonic."""
    w = 2 * np.pi * 1.2
    sig = harmonic_signal(w, (2, 3), (1.0, 0.7), (0.0, 1.0))
    t = np.arange(0.0, 20.0, 1 / 50)
    fourier = pcpg.learn(t, sig(t), method="fourier")
    assert abs(fourier.pattern.fundamental / w - 1) < 1e-4
    assert signal_error(fourier.pattern, 0, sig, w) < 0.01
    afs = pcpg.learn(t, sig(t), method="afs")
    assert abs(afs.pattern.fundamental / w - 1) > 0.02


def test_fourier_with_a_given_period_and_multi_channel():
    t = np.arange(0.0, 12.0, 1 / 40)
    w = 2 * np.pi * 0.9
    x = np.stack([np.sin(w * t), -np.sin(w * t) + 0.2 * np.cos(2 * w * t), np.full_like(t, 0.3)], axis=1)
    r = pcpg.learn(t, x, ["a", "b", "c"], method="fourier", options=dict(period=2 * np.pi / w, harmonics=4))
    assert r.pattern.fundamental == pytest.approx(w)
    assert r.options["estimated_period"] is False
    assert np.allclose(r.pattern.sample(t), x, atol=1e-9)


def test_estimated_period_under_noise_and_irregular_sampling():
    rng = np.random.default_rng(2)
    t = np.sort(rng.uniform(0.0, 25.0, 900))
    x = THREE(t) + 0.1 * rng.normal(size=t.size)
    period, periodicity = estimate_period(t, x)
    assert period == pytest.approx(2 * np.pi / W, rel=1e-3)
    assert 0.5 < periodicity <= 1.0


@pytest.mark.parametrize("method", ["afs", "fourier"])
def test_bad_options_and_input_say_why(method):
    t, x = _three_harmonics()
    with pytest.raises(pcpg.LearningError, match=f"unknown option 'bogus' for method '{method}'"):
        pcpg.learn(t, x, method=method, options=dict(bogus=1))
    with pytest.raises(pcpg.LearningError, match="did you mean harmonics"):
        pcpg.learn(t, x, method=method, options=dict(harmonic=3))
    with pytest.raises(pcpg.LearningError, match="harmonics must be >= 1"):
        pcpg.learn(t, x, method=method, options=dict(harmonics=0))
    with pytest.raises(pcpg.LearningError, match="period is an option of method 'fourier', not of 'rsl'"):
        pcpg.learn(t, x, method="rsl", options=dict(period=1.0))
    with pytest.raises(pcpg.LearningError, match="'rsl', 'pool', 'afs', 'fourier'"):
        pcpg.learn(t, x, method="nope")


def test_options_objects_carry_their_method_and_the_core_defaults():
    """One source of defaults: the options classes read the C++ structs; an options object picks
    its method, and the options of another method are refused."""
    from pcpg import _core

    core = _core.RslOptions()
    rsl = pcpg.RslOptions()
    assert (rsl.max_rounds, rsl.initial_oscillators, rsl.tolerance, rsl.dt) == \
        (core.max_rounds, core.initial_oscillators, core.tolerance, core.dt)
    assert rsl.band == pytest.approx((core.band_low / (2 * np.pi), core.band_high / (2 * np.pi)))
    assert pcpg.AfsOptions().coupling == _core.AfsOptions().coupling
    assert pcpg.Gains().eta == _core.LearningGains().eta
    t, x = _three_harmonics()
    fit = pcpg.learn(t, x, options=pcpg.FourierOptions(harmonics=4))
    assert fit.options["method"] == "fourier" and fit.options["harmonics"] == 4
    with pytest.raises(pcpg.LearningError, match="method 'afs' was given FourierOptions"):
        pcpg.learn(t, x, method="afs", options=pcpg.FourierOptions())
    with pytest.raises(pcpg.LearningError, match="options must be a RslOptions or a dict"):
        pcpg.learn(t, x, options=[("max_rounds", 2)])
    with pytest.raises(pcpg.LearningError, match="max_rounds must be"):
        pcpg.RslOptions(max_rounds=0)  # checked when made, before any learning
    with pytest.raises(TypeError):
        pcpg.RslOptions(6)  # keywords only


def test_fourier_rejects_noise_and_too_short():
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 20.0, 1 / 30)
    with pytest.raises(pcpg.NoRhythmError, match="no periodic component found"):
        pcpg.learn(t, rng.normal(size=t.size), method="fourier")
    with pytest.raises(pcpg.NoRhythmError):
        pcpg.learn(t, np.full_like(t, 2.0), method="fourier")
    short = np.arange(0.0, 0.3, 1 / 30)
    with pytest.raises(pcpg.LearningError, match="too short"):
        pcpg.learn(short, np.sin(2 * np.pi * 0.5 * short), method="fourier")


# --- the C++ AFS against a NumPy reference of the same equations -------------------------------
def _reference_afs(teach, dt, steps, mean, scale, w0, phi0, harmonics, K, eta, ref):
    """Euler steps of phi' = Omega - K e_r sin phi, Omega' = -K e_r sin phi,
    alpha_ck' = eta cos(k phi) e_c, beta_ck' = eta sin(k phi) e_c (teaching value held per step)."""
    C = teach.shape[1]
    k = np.arange(harmonics + 1)
    phi, omega = phi0, w0
    alpha = np.zeros((C, harmonics + 1))
    beta = np.zeros((C, harmonics + 1))
    for n in range(steps):
        p = (teach[n] - mean) / scale
        cos, sin = np.cos(k * phi), np.sin(k * phi)
        e = p - (alpha @ cos + beta @ sin)
        pull = K * e[ref] * np.sin(phi)
        dphi, domega = omega - pull, -pull
        alpha = alpha + dt * eta * np.outer(e, cos)
        beta = beta + dt * eta * np.outer(e, sin)
        phi = np.mod(phi + dt * dphi, 2 * np.pi)
        omega = omega + dt * domega
    return phi, omega, alpha, beta


def test_afs_core_matches_numpy_reference_step_by_step():
    rng = np.random.default_rng(11)
    dt, steps, M, K, eta = 2e-3, 1000, 6, 20.0, 2.0
    t = dt * np.arange(steps)
    teach = np.stack([0.7 * np.sin(5.0 * t) + 0.2 * np.cos(10.0 * t + 0.4) + 0.05 * rng.normal(size=steps),
                      -1.3 * np.sin(5.0 * t + 0.2) + 0.4], axis=1)
    mean, scale = np.array([0.1, 0.35]), np.array([0.8, 1.6])
    afs = _afs(2, harmonics=M, coupling=K, learning_rate=eta, integrator=_core.Integrator.EULER, reference_channel=1)
    afs.set_normalization(mean, scale)
    afs.set_start(4.0, 0.3)
    for n in range(steps):
        afs.step(teach[n], dt)
    phi, omega, alpha, beta = _reference_afs(teach, dt, steps, mean, scale, 4.0, 0.3, M, K, eta, 1)

    def rel(a, b):
        return np.max(np.abs(np.asarray(a) - b)) / max(1e-300, np.max(np.abs(b)))

    assert rel(afs.frequency, omega) <= 1e-9
    assert rel(afs.phase, phi) <= 1e-9
    assert rel(afs.alpha, alpha) <= 1e-9
    assert rel(afs.beta, beta) <= 1e-9
    assert afs.time == pytest.approx(steps * dt)
    assert abs(omega - 4.0) > 1e-3  # the frequency did adapt


def test_afs_pattern_equals_the_output_at_the_phase():
    afs = _afs(2, harmonics=3, coupling=20.0, learning_rate=2.0)
    alpha = np.array([[0.1, 0.3, -0.2, 0.05], [-0.4, 0.0, 0.6, 0.1]])
    beta = np.array([[0.0, 0.5, 0.1, -0.3], [0.0, -0.2, 0.0, 0.25]])
    afs.set_normalization(np.array([1.0, -2.0]), np.array([0.5, 2.0]))
    afs.set_state(1.1, 7.0, alpha, beta)
    p = pcpg.Pattern(_core.make_afs_pattern(afs, ["a", "b"]))
    assert p.fundamental == pytest.approx(7.0)
    assert np.allclose(p.evaluate(afs.phase), afs.output, atol=1e-12)
    with pytest.raises(ValueError, match="channel names"):
        _core.make_afs_pattern(afs, ["a"])


def test_afs_step_refuses_bad_input_and_keeps_the_state():
    afs = _core.AdaptiveFourier(1)
    afs.set_start(6.0)
    with pytest.raises(ValueError, match="step"):
        afs.step(np.array([np.nan]), 1e-3)
    with pytest.raises(ValueError, match="step"):
        afs.step(np.array([0.0]), 1.0)  # Omega dt > 0.5 rad
    assert afs.frequency == 6.0 and afs.time == 0.0
    with pytest.raises(ValueError, match="reference channel"):
        _afs(2, reference_channel=2)


def test_afs_rk4_and_euler_agree_and_progress_is_reported():
    t, x = _three_harmonics()
    seen = []
    euler = pcpg.learn(t, x, method="afs", options=dict(learn_time=100.0))
    rk4 = pcpg.learn(t, x, method="afs", options=dict(learn_time=100.0, integrator="rk4"), progress=seen.append)
    assert abs(rk4.pattern.fundamental / W - 1) < 0.002
    assert abs(rk4.pattern.fundamental / euler.pattern.fundamental - 1) < 0.002
    assert seen and seen[-1]["overall"] <= 100.0 + 1e-9 and {s["round"] for s in seen} == {0, 1, 2}
    assert rk4.options["loop"][1] < t[-1] - t[0]  # spliced at whole periods


def test_learn_takes_a_demonstration_with_its_names_and_source():
    demo = pcpg.default_demonstration(seed=0, arms="left")
    moving = [n for n in demo.joint_names if demo[n].std() > 1e-6]
    demo = demo.select(moving)
    fit = pcpg.learn(demo, method="fourier")
    assert fit.pattern.channel_names == tuple(moving)
    assert fit.pattern.provenance["source"] == {k: v for k, v in demo.source.items()
                                                if isinstance(v, (str, int, float, bool)) or v is None}
    same = pcpg.learn(demo.time, demo.angles, demo.joint_names, method="fourier")
    assert same.pattern.period == pytest.approx(fit.pattern.period, rel=1e-12)
    with pytest.raises(pcpg.LearningError, match="takes no signals or names"):
        pcpg.learn(demo, demo.angles)
    with pytest.raises(pcpg.LearningError, match="signals are missing"):
        pcpg.learn(demo.time)


def test_an_option_passed_as_a_keyword_says_where_it_goes():
    t, x = _three_harmonics()
    with pytest.raises(TypeError, match=r"max_rounds is an option of method 'rsl'; pass it as "
                                        r"options=\{'max_rounds': \.\.\.\} or options=pcpg.RslOptions"):
        pcpg.learn(t, x, max_rounds=2)
    with pytest.raises(TypeError, match="unexpected keyword argument 'bogus'"):
        pcpg.learn(t, x, bogus=2)


def test_afs_loops_whole_periods_by_the_cores_splice(learned):
    """The AFS's second stage loops the core's splice (pcpg::splice_loop, the learner's): whole
    periods, within 1 % of n of them, inside the recording; the bound splice finds whole periods
    of a clean signal and no window in one that holds fewer than two."""
    t, x = _three_harmonics()
    start, length = learned["afs"].options["loop"]
    periods = length / (2 * np.pi / W)
    assert 2 <= round(periods) and abs(periods / round(periods) - 1) < 0.012
    assert start >= 0 and start + length <= t[-1] - t[0] + 1e-9
    x = np.ascontiguousarray(x)
    mean, scale, _ = _core.compute_normalization(t, x)
    window = _core.splice_loop(t, x, mean, scale, 2 * np.pi / W, 30.0)
    n = window.length / (2 * np.pi / W)
    assert window.found and round(n) >= 2 and abs(n - round(n)) < 0.01
    assert not _core.splice_loop(t, x, mean, scale, 12.0, 30.0).found  # 20 s hold 1.7 periods of 12 s
