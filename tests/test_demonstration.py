"""The Demonstration type, the cleaning steps, and the built-in generated drumming demonstration."""

from __future__ import annotations

import numpy as np
import pytest

import pcpg
from pcpg import nao
from pcpg.builtin_demo import default_demonstration, synthesize_drumming, write_default_recording
from pcpg.cleaning import detect_rhythmic_segment, fill_gaps, longest_run, lowpass, uniform_grid
from pcpg.demonstration import Demonstration
from pcpg.errors import DemonstrationError

# ---- Demonstration -------------------------------------------------------------------------


def _demo(n=50, names=nao.LEFT_ARM):
    t = np.arange(n) / 25.0
    a = np.column_stack([0.1 * (k + 1) * np.sin(t) for k in range(len(names))])
    return Demonstration(t, a, names, {"path": "x.csv", "format": "angles"}, {})


def test_demonstration_properties_and_select():
    d = _demo()
    assert d.duration == pytest.approx(49 / 25)
    assert d.sample_rate == pytest.approx(25.0)
    assert len(d) == d.n_frames == 50
    s = d.select(["LElbowRoll", "LShoulderPitch"])
    assert s.joint_names == ("LElbowRoll", "LShoulderPitch")
    assert np.array_equal(s.angles[:, 1], d["LShoulderPitch"])
    assert d.select("left").joint_names == nao.LEFT_ARM
    with pytest.raises(KeyError):
        d.select("right")
    with pytest.raises(KeyError):
        d.column("RElbowRoll")
    r = repr(d)
    assert "50 frames" in r and "LShoulderPitch" in r and "x.csv" in r
    assert not d.angles.flags.writeable


@pytest.mark.parametrize(
    "time,angles,names,match",
    [
        (np.arange(5.0), np.zeros((5, 2)), ("LShoulderPitch",), "shape"),
        (np.arange(5.0), np.zeros((5, 1)), ("LKnee",), "unknown NAO joint"),
        (np.array([0.0, 1.0, 1.0]), np.zeros((3, 1)), ("LShoulderPitch",), "increasing"),
        (np.arange(3.0), np.array([[0.0], [np.nan], [0.0]]), ("LShoulderPitch",), "finite"),
        (np.arange(1.0), np.zeros((1, 1)), ("LShoulderPitch",), "too few"),
        (np.arange(3.0), np.zeros((3, 2)), ("LShoulderPitch", "LShoulderPitch"), "repeat"),
    ],
)
def test_demonstration_validates(time, angles, names, match):
    with pytest.raises(DemonstrationError, match=match):
        Demonstration(time, angles, names, {"path": "p.txt"})


# ---- cleaning steps ------------------------------------------------------------------------


def test_uniform_grid_and_fill_gaps():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2])
    grid, rate, irregular = uniform_grid(t)
    assert rate == pytest.approx(10.0) and irregular
    assert np.allclose(grid, np.arange(13) / 10)
    v = np.column_stack([t, 2 * t])
    valid = np.ones(t.size, bool)
    out, good, filled = fill_gaps(t, v, valid, grid, max_gap=0.5)
    assert np.allclose(out[:, 0], grid) and good.all() and filled == 3  # 0.4, 0.5, 0.6
    out, good, filled = fill_gaps(t, v, valid, grid, max_gap=0.3)
    assert filled == 0 and list(np.flatnonzero(~good)) == [4, 5, 6]
    valid[1] = False
    out, good, filled = fill_gaps(t, v, valid, grid, max_gap=0.3)
    assert filled == 1 and good[1] and np.isclose(out[1, 1], 0.2)
    assert longest_run(good) == (7, 13)
    assert longest_run(np.zeros(4, bool)) == (0, 0)


def test_lowpass_is_zero_phase():
    rate = 100.0
    t = np.arange(1000) / rate
    slow = np.sin(2 * np.pi * 1.0 * t)
    fast = 0.3 * np.sin(2 * np.pi * 30.0 * t)
    y, used = lowpass((slow + fast)[:, None], rate, 5.0)
    assert used == 5.0
    inner = slice(100, -100)
    assert np.abs(y[inner, 0] - slow[inner]).max() < 0.02  # no lag, fast part gone
    same, used = lowpass(slow[:, None], rate, 49.0)  # at Nyquist: not applied
    assert used is None and np.array_equal(same[:, 0], slow)


