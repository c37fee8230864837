"""Raw signals learn like recordings: ``pcpg.learn(t, x)`` finds the rhythmic part as the loader
does (``trim``), reports it, and never trims a loaded Demonstration twice; names are a sequence."""

from __future__ import annotations

import numpy as np
import pytest

import pcpg
import pcpg.learning
from pcpg.testing import harmonic_signal, signal_error

W = 2 * np.pi * 1.0
SHAPE = harmonic_signal(W, (1, 2, 3), (0.8, 0.5, 0.3), (0.3, 1.9, 4.0), offset=0.2)
REST, RHYTHM = 1.5, 12.0


def _with_rest(t, seed=0, noise=0.01):
    """SHAPE between REST s of stillness before and after (at the rhythm's first and last pose)."""
    rng = np.random.default_rng(seed)
    x = SHAPE(np.clip(t - REST, 0.0, RHYTHM))
    return x + noise * np.std(SHAPE(np.arange(0, RHYTHM, 0.01))) * rng.normal(size=t.size)


def _sparse_times(seed, duration, rate=15.0, jitter=0.3, drop=0.08):
    rng = np.random.default_rng(seed)
    n = int(duration * rate)
    t = (np.arange(n) + rng.uniform(-jitter, jitter, n)) / rate
    return np.sort(t[rng.random(n) > drop])


@pytest.mark.parametrize("method", ["rsl", "fourier"])
def test_rest_before_and_after_is_cut_and_the_clean_cycle_learned(method):
    t = np.arange(0.0, 2 * REST + RHYTHM, 1 / 30.0)
    x = _with_rest(t)
    result = pcpg.learn(t, x, method=method)
    seg = result.options["segment"]
    assert seg["trimmed"] and seg["by"] == "learn" and seg["reason"] == "ok"
    # the ends are where a period centred on them starts to move: within 0.3 period (s) of the rhythm's
    assert abs(seg["trimmed_start_s"] - REST) < 0.3 and abs(seg["trimmed_end_s"] - REST) < 0.3
    assert seg["start_s"] == pytest.approx(seg["trimmed_start_s"]) and seg["stop_s"] < t[-1]
    assert "learned the rhythmic part" in seg["message"] and "trim=False" in seg["message"]
    assert result.pattern.provenance["options"]["segment"] == seg  # kept with the pattern
    assert signal_error(result.pattern, 0, SHAPE, W) < 0.05
    # the rest learned as part of the loop: the cycle is off the clean one by more than the 0.15 asked
    whole = pcpg.learn(t, x, method=method, options={"trim": False})
    assert not whole.options["segment"]["trimmed"] and whole.options["segment"]["reason"] == "not requested (trim=False)"
    assert signal_error(whole.pattern, 0, SHAPE, W) > 0.15


def test_rest_around_sparse_jittered_samples_is_cut():
    """Irregular samples (15 Hz nominal, jittered, 8 % dropped, 20 % noise): the detection runs on a
    uniform grid at their median interval; the learner gets the samples themselves."""
    t = _sparse_times(3, 2 * REST + RHYTHM)
    x = _with_rest(t, seed=3, noise=0.2)
    result = pcpg.learn(t, x)
    seg = result.options["segment"]
    assert seg["trimmed"] and seg["trimmed_start_s"] > 0.5 and seg["trimmed_end_s"] > 0.5
    assert seg["start_s"] in t and seg["stop_s"] in t  # the kept part starts and ends at samples
    assert signal_error(result.pattern, 0, SHAPE, W) < 0.15
    assert signal_error(pcpg.learn(t, x, options={"trim": False}).pattern, 0, SHAPE, W) > 0.15


def test_a_steady_rhythm_is_learned_whole_and_as_before():
    t = np.arange(0.0, 20.0, 1 / 30.0)
    x = SHAPE(t)
    result = pcpg.learn(t, x)
    seg = result.options["segment"]
    assert not seg["trimmed"] and seg["reason"] == "ok" and seg["trimmed_start_s"] == seg["trimmed_end_s"] == 0.0
    assert "the whole signal is rhythmic" in seg["message"]
    whole = pcpg.learn(t, x, options={"trim": False})
    np.testing.assert_array_equal(result.pattern.components(0), whole.pattern.components(0))


