"""pcpg.metrics.estimate_period: the recording's own period, which starts repeated suggestion
learning, finds the rhythmic segment and seeds the Fourier baseline."""

import numpy as np
import pytest

import pcpg
from pcpg.metrics import estimate_period


def _t(duration, rate=50.0):
    return np.arange(int(duration * rate)) / rate


def test_missing_fundamental_gives_the_true_period_not_a_harmonic():
    t = _t(40.0)
    w = 2 * np.pi * 0.8
    x = np.sin(2 * w * t) + np.sin(3 * w * t + 0.4)  # no energy at w, yet the period is 1/w
    e = estimate_period(t, x)
    assert e.found and e.period == pytest.approx(1 / 0.8, rel=0.01)
    assert e.strength > 0.9 and e.share > 0.9 and e.cycles == pytest.approx(40 * 0.8, rel=0.02)


def test_a_multiple_of_the_period_is_not_taken():
    t = _t(20.0)
    x = np.sin(2 * np.pi * 1.3 * t) + 0.5 * np.sin(2 * np.pi * 2.6 * t + 1.0)
    e = estimate_period(t, x)
    assert e.period == pytest.approx(1 / 1.3, rel=0.01)


def test_joints_without_the_rhythm_do_not_veto_it():
    # Two of ten joints carry a 0.9 Hz wave; the other eight move more, at random (a slow random walk
    # and white noise): the period is the wave's, the weights say who carries it.
    rng = np.random.default_rng(4)
    t = _t(12.0, 30.0)
    x = 0.05 * rng.normal(size=(t.size, 10)) + np.cumsum(rng.normal(size=(t.size, 10)), axis=0) * 0.05
    x[:, 2] += 0.4 * np.sin(2 * np.pi * 0.9 * t)
    x[:, 7] += 0.3 * np.sin(2 * np.pi * 0.9 * t + 2.0) + 0.1 * np.sin(2 * np.pi * 1.8 * t)
    e = estimate_period(t, x)
    assert e.found and e.period == pytest.approx(1 / 0.9, rel=0.03)
    assert set(e.carriers([f"j{c}" for c in range(10)])) <= {"j2", "j7"}
    assert np.argmax(e.channel_weight) in (2, 7)
    assert 0.0 <= e.share <= 1.0 and -1.0 <= e.strength <= 1.0


def test_a_short_recording_reports_how_many_periods_it_holds():
    # 1.6 periods of a 1 Hz wave: no repetition within half the recording, so the estimate looks
    # further and says the rhythm is there but held fewer than two times.
    t = _t(1.6)
    e = estimate_period(t, np.sin(2 * np.pi * 1.0 * t))
    assert e.found and e.period == pytest.approx(1.0, rel=0.05) and e.cycles < 2


@pytest.mark.parametrize("kind", ["constant", "ramp", "noise", "smooth noise"])
def test_no_rhythm_is_not_found_or_is_weak(kind):
    rng = np.random.default_rng(1)
    t = _t(20.0, 30.0)
    x = {"constant": np.full(t.size, 0.3), "ramp": 0.1 * t, "noise": rng.normal(size=t.size),
         "smooth noise": np.convolve(rng.normal(size=t.size + 29), np.ones(30) / 30, mode="valid")}[kind]
    e = estimate_period(t, x)
    assert not e.found or e.strength < 0.25 or e.share < 0.05, (e.period, e.strength, e.share)
    if not e.found:
        assert e.reason


def test_a_slow_smooth_motion_is_not_a_repetition():
    # Half a slow sine: the autocorrelation decays slowly with no prominent peak.
    t = _t(4.0, 30.0)
    e = estimate_period(t, np.sin(2 * np.pi * 0.1 * t))
    assert not e.found or e.cycles < 2


def test_irregular_sampling_and_a_fast_capture_give_the_same_period():
    rng = np.random.default_rng(2)
    t = np.sort(rng.uniform(0, 10, 3000))
    x = np.sin(2 * np.pi * 1.1 * t) + 0.3 * np.sin(2 * np.pi * 3.3 * t)
    fast = _t(10.0, 480.0)
    a = estimate_period(t, x)
    b = estimate_period(fast, np.sin(2 * np.pi * 1.1 * fast) + 0.3 * np.sin(2 * np.pi * 3.3 * fast))
    assert a.period == pytest.approx(1 / 1.1, rel=0.01) and b.period == pytest.approx(1 / 1.1, rel=0.01)


