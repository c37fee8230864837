"""The Demonstration type, the cleaning steps, and the built-in generated drumming demonstration."""

from __future__ import annotations


import numpy as np
import pytest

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


# ---- the built-in demonstration ------------------------------------------------------------


@pytest.fixture(scope="module")
def demo():
    return default_demonstration(seed=0)


def test_builtin_demo_is_deterministic(demo):
    again = default_demonstration(seed=0)
    assert np.array_equal(again.angles, demo.angles) and np.array_equal(again.time, demo.time)
    other = default_demonstration(seed=1)
    assert other.source["generated"]["frequency_hz"] != demo.source["generated"]["frequency_hz"]


def test_builtin_demo_rhythm_at_the_generated_frequency(demo):
    f0 = demo.source["generated"]["frequency_hz"]
    assert 1.5 <= f0 <= 2.0
    x = demo["LShoulderPitch"] - demo["LShoulderPitch"].mean()
    n = 1 << 15
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size), n))
    freqs = np.fft.rfftfreq(n, 1 / demo.sample_rate)
    band = (freqs > 0.2) & (freqs < 5.0)
    peak = freqs[band][np.argmax(spec[band])]
    assert peak == pytest.approx(f0, abs=0.02)
    assert demo.cleaning["rhythm"]["period"] == pytest.approx(1 / f0, rel=0.03)


def test_builtin_demo_arms_in_anti_phase(demo):
    f0 = demo.source["generated"]["frequency_hz"]
    basis = np.exp(-2j * np.pi * f0 * demo.time)
    left = np.sum((demo["LShoulderPitch"] - demo["LShoulderPitch"].mean()) * basis)
    right = np.sum((demo["RShoulderPitch"] - demo["RShoulderPitch"].mean()) * basis)
    assert abs(right) == pytest.approx(abs(left), rel=0.1)
    dphi = np.angle(right / left)  # phase of the fundamental, right relative to left
    assert abs(abs(dphi) - np.pi) < 0.15
    # the motion is mostly in ShoulderPitch and ElbowRoll
    ranges = {n: np.ptp(demo[n]) for n in demo.joint_names}
    assert min(ranges["LShoulderPitch"], ranges["LElbowRoll"]) > 2 * max(ranges["LShoulderRoll"], ranges["LElbowYaw"])


def test_builtin_demo_cleaning_report(demo):
    c = demo.cleaning
    gen = demo.source["generated"]
    assert gen["lost_frames"] > 0 and c["filled_total"] > 0
    assert c["filled"]["LShoulder"] >= gen["lost_frames"]  # whole lost frames are filled
    assert c["irregular"] is True and c["lowpass_hz"] == 6.0
    assert c["dropped_gaps"] == 0
    # the raise (1-2.5 s) and the lowering are cut, the rhythm kept
    assert 0.8 < c["rhythm"]["trimmed_start_s"] < 2.6
    assert 1.0 < c["rhythm"]["trimmed_end_s"] < 4.0
    assert demo.duration > 18.0
    assert demo.source["format"] == "kinect" and demo.source["sides_swapped"] is False
    assert "GENERATED" in demo.source["path"].upper() or "built-in" in demo.source["path"]


def test_builtin_demo_recovers_the_generated_angles(demo):
    t = demo.time + demo.cleaning["segment"][0]
    want, _ = synthesize_drumming(t, seed=0)
    for n in ("LShoulderPitch", "RShoulderPitch", "LElbowRoll", "RElbowRoll", "LShoulderRoll"):
        err = np.degrees(np.abs(demo[n] - want[n]))
        assert np.median(err) < 1.5 and np.percentile(err, 99) < 8.0, n


def test_written_recording_is_a_kinect_table(tmp_path):
    from pcpg.loaders import detect_format

    f = tmp_path / "rec.txt"
    meta = write_default_recording(f, seed=3)
    text = f.read_text()
    assert text.startswith("# pcpg built-in demonstration: GENERATED")
    assert detect_format(f) == "kinect"
    zero_rows = sum(1 for line in text.splitlines()[3:] if set(line.split()[1:]) == {"0"})
    assert zero_rows == meta["lost_frames"]


def test_written_recordings_appear_whole_or_not_at_all(tmp_path, monkeypatch):
    """save_csv and write_default_recording write through the atomic writer: a failure names the
    file and leaves the old one (or nothing) in place, never a part."""
    import pcpg
    from pcpg import _files

    demo = default_demonstration(seed=0, arms="left")
    target = tmp_path / "take.csv"
    target.write_text("old\n")

    monkeypatch.setattr(_files.os, "fdopen", lambda fd, mode: _Full(fd))
    with pytest.raises(pcpg.OutputFileError, match="take.csv"):
        demo.save_csv(target)
    with pytest.raises(pcpg.OutputFileError, match="again.kinect.txt"):
        write_default_recording(tmp_path / "again.kinect.txt", seed=1)
    monkeypatch.undo()
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["take.csv"]
    with pytest.raises(pcpg.OutputFileError, match="no-such-folder"):
        demo.save_csv(tmp_path / "no-such-folder" / "take.csv")


class _Full:
    """A file object whose writes fail as on a full disk."""

    def __init__(self, fd):
        import os

        self.fd = fd
        self._close = os.close

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._close(self.fd)
        return False

    def write(self, data):
        raise OSError(28, "No space left on device")
