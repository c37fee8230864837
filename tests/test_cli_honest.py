"""What the command line tells: what cleaning cut, filled and clipped, the joints held, one
simulated learning time, every method's waveform error, and playback output that can be learned
back. The same numbers in the report's table."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

import pcpg
from pcpg.builtin_demo import write_default_recording


def run(*args, cwd=None, timeout=180):
    return subprocess.run([sys.executable, "-m", "pcpg", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def angle_table(path, *, before=8.0, pause=5.0, after=20.0, rate=30.0, f=0.8):
    """Two left-arm joints: ``before`` s, a pause of the timestamps of ``pause`` s, ``after`` s.
    LShoulderRoll swings past NAO's upper limit (1.3265 rad) at the top of every cycle."""
    t1 = np.arange(0.0, before, 1 / rate)
    t2 = before + pause + np.arange(0.0, after, 1 / rate)
    t = np.r_[t1, t2]
    pitch = 0.6 + 0.4 * np.sin(2 * np.pi * f * t)
    roll = 0.9 + 0.6 * np.sin(2 * np.pi * f * t + 0.5)
    rows = "\n".join(f"{a:.5f},{b:.6f},{c:.6f}" for a, b, c in zip(t, pitch, roll))
    path.write_text("time,LShoulderPitch,LShoulderRoll\n" + rows + "\n")
    return float(t[-1] - t[0])


@pytest.fixture(scope="module")
def paused(tmp_path_factory):
    d = tmp_path_factory.mktemp("honest")
    rec = d / "paused.csv"
    recorded = angle_table(rec)
    out = d / "paused.json"
    r = run("learn", rec, "-o", out, "--report", d / "report")
    return r, rec, out, d / "report", recorded


def test_learn_tells_the_time_used_of_the_time_recorded_and_why(paused):
    r, rec, out, _, recorded = paused
    assert r.returncode == 0, r.stderr
    line = next(ln.strip() for ln in r.stderr.splitlines() if ln.strip().startswith("time: "))
    m = re.match(r"time: ([\d.]+) s used of ([\d.]+) s recorded: ([\d.]+) s dropped at a pause of the timestamps",
                 line)
    assert m, line
    used, total, dropped = map(float, m.groups())
    assert total == pytest.approx(recorded, abs=0.05)
    assert dropped == pytest.approx(8.0 + 5.0, abs=0.1)  # the 8 s before the pause, and the pause
    demo = pcpg.load_demonstration(rec)
    assert used == pytest.approx(demo.duration, abs=0.05)
    trim = re.search(r"([\d.]+) s trimmed outside the rhythm", line)
    cut = float(trim.group(1)) if trim else 0.0
    assert used + dropped + cut == pytest.approx(total, abs=0.15)  # every second accounted for


def test_learn_tells_the_clipping_and_the_filling_without_verbose(paused):
    r, rec, *_ = paused
    err = r.stderr.splitlines()
    clipped = next(ln.strip() for ln in err if "clipped to NAO's limits:" in ln)
    demo = pcpg.load_demonstration(rec)
    share = demo.cleaning["at_limit"]["LShoulderRoll"]
    assert 0.05 < share < 0.5
    past = demo.cleaning["max_excess_deg"]["LShoulderRoll"]
    assert f"LShoulderRoll {100 * share:.0f} % of frames (max {past:.0f}\u00b0 past)" in clipped
    assert past == pytest.approx(np.degrees(1.5 - 1.3265), abs=1.0)  # how far the recording went past
    assert "LShoulderPitch" not in clipped
    assert any(ln.strip().startswith("filled: ") for ln in err)


def test_the_report_tells_the_same_cleaning_numbers(paused):
    r, rec, out, report_dir, recorded = paused
    numbers = json.loads((report_dir / "report.json").read_text())
    used = numbers["demonstration: time recorded and cut"]
    assert used["recorded_s"] == pytest.approx(recorded, abs=1e-4)  # the file holds 5 decimals
    assert used["paused_s"] == pytest.approx(13.0, abs=0.1)
    cli_line = next(ln.strip() for ln in r.stderr.splitlines() if ln.strip().startswith("time: "))
    assert cli_line.split(": ", 1)[1] in (report_dir / "report.html").read_text()
    assert "cleaning" not in numbers  # no bare count without its meaning