def test_bad_input_is_an_error_that_says_what():
    with pytest.raises(pcpg.LearningError, match="band"):
        estimate_period(_t(5.0), np.zeros(250), band=(2.0, 1.0))
    with pytest.raises(pcpg.LearningError, match="non-finite|finite"):
        estimate_period(_t(5.0), np.full(250, np.nan))
    with pytest.raises(pcpg.LearningError, match="match"):
        estimate_period(_t(5.0), np.zeros(10))


def test_the_learner_starts_from_the_estimate_and_logs_it():
    t = _t(20.0, 30.0)
    x = np.column_stack([np.sin(2 * np.pi * 0.7 * t), 0.2 * np.cos(2 * np.pi * 1.4 * t)])
    result = pcpg.learn(t, x)
    est = result.pattern.provenance["estimate"]
    assert est["period"] == pytest.approx(1 / 0.7, rel=0.02)
    first = result.rounds[0]["start_frequencies"][0]
    assert min(abs(np.array(first) / (2 * np.pi * 0.7) - 1)) < 0.02  # an oscillator at the estimate
    assert result.pattern.frequency_hz == pytest.approx(0.7, rel=0.002)


def test_waveform_error_is_zero_for_the_cycle_and_large_for_a_wrong_one():
    from pcpg.metrics import waveform_error

    t = _t(10.0, 100.0)
    x = np.column_stack([np.sin(2 * np.pi * t), 0.5 * np.cos(2 * np.pi * 2 * t)])
    fit = pcpg.learn(t, x, method="fourier", options=dict(period=1.0)).pattern
    assert waveform_error(fit, t, x) < 2e-3  # linear interpolation of the samples at 100 Hz
    # the same cycle with the two joints' relation broken (one shift for all channels counts it)
    swapped = np.column_stack([x[:, 0], -x[:, 1]])
    assert waveform_error(fit, t, swapped) > 0.3
    wrong = pcpg.learn(t, x, method="fourier", options=dict(period=0.9)).pattern
    assert waveform_error(wrong, t, x) > 0.1  # the fold at a wrong period smears the reference too
    with pytest.raises(pcpg.LearningError, match="shorter than one period"):
        waveform_error(fit, t[:50], x[:50])


def test_repeat_error_is_the_weighted_difference_one_lag_later():
    """pcpg.metrics.repeat_error (the core's): ~0 at the period, 2 half a period later for a sine,
    ~1 for noise; a channel of weight 0 does not enter it; the loader's rhythmic segment and the
    learner's periodicity both read it."""
    from pcpg.metrics import repeat_error

    rng = np.random.default_rng(0)
    t = _t(10.0, 50.0)
    sine = np.sin(2 * np.pi * 1.0 * t)
    noise = rng.standard_normal(t.size)
    x = np.column_stack([sine, noise])
    var = x.var(axis=0)
    e = repeat_error(x, 50, [1.0, 0.0], var)
    assert e.shape == (t.size - 50,) and np.abs(e).max() < 1e-12
    assert np.mean(repeat_error(x, 25, [1.0, 0.0], var)) == pytest.approx(2.0, rel=0.02)
    assert np.mean(repeat_error(x, 50, [0.0, 1.0], var)) == pytest.approx(1.0, abs=0.1)
    w = np.array([0.7, 0.3])
    want = np.sum(w * (x[37:] - x[:-37]) ** 2, axis=1) / (2 * np.sum(w * var))
    assert np.allclose(repeat_error(x, 37, w, var), want, rtol=1e-12, atol=1e-15)
    assert repeat_error(x, 0, w, var).size == 0 and repeat_error(x, t.size, w, var).size == 0
    assert repeat_error(x, 10, [0.0, 0.0], var).size == 0
    with pytest.raises(pcpg.PcpgError, match="one weight and one variance per channel"):
        repeat_error(x, 10, [1.0], var)


