"""The numbered examples run, quickly, and write what they promise; a number means the same topic
in Python (examples/*.py) and C++ (examples/cpp/*.cpp). The C++ examples run under ctest
(tests/cpp/run.sh) and against the installed package (examples/cpp/run_installed.sh)."""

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


#: Each number's topic and its example in each language (None: that language has none). Python
#: has no online learner in its public API (pcpg.learn learns a whole recording) and C++ no
#: simulator, so 03 is C++ only and 04 Python only.
TOPICS = {
    "01": ("playback", "01_playback.py", "01_playback.cpp"),
    "02": ("learning a pattern (repeated suggestion learning)", "02_learn_from_recording.py", "02_learn_from_signal.cpp"),
    "03": ("online learning", None, "03_online_learning.cpp"),
    "04": ("simulation", "04_simulate.py", None),
}


def test_the_examples_are_numbered_alike_in_both_languages():
    python = sorted(p.name for p in EXAMPLES.glob("*.py"))
    cpp = sorted(p.name for p in (EXAMPLES / "cpp").glob("*.cpp"))
    assert python == sorted(py for _, py, _ in TOPICS.values() if py)
    assert cpp == sorted(c for _, _, c in TOPICS.values() if c)
    for number, (_, py, c) in TOPICS.items():
        for name in (py, c):
            assert name is None or name.startswith(number + "_"), (number, name)


def test_every_cpp_example_is_built_tested_and_run_against_the_installed_package():
    cmake = (EXAMPLES / "cpp" / "CMakeLists.txt").read_text()
    installed = (EXAMPLES / "cpp" / "run_installed.sh").read_text()
    for _, _, c in TOPICS.values():
        if c:
            stem = c[:-len(".cpp")]
            assert f" {stem}" in cmake.split("foreach(example", 1)[1].split(")", 1)[0], stem
            assert f"add_test(NAME example.{stem} " in cmake, stem
            assert f'"$work/examples/{stem}"' in installed, stem


def test_02_learn_from_the_builtin_demonstration(tmp_path):
    r = run_example("02_learn_from_recording.py", "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    import pcpg

    p = pcpg.Pattern.load(tmp_path / "pattern.json")
    assert 1.4 < p.frequency_hz < 2.1  # the generated drummer plays at 1.5-2 Hz
    assert "round 0" in r.stdout and "frequency error" in r.stdout


def test_02_learn_from_a_recording_given_on_the_command_line(tmp_path):
    from pcpg.builtin_demo import write_default_recording

    rec = tmp_path / "take.kinect.txt"
    meta = write_default_recording(rec, seed=5)
    r = run_example("02_learn_from_recording.py", rec, "--arms", "right", "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    import pcpg

    p = pcpg.Pattern.load(tmp_path / "out" / "pattern.json")
    assert all(n.startswith("R") for n in p.channel_names)
    assert abs(p.frequency_hz - meta["frequency_hz"]) / meta["frequency_hz"] < 0.03


def test_01_playback(tmp_path):
    r = run_example("01_playback.py", "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    png = tmp_path / "modulation.png"
    assert png.stat().st_size > 20_000
    from matplotlib.image import imread

    assert imread(str(png)).std() > 0.05
    assert "speed x1.5" in r.stdout and "amplitude x0.5" in r.stdout


@needs_dart
def test_04_simulate(tmp_path):
    r = run_example("04_simulate.py", "-o", tmp_path, "--duration", "2")
    assert r.returncode == 0, r.stderr
    for f in ("metrics.json", "robot.gif", "tracking.png", "trajectories.csv"):
        assert (tmp_path / "simulation" / f).stat().st_size > 1000, f
    assert "drum:" in r.stdout


def test_02_on_a_recording_without_rhythm_ends_with_the_reason_not_a_traceback(tmp_path):
    import numpy as np

    t = np.arange(0, 6, 1 / 30)
    raise_once = 0.3 + 0.8 / (1 + np.exp(-(t - 3) * 3))  # the arm raised once and held up
    rec = tmp_path / "raise.csv"
    rec.write_text("time,LShoulderPitch,LElbowRoll\n" + "\n".join(
        f"{a:.4f},{b:.5f},{-0.5 - 0.2 * b:.5f}" for a, b in zip(t, raise_once)) + "\n")
    r = run_example("02_learn_from_recording.py", rec, "-o", tmp_path / "out")
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    assert r.stderr.startswith(f"nothing learned: {rec}: ")  # the learner's reason, naming the file
    assert not (tmp_path / "out" / "pattern.json").exists()