def test_rhythmic_segment_cuts_raise_and_lower_only():
    rate = 30.0
    t = np.arange(int(30 * rate)) / rate
    env = np.clip((t - 3) / 2, 0, 1) * np.clip((27 - t) / 2, 0, 1)  # raise 3-5 s, lower 25-27 s
    pose = 1.4 * (1 - env) + 0.6 * env
    x = np.column_stack([pose + 0.3 * env * np.sin(2 * np.pi * 1.7 * t), -pose])
    seg = detect_rhythmic_segment(x, rate)
    assert seg["reason"] == "ok" and seg["period"] == pytest.approx(1 / 1.7, rel=0.02)
    start, stop = seg["start"] / rate, seg["stop"] / rate
    assert 3.5 < start < 5.6 and 24.4 < stop < 26.5
    # a steady rhythm from start to end is not cut
    steady = np.column_stack([np.sin(2 * np.pi * 1.7 * t)])
    seg = detect_rhythmic_segment(steady, rate)
    assert seg["start"] == 0 and seg["stop"] == t.size
    # noise has no period: nothing cut
    noise = np.random.default_rng(0).normal(size=(t.size, 2))
    seg = detect_rhythmic_segment(noise, rate)
    assert (seg["start"], seg["stop"]) == (0, t.size) and seg["reason"] != "ok"


def _raise_wave_lower(waves, *, rate=15.0, period=0.9, ramp=0.5, rest=0.6, bend=0.0):
    """A depth-camera take: rest, raise the arm, ``waves`` waves of ``period``, lower it, rest;
    the elbow bends by ``bend`` rad and the arm opens by 0.6 of that as it is raised."""
    duration = 2 * rest + 2 * ramp + waves * period
    t = np.arange(int(round(duration * rate))) / rate
    up, down = rest + ramp, rest + ramp + waves * period
    env = np.clip((t - rest) / ramp, 0, 1) * np.clip((down + ramp - t) / ramp, 0, 1)
    waving = (t >= up) & (t < down)
    wave = np.where(waving, np.sin(2 * np.pi * (t - up) / period), 0.0)
    pitch = 1.7 - 2.6 * env  # 100 deg at rest to -50 deg raised: the largest motion by far
    roll = -0.15 - 0.35 * wave - 0.6 * bend * env
    elbow = 0.5 + 0.45 * wave + bend * (env - 1)
    x = np.column_stack([pitch, roll, elbow])
    x += np.random.default_rng(waves).normal(scale=np.radians(1.0), size=x.shape)
    return t, x, (up, down)


def test_three_waves_between_a_raise_and_a_lowering_are_cut_out():
    t, x, (up, down) = _raise_wave_lower(3)
    seg = detect_rhythmic_segment(x, 15.0)
    assert seg["reason"] == "ok" and seg["period"] == pytest.approx(0.9, rel=0.05)
    start, stop = t[seg["start"]], t[seg["stop"] - 1]
    # Every wave is kept and the rests before the raise and after the lowering are cut. Each end
    # is placed by the mean repeat error over a period, so it may keep up to about half a period
    # of the raise or lowering (0.5 s ramps here).
    assert 0.6 - 0.1 < start <= up and down <= stop < down + 0.5 + 0.1, (start, stop)
    assert stop - start < t[-1] - 0.9, (start, stop)


def test_two_waves_in_a_short_take_are_found_from_the_whole_take():
    # 3.3 s at 15 fps: the middle half holds 1.8 periods, too few for a period of its own. The whole
    # take holds 3.7 (untrimmed, the waves hold 5 % of the motion: the raise is the rest).
    t, x, (up, down) = _raise_wave_lower(2, rest=0.3)
    seg = detect_rhythmic_segment(x, 15.0)
    assert seg["reason"] == "ok" and seg["period"] == pytest.approx(0.9, rel=0.05), seg
    start, stop = t[seg["start"]], t[seg["stop"] - 1]
    assert 0.2 < start <= up and down <= stop < t[-1], (start, stop)
    s, e = seg["start"], seg["stop"]
    assert pcpg.learn(t[s:e] - t[s], x[s:e]).pattern.period == pytest.approx(0.9, rel=0.05)


def test_a_short_take_is_not_learned_at_twice_its_period():
    # Three 0.9 s waves with 0.6 s ramps: what the cut keeps of the raise and the lowering is
    # learned by oscillators at half the wave's frequency, 3.5 % off half the recording's own
    # estimate. The wave repeats better one period later than two, so the period is the shorter.
    t, x, _ = _raise_wave_lower(3, rest=0.4, ramp=0.6)
    seg = detect_rhythmic_segment(x, 15.0)
    s, e = seg["start"], seg["stop"]
    result = pcpg.learn(t[s:e] - t[s], x[s:e])
    assert result.pattern.period == pytest.approx(0.9, rel=0.05)
    assert any("taken 2 times faster" in r["decision"] for r in result.rounds)