def test_simulated_learning_time_is_one_number_in_the_cli_the_progress_and_the_report(paused):
    r, rec, out, report_dir, _ = paused
    said = float(re.search(r"([\d.]+) s of simulated learning", r.stdout).group(1))
    progress = [ln for ln in r.stderr.splitlines() if ln.startswith("learning")]
    in_all = float(re.search(r"\((\d+) s in all\)", progress[-1]).group(1))
    numbers = json.loads((report_dir / "report.json").read_text())
    reported = numbers["learning: simulated learning time"]
    rounds = pcpg.Pattern.load(out).provenance["rounds"]
    total = sum(x["simulated_time"] for x in rounds)
    assert reported == pytest.approx(total)
    assert said == round(total) and in_all == round(total)


@pytest.fixture(scope="module")
def kinect(tmp_path_factory):
    path = tmp_path_factory.mktemp("kinect") / "drumming.kinect.txt"
    write_default_recording(path, seed=5)
    return path


def test_held_joints_are_named_not_counted_as_learned(kinect, tmp_path):
    r = run("learn", kinect, "--arms", "left", "-o", tmp_path / "left.json")
    assert r.returncode == 0, r.stderr
    assert "learned 4 joints (LWristYaw held at 0):" in r.stdout
    assert pcpg.Pattern.load(tmp_path / "left.json").n_channels == 5  # held in the pattern, at its constant


@pytest.mark.parametrize("method", ["afs", "fourier", "rsl"])
def test_every_method_prints_the_waveform_error_of_pcpg_metrics(kinect, tmp_path, method):
    out = tmp_path / f"{method}.json"
    r = run("learn", kinect, "--arms", "right", "--joints", "RShoulderPitch,RElbowRoll", "--method", method, "-o", out)
    assert r.returncode == 0, r.stderr
    said = float(re.search(r"waveform error ([\d.]+) over the recording", r.stdout).group(1))
    demo = pcpg.load_demonstration(kinect, arms="right").select(["RShoulderPitch", "RElbowRoll"])
    from pcpg.metrics import waveform_error

    assert said == pytest.approx(waveform_error(pcpg.Pattern.load(out), demo.time, demo.angles), abs=1e-4)


def test_a_played_csv_starts_at_zero_and_is_learned_back(tmp_path):
    pattern = pcpg.Pattern.from_components(2 * np.pi * 1.2, {
        "LShoulderPitch": (0.8, [(1, 0.3, 0.0), (2, 0.08, 1.0)]),
        "LElbowRoll": (-0.9, [(1, 0.25, 2.0)])})
    pattern.save(tmp_path / "p.json")
    csv = tmp_path / "played.csv"
    r = run("play", tmp_path / "p.json", "--duration", "15", "--dt", "0.01", "-o", csv)
    assert r.returncode == 0, r.stderr
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(15.0)
    assert np.allclose(np.diff(data[:, 0]), 0.01)
    assert data[0, 2] == pytest.approx(pattern.sample(np.array([0.0]))[0, 0], abs=1e-9)  # the state at t = 0
    for fmt in ([], ["--format", "angles"]):
        back = tmp_path / f"back{len(fmt)}.json"
        r = run("learn", csv, *fmt, "-o", back)
        assert r.returncode == 0, r.stderr
        learned = pcpg.Pattern.load(back)
        assert learned.channel_names == pattern.channel_names  # phase, velocities, accelerations left out
        assert learned.frequency_hz == pytest.approx(1.2, rel=0.005)


def test_a_generator_with_a_too_large_step_raises_a_pcpg_error():
    from pcpg.errors import OptionError, PcpgError

    p = pcpg.Pattern.from_components(2 * np.pi, {"a": (0.0, [(1, 1.0, 0.0), (9, 0.1, 0.0)])})
    with pytest.raises(PcpgError, match="too large for the highest harmonic") as info:
        pcpg.PatternGenerator(p, dt=0.5)
    assert isinstance(info.value, OptionError)
    with pytest.raises(PcpgError):
        pcpg.PatternGenerator(p, dt=-1.0)


def test_components_give_the_harmonic_as_an_int():
    p = pcpg.Pattern.from_components(2.0, {"a": (0.0, [(1, 0.5, 0.1), (3, 0.2, -0.4)])})
    rows = list(p.components("a"))
    assert [type(r.harmonic) for r in rows] == [int, int]
    assert rows[1] == (3, 0.2, -0.4) and rows[1].amplitude == 0.2
    k, a, ph = p.components("a").T  # still an array: columns, slices, arithmetic
    assert k.tolist() == [1.0, 3.0] and p.components(0)[:, 1].sum() == pytest.approx(0.7)
    assert np.asarray(p.components("a")).shape == (2, 3)
