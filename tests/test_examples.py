"""The numbered Python examples run, quickly, and write what they promise."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from sim_helpers import needs_dart

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name, *args, timeout=120):
    return subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "MPLBACKEND": "Agg"})


def test_the_examples_are_numbered():
    names = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert names[:3] == ["01_learn_from_recording.py", "02_modulate_playback.py", "03_simulate.py"]
    for n in names:
        assert n[:2].isdigit() and n[2] == "_"


def test_01_learn_from_the_builtin_demonstration(tmp_path):
    r = run_example("01_learn_from_recording.py", "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    import pcpg

    p = pcpg.Pattern.load(tmp_path / "pattern.json")
    assert 1.4 < p.frequency_hz < 2.1  # the generated drummer plays at 1.5-2 Hz
    assert "round 0" in r.stdout and "frequency error" in r.stdout


def test_01_learn_from_a_recording_given_on_the_command_line(tmp_path):
    from pcpg.builtin_demo import write_default_recording

    rec = tmp_path / "take.kinect.txt"
    meta = write_default_recording(rec, seed=5)
    r = run_example("01_learn_from_recording.py", rec, "--arms", "right", "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    import pcpg

    p = pcpg.Pattern.load(tmp_path / "out" / "pattern.json")
    assert all(n.startswith("R") for n in p.channel_names)
    assert abs(p.frequency_hz - meta["frequency_hz"]) / meta["frequency_hz"] < 0.03


def test_02_modulate_playback(tmp_path):
    r = run_example("02_modulate_playback.py", "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    png = tmp_path / "modulation.png"
    assert png.stat().st_size > 20_000
    from matplotlib.image import imread

    assert imread(str(png)).std() > 0.05
    assert "speed x1.5" in r.stdout and "amplitude x0.5" in r.stdout


@needs_dart
def test_03_simulate(tmp_path):
    r = run_example("03_simulate.py", "-o", tmp_path, "--duration", "2")
    assert r.returncode == 0, r.stderr
    for f in ("metrics.json", "robot.gif", "tracking.png", "trajectories.csv"):
        assert (tmp_path / "simulation" / f).stat().st_size > 1000, f
    assert "drum:" in r.stdout


def test_01_on_a_recording_without_rhythm_ends_with_the_reason_not_a_traceback(tmp_path):
    import numpy as np

    t = np.arange(0, 6, 1 / 30)
    raise_once = 0.3 + 0.8 / (1 + np.exp(-(t - 3) * 3))  # the arm raised once and held up
    rec = tmp_path / "raise.csv"
    rec.write_text("time,LShoulderPitch,LElbowRoll\n" + "\n".join(
        f"{a:.4f},{b:.5f},{-0.5 - 0.2 * b:.5f}" for a, b in zip(t, raise_once)) + "\n")
    r = run_example("01_learn_from_recording.py", rec, "-o", tmp_path / "out")
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    assert r.stderr.startswith(f"nothing learned: {rec}: ")  # the learner's reason, naming the file
    assert not (tmp_path / "out" / "pattern.json").exists()