def test_signals_without_a_clear_rhythm_are_not_cut():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 20.0, 1 / 30.0)
    seg = pcpg.learning.rhythmic_segment(t, rng.normal(size=t.size))
    assert not seg["trimmed"] and seg["reason"] != "ok"
    # any units: the same signal in millimetres or in kilometres is cut at the same samples
    x = _with_rest(t[t < 2 * REST + RHYTHM])
    tt = t[t < 2 * REST + RHYTHM]
    small, large = (pcpg.learning.rhythmic_segment(tt, s * x) for s in (1e-6, 1e3))
    assert small["trimmed"] and (small["start_s"], small["stop_s"]) == (large["start_s"], large["stop_s"])


def test_a_loaded_demonstration_is_not_trimmed_twice(tmp_path, monkeypatch):
    from pcpg.testing.recordings import write_angles

    t = np.arange(0.0, 2 * REST + RHYTHM, 1 / 30.0)
    angles = np.column_stack([0.6 * _with_rest(t), 0.9 + 0.3 * _with_rest(t, seed=1)])
    path = tmp_path / "rest.csv"
    write_angles(path, t, angles, ["RShoulderPitch", "RElbowRoll"])
    demo = pcpg.load_demonstration(path, lowpass_hz=None)
    assert demo.cleaning["rhythm"]["trimmed_start_s"] > 0.5  # the loader cut the rest
    untrimmed = pcpg.load_demonstration(path, lowpass_hz=None, trim=False)

    def no_second_detection(*args, **kwargs):
        raise AssertionError("a loaded demonstration was trimmed again")

    monkeypatch.setattr(pcpg.learning, "rhythmic_segment", no_second_detection)
    for d in (demo, untrimmed, demo.select(["RElbowRoll"])):
        for method in ("rsl", "fourier"):
            result = pcpg.learn(d, method=method, options={"min_hand_repeat": 0})
            seg = result.options["segment"]
            assert seg["by"] == "load_demonstration" and not seg["trimmed"]
            assert (seg["start_s"], seg["stop_s"]) == (d.time[0], d.time[-1])
    assert "not requested" in pcpg.learn(untrimmed, options={"min_hand_repeat": 0}).options["segment"]["reason"]
    monkeypatch.undo()
    # a Demonstration made by hand has no loader's record: it is raw signals, trimmed by learn
    made = pcpg.Demonstration(t, angles, ("RShoulderPitch", "RElbowRoll"))
    seg = pcpg.learn(made).options["segment"]
    assert seg["by"] == "learn" and seg["trimmed"] and seg["trimmed_start_s"] > 0.5


def test_pool_and_afs_learn_every_sample_and_refuse_trim():
    t = np.arange(0.0, 2 * REST + RHYTHM, 1 / 30.0)
    x = _with_rest(t)
    for method in ("pool", "afs"):
        result = pcpg.learn(t, x, method=method, options={"learn_time": 20.0})
        assert "segment" not in result.options
        with pytest.raises(pcpg.LearningError, match=r"trim is an option of method 'rsl' and 'fourier'"):
            pcpg.learn(t, x, method=method, options={"trim": False})


@pytest.mark.parametrize("value", ["no", 0, None, 1.0])
def test_trim_must_be_a_bool(value):
    for cls in (pcpg.RslOptions, pcpg.FourierOptions):
        with pytest.raises(pcpg.LearningError, match=r"trim must be True or False"):
            cls(trim=value)
    assert pcpg.RslOptions().trim is True and pcpg.FourierOptions(trim=np.bool_(False)).trim is False