def _cycle_error_by_numpy(pattern, ref, cols, shifts=20000):
    """The definition, computed independently: the pattern at 2 pi (i + 0.5) / bins + s for a very
    fine grid of shifts s, the smallest sum of mean squared differences over the sum of the
    reference's variances (constant reference columns left out)."""
    bins = ref.shape[0]
    var = ref.var(axis=0)
    moving = var > 1e-12 * np.maximum(1.0, np.abs(ref).max(axis=0)) ** 2
    phase = 2 * np.pi * (np.arange(bins) + 0.5) / bins
    s = 2 * np.pi * np.arange(shifts) / shifts
    cyc = pattern.evaluate((phase[None, :] + s[:, None]).ravel()).reshape(shifts, bins, -1)
    cyc = cyc[:, :, np.asarray(cols)[moving]]
    err2 = np.mean((cyc - ref[None, :, moving]) ** 2, axis=1).sum(axis=1)
    return float(np.sqrt(err2.min() / var[moving].sum()))


def test_cycle_error_is_the_definition():
    """pcpg.metrics.cycle_error (the core's pcpg::cycle_error, the learner's round error too)
    against a brute-force NumPy computation of its definition: a noisy, shifted, rescaled cycle
    of three joints, one of them constant in the reference."""
    from pcpg.metrics import cycle_error

    pattern = pcpg.Pattern.from_components(2 * np.pi * 0.9, {
        "a": (0.2, [(1, 0.8, 0.3), (2, 0.3, -1.0), (5, 0.05, 2.0)]),
        "b": (-0.4, [(1, 0.2, 1.1), (3, 0.1, 0.2)]),
        "c": (1.0, [(1, 0.5, 0.0)]),
    })
    rng = np.random.default_rng(3)
    bins = 96
    phase = 2 * np.pi * (np.arange(bins) + 0.5) / bins
    other = pcpg.Pattern.from_components(2 * np.pi * 0.9, {
        "a": (0.25, [(1, 0.9, 0.3), (2, 0.25, -0.9), (5, 0.05, 2.0)]),
        "b": (-0.4, [(1, 0.2, 1.4), (3, 0.12, 0.2)]),
        "c": (1.0, [(1, 0.5, 0.0)]),
    })
    ref = other.evaluate(phase + 1.234) + 0.02 * rng.standard_normal((bins, 3))
    ref[:, 2] = 0.7  # the pattern's joint c moves; the reference's does not: left out
    got = cycle_error(pattern, ref)
    want = _cycle_error_by_numpy(pattern, ref, [0, 1, 2])
    assert 0.1 < want < 0.5
    assert got == pytest.approx(want, rel=1e-6)
    # the same for a subset of the channels, in another order
    assert cycle_error(pattern, ref[:, [1, 0]], channels=[1, 0]) == pytest.approx(want, rel=1e-6)
    # a cycle of the pattern itself, shifted between any grid points: 0
    assert cycle_error(pattern, pattern.evaluate(phase + 0.1234567)) < 1e-7
    # one channel: RMS(pattern - reference) / std(reference) at the best shift
    one = cycle_error(pattern, ref[:, 1], channels=[1])
    assert one == pytest.approx(_cycle_error_by_numpy(pattern, ref[:, [1]], [1]), rel=1e-6)


def test_cycle_error_refuses_a_reference_it_cannot_judge():
    from pcpg.metrics import cycle_error

    pattern = pcpg.Pattern.from_components(2 * np.pi, {"a": (0.0, [(1, 1.0, 0.0)])})
    with pytest.raises(pcpg.LearningError, match="bins >= 4"):
        cycle_error(pattern, np.zeros((3, 1)))
    with pytest.raises(pcpg.LearningError, match="shape"):
        cycle_error(pattern, np.zeros((16, 2)))
    with pytest.raises(pcpg.LearningError, match="channel 3"):
        cycle_error(pattern, np.zeros(16), channels=[3])
    with pytest.raises(pcpg.LearningError, match="non-finite"):
        cycle_error(pattern, np.full(16, np.nan))
