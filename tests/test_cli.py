"""The ``pcpg`` command line, driven in subprocesses (``python -m pcpg``) on small inputs.

Every failure a user can meet is checked for its exit code (1: fix the input, 2: wrong usage),
for a message that names the problem, and for leaving no partial output behind.
"""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from sim_helpers import needs_dart

from pcpg.builtin_demo import write_default_recording


def run(*args, cwd=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "pcpg", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("cli")


@pytest.fixture(scope="module")
def recording(work):
    """The generated Kinect drumming recording (both arms, ~25 s at 30 fps)."""
    path = work / "drumming.kinect.txt"
    meta = write_default_recording(path, seed=3)
    return path, meta


@pytest.fixture(scope="module")
def learned(work, recording):
    """A pattern of two left-arm joints learned through ``pcpg learn``."""
    out = work / "left.json"
    r = run("learn", recording[0], "--arms", "left", "--joints", "ShoulderPitch,ElbowRoll", "-o", out)
    return r, out


def _listing(d: Path) -> set[str]:
    return {p.name for p in d.iterdir()}


# -- general ------------------------------------------------------------------------------------
def test_version():
    r = run("--version")
    assert r.returncode == 0
    from pcpg import __version__

    assert r.stdout.strip() == f"pcpg {__version__}"


@pytest.mark.parametrize("command", [[], ["learn"], ["learn-batch"], ["inspect"], ["play"], ["simulate"], ["demo"]])
def test_help_everywhere(command):
    r = run(*command, "--help")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: pcpg")
    assert "--quiet" in r.stdout and "--verbose" in r.stdout


def test_no_command_is_a_usage_error():
    for args in ([], ["-v"]):
        r = run(*args)
        assert r.returncode == 2
        assert "usage:" in r.stderr and "give a command" in r.stderr
        for command in ("learn", "inspect", "play", "simulate", "demo"):
            assert command in r.stderr


def test_unknown_option_is_a_usage_error(work, recording):
    out = work / "unknown.json"
    r = run("learn", recording[0], "--no-such-option", "-o", out)
    assert r.returncode == 2
    assert "--no-such-option" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("args, word", [
    (["play", "x.json", "--speed", "-1"], "--speed"),
    (["play", "x.json", "--duration", "abc"], "--duration"),
    (["simulate", "x.json", "--scene", "moon"], "--scene"),
    (["learn", "x.txt", "--method", "magic"], "--method"),
    (["learn", "x.txt", "--arms", "three"], "--arms"),
    (["learn", "x.txt", "--band", "3,1"], "--band"),
    (["learn", "x.txt", "--max-rounds", "0"], "--max-rounds"),
])
def test_bad_values_are_usage_errors(args, word):
    r = run(*args)
    assert r.returncode == 2
    assert word in r.stderr


# -- learn --------------------------------------------------------------------------------------
def test_learn_writes_a_pattern_and_the_rounds_table(learned, recording):
    r, out = learned
    assert r.returncode == 0, r.stderr
    import pcpg

    p = pcpg.Pattern.load(out)
    assert p.channel_names == ("LShoulderPitch", "LElbowRoll")
    true_hz = recording[1]["frequency_hz"]
    assert abs(p.frequency_hz - true_hz) / true_hz < 0.02
    lines = r.stdout.splitlines()
    assert lines[0].split()[:2] in (["round", "oscillators"], ["#", "osc."])  # short headers when narrow
    assert "fundamental" in lines[0] and "error" in lines[0] and "decision" in lines[0]
    rounds = p.provenance["rounds"]
    # one line a round, one after the other, each within the width (100 columns off a terminal)
    assert all(ln[:5].strip()[:1].isdigit() for ln in lines[1:1 + len(rounds)])
    assert not lines[1 + len(rounds)][:5].strip()[:1].isdigit()
    assert all(len(ln) < 100 for ln in lines[:1 + len(rounds)])
    assert f"{true_hz:.2f}" in r.stdout or f"{p.frequency_hz:.3f} Hz" in r.stdout
    assert f"wrote {out}" in r.stdout
    assert not [n for n in _listing(out.parent) if n.startswith(".")], "temporary files left behind"
    # one line on what the retargeting left, without -v
    line = next(ln for ln in lines if ln.startswith("retargeting: "))
    assert "elbow error" in line and "° RMS" in line and "at a limit: " in line


def test_learn_progress_on_a_pipe_is_a_few_plain_lines(learned):
    r, out = learned
    progress = [ln for ln in r.stderr.splitlines() if ln.startswith("learning")]
    assert 1 <= len(progress) <= 20
    assert "\r" not in r.stderr
    assert "simulated" in progress[-1] and "100 %" in progress[-1]


@pytest.mark.parametrize("method", ["pool", "fourier"])
def test_learn_other_methods(work, recording, method):
    out = work / f"{method}.json"
    r = run("learn", recording[0], "--arms", "right", "--joints", "RShoulderPitch", "--method", method, "-o", out)
    assert r.returncode == 0, r.stderr
    import pcpg

    assert pcpg.Pattern.load(out).provenance["method"] == method


def test_learn_help_is_generated_from_the_options_classes():
    """Every option of every method with a flag is listed, with the methods it applies to and the
    default its class (and so the core's struct) holds."""
    import dataclasses
    import re

    import pcpg
    from pcpg.options import OPTIONS

    r = run("learn", "--help")
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    for method, cls in OPTIONS.items():
        for f in dataclasses.fields(cls):
            if f.metadata.get("cli"):
                assert f"--{f.name.replace('_', '-')}" in text, f.name
    assert re.search(r"--max-rounds N rsl: budget of repeated-suggestion rounds .*?\(default: "
                     rf"{pcpg.RslOptions().max_rounds}\)", text)
    assert re.search(r"--harmonics N afs, fourier: ", text)
    assert "gains and initial_frequencies are set from Python" in text


def test_learn_integrator_is_passed_on_and_refused_for_the_fit(work, recording):
    out = work / "auto.json"
    r = run("learn", recording[0], "--arms", "right", "--joints", "RShoulderPitch", "--integrator", "euler", "-o", out)
    assert r.returncode == 0, r.stderr
    import pcpg

    provenance = pcpg.Pattern.load(out).provenance
    assert provenance["options"]["integrator"] == "euler"
    assert {r["integrator"] for r in provenance["rounds"]} == {"euler"}
    r = run("learn", recording[0], "--method", "fourier", "--integrator", "rk4", "-o", work / "no.json")
    assert r.returncode == 2 and "--integrator applies to --method rsl or --method pool or --method afs, not to " \
        "--method fourier" in r.stderr
    r = run("learn", recording[0], "--method", "fourier", "--max-rounds", "3", "-o", work / "no.json")
    assert r.returncode == 2 and "--max-rounds applies to --method rsl, not to --method fourier" in r.stderr
    r = run("learn", recording[0], "--method", "fourier", "--period", "-1", "-o", work / "no.json")
    assert r.returncode == 2 and "--period must be > 0" in r.stderr
    assert not (work / "no.json").exists()


def test_learn_quiet_prints_nothing(work, recording):
    out = work / "quiet.json"
    r = run("learn", recording[0], "--arms", "left", "--joints", "LShoulderPitch", "--quiet", "-o", out)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == ""
    assert out.exists()


def test_learn_missing_recording(work):
    out = work / "missing.json"
    r = run("learn", work / "no-such-recording.txt", "-o", out)
    assert r.returncode == 1
    assert "no-such-recording.txt" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_learn_missing_recording_verbose_shows_the_traceback(work):
    r = run("learn", work / "no-such-recording.txt", "-o", work / "missing.json", "--verbose")
    assert r.returncode == 1
    assert "Traceback" in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("pcpg learn: error:")


def _angle_table(path, values):
    t = np.arange(values.shape[0]) / 30.0
    with open(path, "w") as fh:
        fh.write("time,LShoulderPitch,LElbowRoll\n")
        for ti, row in zip(t, values):
            fh.write(f"{ti:.4f},{row[0]:.6f},{row[1]:.6f}\n")


def test_learn_a_recording_without_rhythm(work):
    rec = work / "random_walk.csv"
    rng = np.random.default_rng(1)
    _angle_table(rec, np.cumsum(rng.normal(0.0, 0.01, (600, 2)), axis=0) + [1.0, -1.0])
    out = work / "random_walk.json"
    r = run("learn", rec, "-o", out)
    assert r.returncode == 1
    msg = r.stderr.strip().splitlines()[-1]
    assert msg.startswith("pcpg learn: error:")
    assert "random_walk.csv" in msg
    assert "periodic" in msg or "rhythm" in msg
    assert not out.exists()
    assert not [n for n in _listing(work) if n.startswith(".random_walk")]


def test_learn_a_still_recording(work):
    rec = work / "still.csv"
    _angle_table(rec, np.tile([1.0, -1.0], (600, 1)))
    out = work / "still.json"
    r = run("learn", rec, "-o", out)
    assert r.returncode == 1
    assert "still.csv" in r.stderr
    assert not out.exists()


def test_learn_unknown_joint(work, recording):
    out = work / "joint.json"
    r = run("learn", recording[0], "--joints", "LKnee", "-o", out)
    assert r.returncode == 1
    assert "LKnee" in r.stderr and "LShoulderPitch" in r.stderr
    assert not out.exists()


def test_learn_into_a_missing_directory(work, recording):
    out = work / "no" / "such" / "dir" / "p.json"
    r = run("learn", recording[0], "--joints", "LShoulderPitch", "-o", out)
    assert r.returncode == 1
    assert "does not exist" in r.stderr
    assert not (work / "no").exists()


# -- inspect ------------------------------------------------------------------------------------
def test_inspect_text(learned):
    _, path = learned
    r = run("inspect", path)
    assert r.returncode == 0, r.stderr
    import pcpg

    p = pcpg.Pattern.load(path)
    assert f"{p.fundamental:.4f} rad/s" in r.stdout
    assert f"{p.frequency_hz:.4f} Hz" in r.stdout
    assert f"{p.period:.4f} s" in r.stdout
    for name in p.channel_names:
        assert name in r.stdout
    assert "rsl" in r.stdout and "rounds" in r.stdout


def test_inspect_json(learned):
    _, path = learned
    r = run("inspect", path, "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    import pcpg

    p = pcpg.Pattern.load(path)
    assert s["fundamental_rad_s"] == pytest.approx(p.fundamental)
    assert s["fundamental_hz"] == pytest.approx(p.frequency_hz)
    assert s["period_s"] == pytest.approx(p.period)
    assert [c["name"] for c in s["channels"]] == list(p.channel_names)
    for i, c in enumerate(s["channels"]):
        assert len(c["components"]) == len(p.components(i))
    assert s["provenance"]["method"] == "rsl"
    assert s["provenance"]["rounds"] == len(p.provenance["rounds"])


def test_inspect_missing_file(work):
    r = run("inspect", work / "nothing.json")
    assert r.returncode == 1
    assert "nothing.json" in r.stderr and "no such" in r.stderr


@pytest.fixture(scope="module")
def malformed(work):
    path = work / "malformed.json"
    path.write_text('{"format": "pcpg-pattern", "version": 1, "fundamental": "fast"', encoding="utf-8")
    return path


def test_inspect_malformed_pattern(malformed):
    r = run("inspect", malformed)
    assert r.returncode == 1
    line = r.stderr.strip()
    assert line.startswith("pcpg inspect: error:") and "malformed.json" in line
    assert len(line.splitlines()) == 1


# -- play ---------------------------------------------------------------------------------------
def test_play_writes_the_trajectory(work, learned):
    _, path = learned
    out = work / "play.csv"
    r = run("play", path, "--duration", "1.5", "--speed", "1.2", "--amplitude", "0.8", "--dt", "0.002", "-o", out)
    assert r.returncode == 0, r.stderr
    header = out.read_text().splitlines()[0].split(",")
    assert header[:2] == ["time", "phase"]
    assert "LShoulderPitch" in header and "LElbowRoll.velocity" in header
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (751, 2 + 3 * 2)  # t = 0, 0.002, ..., 1.5
    assert data[0, 0] == 0.0 and np.allclose(np.diff(data[:, 0]), 0.002)
    assert str(out) in r.stdout


def test_play_malformed_pattern_leaves_no_output(work, malformed):
    out = work / "bad-play.csv"
    r = run("play", malformed, "-o", out)
    assert r.returncode == 1
    assert "malformed.json" in r.stderr
    assert not out.exists()


def test_play_failure_keeps_an_existing_output(work, malformed):
    out = work / "keep.csv"
    out.write_text("previous result\n")
    r = run("play", malformed, "-o", out)
    assert r.returncode == 1
    assert out.read_text() == "previous result\n"


def test_play_step_too_large(work, learned):
    _, path = learned
    out = work / "coarse.csv"
    r = run("play", path, "--dt", "0.5", "-o", out)
    assert r.returncode == 1
    assert "--dt" in r.stderr
    assert not out.exists()


def test_play_too_fast_names_the_speed_and_the_step_that_would_work(work, learned):
    import re

    _, path = learned
    out = work / "fast.csv"
    r = run("play", path, "--speed", "100", "-o", out)
    assert r.returncode == 1 and not out.exists()
    assert "kMaxPhaseStep" not in r.stderr and "set_frequency_scale" not in r.stderr  # the core's words
    said = re.search(r"use --speed ([\d.]+) or less, or --dt ([\d.e-]+) or less", r.stderr)
    assert said, r.stderr
    assert run("play", path, "--speed", said.group(1), "--duration", "1", "-o", out).returncode == 0
    assert run("play", path, "--speed", "100", "--dt", said.group(2), "--duration", "0.01", "-o", out).returncode == 0


# -- simulate -----------------------------------------------------------------------------------
@needs_dart
def test_simulate_without_scene(work, learned):
    _, path = learned
    out = work / "sim-none"
    r = run("simulate", path, "--scene", "none", "--duration", "1", "--quick", "-o", out)
    assert r.returncode == 0, r.stderr
    names = _listing(out)
    for f in ("metrics.json", "trajectories.csv", "tracking.png", "robot.gif", "report.html", "fig_tracking.png"):
        assert f in names
    assert "fig_drum.png" not in names
    m = json.loads((out / "metrics.json").read_text())["metrics"]
    assert m["duration_s"] == pytest.approx(1.0)
    assert "tracking" in r.stdout and "drum" not in r.stdout
    assert not [n for n in _listing(work) if n.startswith(".sim-none")]


@needs_dart
def test_simulate_drum(work, learned):
    _, path = learned
    out = work / "sim-drum"
    r = run("simulate", path, "--scene", "drum", "--duration", "1.5", "--quick", "--no-report", "-o", out)
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())["metrics"]
    assert "drum" in m
    assert "hits of" in r.stdout
    assert "report.html" not in _listing(out)


def test_simulate_malformed_pattern_leaves_no_directory(work, malformed):
    out = work / "sim-bad"
    r = run("simulate", malformed, "--duration", "1", "-o", out)
    assert r.returncode == 1
    assert "malformed.json" in r.stderr
    assert not out.exists()
    assert not [n for n in _listing(work) if n.startswith(".sim-bad")]


def test_simulate_a_pattern_of_other_channels(work):
    import pcpg

    path = work / "knee.json"
    pcpg.Pattern.from_components(6.0, {"LKnee": (0.0, [(1, 0.2, 0.0)])}).save(path)
    out = work / "sim-knee"
    r = run("simulate", path, "--duration", "1", "-o", out)
    assert r.returncode == 1
    assert "LKnee" in r.stderr
    assert not out.exists()


# -- in-process pieces ----------------------------------------------------------------------------
def test_progress_on_a_terminal_rewrites_one_line():
    from pcpg.cli import Progress

    stream = io.StringIO()
    bar = Progress(stream, tty=True, rate=1e9)
    for rnd in range(2):
        for k in range(5):
            bar({"stage": "learn", "round": rnd, "simulated": 10.0 * k, "total": 40.0, "overall": 40.0 * rnd + 10 * k})
    bar.close()
    text = stream.getvalue()
    assert text.count("\r") >= 10
    assert text.count("\n") == 2  # each finished round keeps its line
    assert "round  1" in text and "100 %" in text


def test_progress_off_a_terminal_prints_a_line_per_round():
    from pcpg.cli import Progress

    stream = io.StringIO()
    bar = Progress(stream, tty=False)
    for rnd in range(3):
        for k in range(50):
            bar({"stage": "learn", "round": rnd, "simulated": float(k), "total": 50.0})
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 3 and "\r" not in stream.getvalue()
    assert all("100 %" in ln for ln in lines)


def test_rounds_table_marks_the_kept_round():
    from pcpg.rounds import rounds_table

    rounds = [{"round": 0, "oscillators": [8, 8], "frequencies": [[1, 2, 3], [1]], "fundamental": 2 * np.pi,
               "error": 0.3, "decision": "next round"},
              {"round": 1, "oscillators": [3, 2], "frequencies": [[1, 2], [1]], "fundamental": 4 * np.pi,
               "error": 0.01, "loop_error": 0.0071, "decision": "stop: error under tolerance", "best": True}]
    text = rounds_table(rounds, width=100)
    lines = text.splitlines()
    assert "1.000 Hz" in lines[1] and "2.000 Hz" in lines[2]
    assert "loop error" in lines[0] and "0.0071" in lines[2] and "0.0100" in lines[2]
    assert "  -  " in lines[1]  # a round without loop_error (a pattern file of an earlier version)
    assert all(len(ln) <= 100 for ln in lines)
    assert lines[2].lstrip().startswith("1*")
    assert "16 (8/joint) -> 4" in lines[1]
    assert "stop: error under tolerance" in lines[2]


def test_rounds_table_full_wraps_long_decisions_under_their_column():
    from pcpg.rounds import rounds_table

    decision = ("next round: fundamental moved to 1.82 Hz; error 0.0763 above tolerance; 9 oscillator(s) "
                "suggested where the residual holds energy; loop spliced at a whole number of periods")
    rounds = [{"round": 0, "oscillators": [8], "frequencies": [[1, 2]], "fundamental": 2 * np.pi, "error": 0.3,
               "decision": decision}]
    lines = rounds_table(rounds, width=100, full=True).splitlines()
    column = lines[0].index("decision")
    body = [ln for ln in lines[1:] if ln[:column].strip() == "" or ln.lstrip().startswith("0 ")]
    assert len(body) > 1 and all(len(ln) <= 100 for ln in lines)
    assert " ".join(ln[column:] for ln in body) == decision
    assert "+N suggested" not in " ".join(lines)  # no legend of short forms under full decisions


LONG_DECISIONS = [
    "next round: first estimate of the fundamental 1.817 Hz; error 0.0963 above tolerance; 9 oscillator(s) "
    "suggested where the residual holds energy; 4 oscillator(s) restarted at their harmonic of the fundamental; "
    "the beat is steady (phase within 0.12 rad of it): back to the demonstration itself; loop spliced at a whole "
    "number of periods",
    "next round: error 0.0796 above tolerance; 9 oscillator(s) suggested where the residual holds energy; 4 "
    "oscillator(s) restarted at their harmonic of the fundamental; loop spliced at a whole number of periods",
    "stop: round budget spent (6 rounds)",
]


@pytest.mark.parametrize("width", [60, 80, 100, 160])
def test_rounds_table_gives_each_round_one_line_that_fits_and_the_legend_once(width):
    from pcpg.rounds import rounds_table

    rounds = [{"round": k, "oscillators": [5, 5, 4, 4, 3, 3, 2, 1], "frequencies": [[1, 2, 3]] * 8,
               "fundamental": 11.4177, "error": 0.08, "loop_error": 0.019, "decision": d, "best": k == 1}
              for k, d in enumerate(LONG_DECISIONS)]
    lines = rounds_table(rounds, width=width).splitlines()
    assert all(len(ln) < width for ln in lines), width  # the terminal's last column is left free
    rows = [ln for ln in lines[1:] if ln.lstrip()[:1].isdigit()]
    assert [r.split()[0] for r in rows] == ["0", "1*", "2"]  # one line per round
    assert lines.index(rows[-1]) == 3  # no continuation lines between the rounds
    legend = " ".join(lines[4:])
    assert legend.count("the round whose pattern is kept") == 1 and "+N suggested" in legend
    if width >= 160:  # room enough: the short forms whole
        assert rows[1].endswith("next: above tol., +9 suggested, 4 retuned, spliced")
        assert rows[2].endswith("stop: budget of 6 rounds spent")
    else:
        assert any(r.endswith("...") for r in rows)


def test_short_decisions_keep_every_number():
    from pcpg.rounds import short_decision

    text = short_decision(LONG_DECISIONS[0])
    assert text == "next: estimate 1.817 Hz, above tol., +9 suggested, 4 retuned, steady beat, spliced"
    assert short_decision("stop: error 0.041 <= tolerance with a stable fundamental") == \
        "stop: within tol., stable"
    drift = short_decision("next round: tempo drifts (phase up to 0.71 rad off a steady beat): demonstration "
                           "resampled to its mean tempo; loop spliced at a whole number of periods")
    assert drift == "next: tempo drift 0.71 rad: resampled, spliced"
    raised = short_decision("next round: the oscillators' 0.6124 Hz taken 3 times faster (the demonstration "
                            "repeats as well a third of that period later); first estimate of the fundamental "
                            "1.837 Hz; error 0.235 above tolerance")
    assert raised == "next: 0.6124 Hz x3, estimate 1.837 Hz, above tol."
    anchored = short_decision("next round: the oscillators' 1.631 Hz taken at the recording's estimate 1.574 Hz "
                              "(the demonstration repeats better one estimated period later); first estimate of "
                              "the fundamental 1.574 Hz")
    assert anchored == "next: 1.631 Hz -> 1.574 Hz, estimate 1.574 Hz"
    assert short_decision("something new") == "something new"  # an unknown decision passes unchanged


def test_console_script_is_declared_and_installed():
    root = Path(__file__).resolve().parents[1]
    assert 'pcpg = "pcpg.cli:main"' in (root / "pyproject.toml").read_text()
    script = Path(sys.executable).with_name("pcpg.exe" if os.name == "nt" else "pcpg")
    if not script.exists():
        pytest.skip(f"no console script beside {sys.executable} (pcpg not pip-installed here)")
    r = subprocess.run([str(script), "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith("pcpg ")


# -- output directories ---------------------------------------------------------------------------
def test_learn_with_a_report(work, recording):
    out, rep = work / "reported.json", work / "learn-report"
    r = run("learn", recording[0], "--arms", "left", "--joints", "ShoulderPitch,ElbowRoll", "--report", rep, "-o", out)
    assert r.returncode == 0, r.stderr
    assert {"report.html", "fig_demonstration.png", "fig_learning.png", "fig_period.png"} <= _listing(rep)
    assert f"report: {rep / 'report.html'}" in r.stdout
    assert "The rhythm in the recording" in (rep / "report.html").read_text(encoding="utf-8")


def _waving_table(path, duration, period=1.1):
    """The left arm waving (ShoulderPitch and ElbowRoll) for ``duration`` s."""
    t = np.arange(0.0, duration, 1 / 30.0)
    _angle_table(path, np.stack([0.8 + 0.4 * np.sin(2 * np.pi * t / period),
                                 -1.0 + 0.3 * np.cos(2 * np.pi * t / period)], axis=1))


def _single_raise_table(path):
    """The left arm raised once and held up: no rhythm."""
    t = np.arange(0.0, 6.0, 1 / 30.0)
    s = np.clip((t - 1.5) / 2.0, 0.0, 1.0)
    s = s * s * (3 - 2 * s)
    _angle_table(path, np.stack([1.4 - 1.6 * s, -1.0 + 0.4 * s], axis=1))


@pytest.mark.parametrize("kind, write, words", [
    ("raise", _single_raise_table, "no periodic component found"),
    ("one-period", lambda p: _waving_table(p, 1.2), "no periodic component found"),
    ("too-short", lambda p: _waving_table(p, 1.9), "holds only"),
])
def test_a_failed_learn_with_a_report_explains_why(work, kind, write, words):
    import base64
    import html as _html

    rec, out, rep = work / f"{kind}.csv", work / f"{kind}.json", work / f"{kind}-report"
    write(rec)
    r = run("learn", rec, "--report", rep, "-o", out)
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    errors = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(errors) == 1 and errors[0].startswith(f"pcpg learn: error: {rec}: ") and words in errors[0]
    # no hint towards a method that would refuse it too (fourier) or write a rhythm that is not there (afs)
    assert "--method" not in errors[0]
    assert r.stdout.splitlines() == [f"report: {rep / 'report.html'} (why learning failed)"]
    assert not out.exists(), "a pattern was written"
    assert _listing(rep) == {"report.html", "report.json", "fig_recording.png", "fig_period.png"}
    assert not [n for n in _listing(work) if n.startswith(f".{kind}")], "temporary files left behind"
    page = (rep / "report.html").read_text(encoding="utf-8")
    reason = errors[0].split(f"{rec}: ", 1)[1]
    text = _html.unescape(page)
    assert reason in text and text.index(reason) < text.index("Key numbers")
    assert 'alt="autocorrelation of the demonstration with the period estimate"' in page
    embedded = [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)]
    assert (rep / "fig_period.png").read_bytes() in embedded
    assert json.loads((rep / "report.json").read_text())["failed"] is True


def test_a_report_that_cannot_be_drawn_does_not_hide_the_learning_error(work, monkeypatch, capsys):
    from pcpg import cli, report

    rec, rep = work / "broken-raise.csv", work / "broken-report"
    _single_raise_table(rec)

    def broken(*args, **kwargs):
        raise RuntimeError("drawing failed")

    monkeypatch.setattr(report, "write_failure_report", broken)
    code = cli.main(["learn", str(rec), "--report", str(rep), "-o", str(work / "broken.json")])
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    assert "the report could not be written: RuntimeError: drawing failed" in err
    assert err.strip().splitlines()[-1].startswith(f"pcpg learn: error: {rec}: no periodic component found")
    assert "Traceback" not in err
    assert not rep.exists() and not [n for n in _listing(work) if n.startswith(".broken-report")]


def test_a_failed_learn_replaces_an_earlier_report(work, recording):
    rep = work / "again-report"
    r = run("learn", recording[0], "--arms", "left", "--joints", "ShoulderPitch", "--report", rep,
            "-o", work / "again.json")
    assert r.returncode == 0, r.stderr
    rec = work / "again-raise.csv"
    _single_raise_table(rec)
    r = run("learn", rec, "--report", rep, "-o", work / "again.json", "--quiet", "--band", "0.5,3")
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and r.stderr.startswith("pcpg learn: error:")
    assert "fig_learning.png" not in _listing(rep)  # the whole directory is the failure's report
    numbers = json.loads((rep / "report.json").read_text())
    assert numbers["failed"] is True
    assert numbers["learning: band of the fundamental"] == [0.5, 3.0]  # the band the learner was given


def test_an_existing_directory_of_other_files_is_not_replaced(work, learned):
    _, path = learned
    mine = work / "my-files"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious\n")
    r = run("simulate", path, "--duration", "1", "-o", mine)
    assert r.returncode == 1
    assert "my-files" in r.stderr and "did not write" in r.stderr
    assert _listing(mine) == {"thesis.tex"}
    r = run("demo", "-o", mine)
    assert r.returncode == 1
    assert _listing(mine) == {"thesis.tex"}


def test_the_current_directory_is_never_an_output_directory(work):
    r = run("demo", "-o", ".", cwd=work)
    assert r.returncode == 1
    assert "current" in r.stderr


@needs_dart
def test_an_earlier_output_is_replaced_whole(work, learned):
    _, path = learned
    out = work / "sim-again"
    for scene in ("drum", "none"):
        r = run("simulate", path, "--scene", scene, "--duration", "0.5", "--quick", "--no-report", "-o", out)
        assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["config"]["scene"] is None
    assert not [n for n in _listing(work) if n.startswith(".sim-again")]


@pytest.mark.skipif(os.name == "nt", reason="POSIX permissions")
def test_outputs_get_the_usual_permissions(work, learned):
    _, path = learned
    out = work / "perm.csv"
    r = run("play", path, "--duration", "0.1", "-o", out)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_mode & 0o044, "the trajectory is readable only by its owner"
    rep = work / "perm-report"
    r = run("learn", work.parent / "none.txt", "--report", rep, "-o", work / "perm.json")
    assert r.returncode == 1 and not rep.exists()