def test_names_given_as_one_string_are_refused():
    t = np.arange(0.0, 10.0, 1 / 30.0)
    two = np.column_stack([SHAPE(t), SHAPE(t + 0.1)])
    with pytest.raises(TypeError, match=r"names must be a sequence of channel names, got the string 'ab'"):
        pcpg.learn(t, two, "ab")
    with pytest.raises(TypeError, match=r"for one channel pass \['ab'\]"):
        pcpg.learn(t, SHAPE(t), "ab")  # not taken as one name: a string is never a sequence of names here
    with pytest.raises(TypeError, match=r"names must be a sequence of channel names, got int"):
        pcpg.learn(t, SHAPE(t), 5)
    assert pcpg.learn(t, SHAPE(t), ["ab"], method="fourier").pattern.channel_names == ("ab",)


def test_sparse_noisy_jittered_samples_are_learned_when_the_harmonics_are_under_the_cores_ceiling():
    """15 Hz nominal, jittered by up to 30 % of an interval, 8 % of the frames dropped, 20 % noise;
    harmonics up to 3 Hz, under the core's ceiling (a quarter of the mean rate, 3.45 Hz here)."""
    t = _sparse_times(5, 20.0)
    x = SHAPE(t) + 0.2 * np.std(SHAPE(t)) * np.random.default_rng(5).normal(size=t.size)
    result = pcpg.learn(t, x)
    assert abs(result.pattern.fundamental / W - 1) < 0.005
    assert signal_error(result.pattern, 0, SHAPE, W) < 0.15


@pytest.mark.xfail(strict=True, reason="the core's harmonic ceiling is a quarter of the mean sampling rate "
                   "(cpp/src/rsl.cpp): at 15 Hz with 8 % of the frames dropped, 3.45 Hz, under a third harmonic of "
                   "1.2 Hz, which rsl then leaves out (the Fourier fit does not)")
def test_sparse_samples_with_a_harmonic_above_a_quarter_of_the_rate():
    w = 2 * np.pi * 1.2
    shape = harmonic_signal(w, (1, 2, 3), (0.6, 0.55, 0.9), (0.0, 1.0, 2.0))
    t = _sparse_times(6, 20.0)
    x = shape(t) + 0.2 * np.std(shape(t)) * np.random.default_rng(6).normal(size=t.size)
    assert signal_error(pcpg.learn(t, x, method="fourier").pattern, 0, shape, w) < 0.15
    assert signal_error(pcpg.learn(t, x).pattern, 0, shape, w) < 0.15


def test_a_refusal_after_the_cut_says_which_part_was_judged(monkeypatch):
    t = np.arange(0.0, 2 * REST + RHYTHM, 1 / 30.0)

    def refuse(*args, **kwargs):
        raise pcpg.NoRhythmError("no periodic component found: stand-in")

    monkeypatch.setattr(pcpg.learning, "_learn_rsl", refuse)
    with pytest.raises(pcpg.NoRhythmError, match=r"stand-in; learned the rhythmic part .* trim=False learns every"):
        pcpg.learn(t, _with_rest(t))
    with pytest.raises(pcpg.NoRhythmError, match=r"stand-in$"):  # nothing cut: the refusal as it was
        pcpg.learn(t, _with_rest(t), options={"trim": False})


@pytest.mark.parametrize("linear", [False, True])
def test_a_tempo_drifting_by_8_percent_is_learned_at_its_mean_tempo(linear):
    """+-8 % drift over 20 s (sinusoidal over the take, or linear from -8 % to +8 %): rsl resamples the
    demonstration to a steady beat and learns the cycle of the mean tempo, not the smeared one."""
    t = np.arange(0.0, 20.0, 1 / 30.0)
    m = 0.08 * (2 * t / t[-1] - 1 if linear else np.sin(2 * np.pi * t / t[-1]))
    inst = W * (1 + m)
    phase = np.concatenate([[0.0], np.cumsum(0.5 * (inst[1:] + inst[:-1]) * np.diff(t))])
    mean_w = phase[-1] / t[-1]
    result = pcpg.learn(t, SHAPE(phase / W))
    assert abs(result.pattern.fundamental / mean_w - 1) < 0.01  # the linear drift: 0.43 %
    assert signal_error(result.pattern, 0, lambda tt: SHAPE(np.asarray(tt) * mean_w / W), mean_w) < 0.05