def test_rest_around_a_take_changes_neither_its_period_nor_its_segment():
    # The period, the joints' weights and their variances come from the recording's middle half,
    # then again from the middle of the segment found. 1.5 s of still rest on each side of a
    # 5.6 s take (the elbow bending as the arm is raised) put the raise and the lowering into
    # the recording's middle half, where the period was judged 2.8 % long.
    t, x, _ = _raise_wave_lower(4, rest=0.6, bend=0.5)
    rate, k = 15.0, int(1.5 * 15.0)
    noise = np.random.default_rng(3).normal(scale=np.radians(0.5), size=(k, x.shape[1]))
    padded = np.concatenate([x[:1] + noise, x, x[-1:] + noise[::-1]])
    seg, alone = detect_rhythmic_segment(padded, rate), detect_rhythmic_segment(x, rate)
    assert seg["reason"] == "ok" and seg["period"] == pytest.approx(0.9, rel=0.01), seg
    assert abs(seg["start"] - k - alone["start"]) <= 1 and abs(seg["stop"] - k - alone["stop"]) <= 1, (seg, alone)


def test_a_raise_and_a_lowering_without_waves_are_not_a_rhythm():
    t, x, _ = _raise_wave_lower(0, rest=1.5, ramp=0.8)
    seg = detect_rhythmic_segment(x, 15.0)
    assert (seg["start"], seg["stop"]) == (0, t.size) and seg["reason"] != "ok", seg


def _lifts(path, period, lifts, rest=1.5, rate=30.0):
    """A generated Kinect take of a person facing the sensor who lifts both outstretched arms
    ``lifts`` times every ``period`` s, still for ``rest`` s before and after (1 cm of noise)."""
    from scipy.spatial.transform import Rotation

    from pcpg.testing.recordings import body_points, write_kinect

    t = np.arange(int((2 * rest + lifts * period) * rate)) / rate
    u = np.clip(t - rest, 0.0, lifts * period)
    s = np.where((t > rest) & (t < rest + lifts * period), 0.5 - 0.5 * np.cos(2 * np.pi * u / period), 0.0)
    left = np.column_stack([1.5 - 2.5 * s, 0.15 + 0.5 * s, -1.0 + 0 * s, -0.05 + 0 * s])
    P = body_points(left, left * [1, -1, -1, -1], up_axis="+y")
    facing = Rotation.from_euler("y", 90, degrees=True)
    rng = np.random.default_rng(1)
    P = {k: facing.apply(v) + [0.1, 0.9, 2.4] + rng.normal(0, 0.01, v.shape) for k, v in P.items()}
    write_kinect(path, t, P)
    return pcpg.load_demonstration(path)


def test_a_slow_lift_is_learned_within_the_default_band(tmp_path):
    """Lifting both arms seven times in 45 s (every 6.2 s, 0.16 Hz), as in a rehabilitation
    exercise: the default band reaches 0.15 Hz (6.67 s), and rsl and the Fourier fit learn it."""
    assert pcpg.options.DEFAULT_BAND_HZ == (0.15, 5.0)
    demo = _lifts(tmp_path / "lift.txt", 6.2, 7)
    for method in ("rsl", "fourier"):
        assert pcpg.learn(demo, method=method).pattern.period == pytest.approx(6.2, rel=0.01), method


def test_a_lift_slower_than_the_band_is_refused_with_the_band_that_learns_it(tmp_path):
    """Five lifts in 43 s (every 8 s, 0.125 Hz): slower than the default band (0.15-5 Hz). The band
    is not widened further by default (down to 0.1 Hz, smooth noise repeats "clearly enough" about
    three times as often as at 0.2 Hz), but the refusal names the period it found below the band
    and a band that looks for it there, and that band learns it, with rsl and the Fourier fit."""
    f = tmp_path / "lift.txt"
    demo = _lifts(f, 8.0, 5)
    for method in ("rsl", "fourier"):
        with pytest.raises(pcpg.NoRhythmError) as e:
            pcpg.learn(demo, method=method)
        got = float(str(e.value).split("the motion repeats at ")[1].split(" s")[0])
        assert got == pytest.approx(8.0, rel=0.03), str(e.value)
        assert e.value.slower_period == pytest.approx(8.0, rel=0.03) and str(f) in str(e.value)
        assert "band=(0.075, 5) (--band 0.075,5) looks for it there" in str(e.value)
        learned = pcpg.learn(demo, method=method, options={"band": (0.075, 5.0)})
        assert learned.pattern.period == pytest.approx(8.0, rel=0.02), method


def test_smooth_noise_gets_no_slower_rhythm_named():
    """Smooth noise (a 1 s moving average) refused for want of a rhythm is not told of one below
    the band."""
    from pcpg.learning import slower_than_the_band

    t = np.arange(0, 20.0, 1 / 30)
    refused = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        x = np.convolve(rng.normal(size=t.size + 29), np.ones(30) / 30, mode="valid")
        assert slower_than_the_band(t, x, pcpg.options.DEFAULT_BAND_HZ) == ("", None)
        try:
            pcpg.learn(t, x)
        except pcpg.NoRhythmError as e:
            refused += 1
            assert "repeats at" not in str(e)
    assert refused >= 4
