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
def test_every_method_prints_the_cycle_fidelity_of_pcpg_metrics(kinect, tmp_path, method):
    out = tmp_path / f"{method}.json"
    r = run("learn", kinect, "--arms", "right", "--joints", "RShoulderPitch,RElbowRoll", "--method", method, "-o", out)
    assert r.returncode == 0, r.stderr
    said = re.search(r"fidelity: .* (\d+) cycles: error ([\d.]+), the person's own variation ([\d.]+) \(([\d.]+)x",
                     r.stdout)
    assert said, r.stdout
    demo = pcpg.load_demonstration(kinect, arms="right").select(["RShoulderPitch", "RElbowRoll"])
    from pcpg.metrics import cycle_fidelity

    fid = cycle_fidelity(pcpg.Pattern.load(out), demo.time, demo.angles)
    assert int(said.group(1)) == fid.cycles
    assert [float(said.group(k)) for k in (2, 3, 4)] == pytest.approx([fid.error, fid.variation, fid.ratio], abs=6e-3)
    assert "waveform error" not in r.stdout  # one measure shown, not two beside each other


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


# -- loader options are flags, and messages name them --------------------------------------------
def test_every_loader_option_the_readme_documents_is_a_learn_and_learn_batch_flag():
    for command in ("learn", "learn-batch"):
        r = run(command, "--help")
        for flag in ("--frame-rate", "--up-axis", "--units", "--min-confidence", "--angle-units", "--time-units",
                     "--joint-map", "--format", "--arms", "--mirror"):
            assert flag in r.stdout, (command, flag)


def test_a_message_names_the_flag_on_the_command_line_and_the_keyword_in_python(tmp_path):
    t = np.arange(600) / 30.0
    table = tmp_path / "no-time.csv"
    table.write_text("LShoulderPitch,LElbowRoll\n" + "\n".join(
        f"{0.5 * np.sin(2 * np.pi * x):.5f},{-0.8 + 0.3 * np.sin(2 * np.pi * x):.5f}" for x in t) + "\n")
    r = run("learn", table, "-o", tmp_path / "p.json")
    assert r.returncode == 1 and "no --frame-rate given" in r.stderr and "frame_rate" not in r.stderr
    with pytest.raises(pcpg.errors.DemonstrationError, match="no frame_rate= given") as info:
        pcpg.load_demonstration(table)
    assert info.value.options == ["frame_rate"]
    r = run("learn", table, "--frame-rate", "30", "-o", tmp_path / "p.json")
    assert r.returncode == 0, r.stderr
    assert pcpg.Pattern.load(tmp_path / "p.json").frequency_hz == pytest.approx(1.0, rel=0.005)
    odd = tmp_path / "odd.txt"
    odd.write_text("1 2 3\n4 5 6\n")
    r = run("learn", odd, "-o", tmp_path / "q.json")
    assert r.returncode == 1 and "pass --format" in r.stderr and "format=" not in r.stderr


def test_the_joint_map_flag_names_the_joints_the_name_table_does_not_know(tmp_path):
    from pcpg.testing.recordings import body_points, write_positions

    t = np.arange(300) / 30.0
    s = np.sin(2 * np.pi * 0.8 * t)[:, None]
    left = np.array([0.5, 0.4, -0.3, -1.0]) + s * [0.4, 0.2, 0.0, 0.3]
    P = body_points(left, left * [1, -1, -1, -1])
    cols = {"SHOU_L": "LShoulder", "SHOU_R": "RShoulder", "LeftForeArm": "LElbow", "LeftHand": "LWrist",
            "RightForeArm": "RElbow", "RightHand": "RWrist", "Hips": "Hips"}  # fmt: skip
    table = tmp_path / "odd-names.csv"
    write_positions(table, t, P, cols)
    r = run("learn", table, "-o", tmp_path / "p.json")
    assert r.returncode == 1 and "not recognised in the file: SHOU_L, SHOU_R" in r.stderr and "pass --joint-map" in r.stderr
    r = run("learn", table, "--joint-map", "SHOU_L=LShoulder,SHOU_R=LeftShoulder", "-o", tmp_path / "p.json")
    assert r.returncode == 1 and "--joint-map must map 'SHOU_R' to one of pcpg's points" in r.stderr, r.stderr
    r = run("learn", table, "--joint-map", "SHOU_L", "-o", tmp_path / "p.json")
    assert r.returncode == 2 and "'SHOU_L' is not NAME=POINT" in r.stderr
    for given in ("SHOU_L=LShoulder, SHOU_R=RShoulder", "map.json"):
        (tmp_path / "map.json").write_text('{"SHOU_L": "LShoulder", "SHOU_R": "RShoulder"}')
        r = run("learn", table, "--joint-map", tmp_path / given if given.endswith(".json") else given,
                "-o", tmp_path / "p.json")
        assert r.returncode == 0, r.stderr
        learned = pcpg.Pattern.load(tmp_path / "p.json")
        assert learned.frequency_hz == pytest.approx(0.8, rel=0.01)
        # the pattern says how the file's joints were read
        read_as = learned.provenance["source"]["joint_map"]
        assert read_as["SHOU_L"] == "LShoulder" and read_as["LeftForeArm"] == "LElbow" and read_as["Hips"] == "Hips"
    (tmp_path / "bad.json").write_text("[1, 2]")
    r = run("learn", table, "--joint-map", tmp_path / "bad.json", "-o", tmp_path / "p.json")
    assert r.returncode == 2 and "must hold a JSON object" in r.stderr


def test_the_angle_units_flag_reads_degrees(tmp_path):
    t = np.arange(900) / 30.0
    table = tmp_path / "deg.csv"
    table.write_text("time,LShoulderPitch\n" + "\n".join(f"{x:.5f},{40 + 20 * np.sin(2 * np.pi * 0.9 * x):.4f}"
                                                         for x in t) + "\n")
    r = run("learn", table, "--angle-units", "deg", "-o", tmp_path / "p.json")
    assert r.returncode == 0, r.stderr
    p = pcpg.Pattern.load(tmp_path / "p.json")
    assert np.degrees(p.offsets[0]) == pytest.approx(40, abs=1.0)


# -- wrong kinds of file -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def a_pattern(tmp_path_factory):
    d = tmp_path_factory.mktemp("kinds")
    p = pcpg.Pattern.from_components(2 * np.pi * 1.5, {
        "LShoulderPitch": (0.9, [(1, 0.3, 0.0)]), "LElbowRoll": (-1.0, [(1, 0.3, 1.0)])})
    p.save(d / "p.json")
    return d, d / "p.json"


@pytest.mark.parametrize("command", ["inspect", "play", "simulate"])
def test_a_recording_given_for_a_pattern_is_named_as_one(kinect, a_pattern, command):
    d, _ = a_pattern
    args = [command, kinect] + ([] if command == "inspect" else ["-o", d / f"out-{command}"])
    r = run(*args)
    assert r.returncode == 1
    assert f"this is a recording (kinect), not a pattern (learn it first: pcpg learn {kinect})" in r.stderr
    assert "JSON" not in r.stderr


def test_a_pattern_given_to_learn_is_named_as_one(a_pattern):
    d, p = a_pattern
    r = run("learn", p, "-o", d / "again.json")
    assert r.returncode == 1 and "this is a pattern file, not a recording" in r.stderr


def test_inspect_json_fed_back_is_recognised_as_a_description(a_pattern):
    d, p = a_pattern
    r = run("inspect", "--json", p)
    description = d / "described.json"
    description.write_text(r.stdout)
    assert "a description of the pattern, not a pattern file" in " ".join(run("inspect", "--help").stdout.split())
    for command in (["inspect"], ["play"], ["learn"]):
        r = run(*command, description, *(["-o", d / "x.out"] if command != ["inspect"] else []))
        assert r.returncode == 1, command
        assert "the output of pcpg inspect --json" in r.stderr, command
    r = run("play", description, "-o", d / "x.csv")
    assert f"give the pattern file itself, {p}" in r.stderr


# -- what limits --------------------------------------------------------------------------------
def test_play_names_the_joint_an_amplitude_pushes_past_its_limit_and_by_how_much(a_pattern):
    d, p = a_pattern
    from pcpg import nao
    from pcpg.sim.metrics import pattern_path

    r = run("play", p, "--amplitude", "3", "--duration", "1", "-o", d / "wide.csv")
    assert r.returncode == 0, r.stderr
    q, _, _ = pattern_path(pcpg.Pattern.load(p), np.linspace(0, 2 * np.pi, 720, endpoint=False), 3.0)
    low = float(np.degrees(q[:, 1].min()))  # LElbowRoll: -1.0 - 0.9 rad, below its lower limit
    past = float(np.degrees(nao.joint("LElbowRoll").lower)) - low
    assert past > 5
    assert (f"warning: at amplitude x3 LElbowRoll reaches {low:.1f}\u00b0, {past:.1f}\u00b0 past NAO's lower limit"
            in r.stdout)
    assert "LShoulderPitch reaches" not in r.stdout  # 0.9 +- 0.9 rad stays within [-119.5, 119.5] deg
    r = run("play", p, "--duration", "1", "-o", d / "ok.csv")
    assert "warning" not in r.stdout  # within every limit at x1


def test_play_names_the_velocity_limit_and_the_speed_that_stays_within_it(a_pattern):
    d, p = a_pattern
    from pcpg import nao

    r = run("play", p, "--speed", "4", "--duration", "1", "-o", d / "fast.csv")
    peak = 0.3 * 2 * np.pi * 1.5 * 4  # rad/s of LShoulderPitch at x4
    limit = nao.joint("LShoulderPitch").velocity
    feasible = limit / (peak / 4)
    assert (f"speed x4 is beyond NAO's velocity limit on LShoulderPitch: {np.degrees(peak):.0f}\u00b0/s of "
            f"{np.degrees(limit):.0f}\u00b0/s (feasible up to x{feasible:.2f})") in r.stdout


# -- the scene ----------------------------------------------------------------------------------
from sim_helpers import needs_dart  # noqa: E402


@needs_dart
def test_simulate_is_in_free_space_unless_the_drum_is_asked_for(a_pattern, tmp_path):
    d, p = a_pattern
    r = run("simulate", p, "--duration", "1", "--quick", "-o", tmp_path / "free")
    assert r.returncode == 0, r.stderr
    config = json.loads((tmp_path / "free" / "metrics.json").read_text())["config"]
    assert config["scene"] is None
    page = re.sub(r"base64,[A-Za-z0-9+/=]+", "", (tmp_path / "free" / "report.html").read_text())
    assert "NAO drumming" not in page and "the pad" not in page.lower() and "drumsticks" not in page
    assert "no drum, no sticks" in page
    assert "<title>pcpg simulation: NAO playing p.json</title>" in page


@needs_dart
def test_a_drum_page_says_how_the_pad_was_placed(tmp_path):
    from sim_helpers import make_pattern

    make_pattern().save(tmp_path / "drum.json")
    r = run("simulate", tmp_path / "drum.json", "--scene", "drum", "--duration", "1.5", "--quick",
            "-o", tmp_path / "drum")
    assert r.returncode == 0, r.stderr
    page = (tmp_path / "drum" / "report.html").read_text()
    assert "<title>pcpg simulation: NAO drumming drum.json</title>" in page
    assert "NAO drumming (simulated)" in page
    from pcpg.report import pad_placement
    from pcpg.sim import simulate

    sim = simulate(pcpg.Pattern.load(tmp_path / "drum.json"), 0.2, scene="drum")
    sentence = pad_placement(sim)  # the pad depends on the pattern only, not on the run's length
    assert sentence.startswith("The pad was placed from the pattern's own stick-tip path")
    assert f"its top {100 * sim.pad.strike_depth:.0f} cm above the higher of the sticks' lowest points" in sentence
    import html

    assert html.escape(sentence) in page


@needs_dart
def test_simulate_says_which_limit_a_speed_is_beyond(a_pattern, tmp_path):
    d, p = a_pattern
    r = run("simulate", p, "--speed", "4", "--duration", "0.5", "--quick", "--no-report", "-o", tmp_path / "fast")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "fast" / "metrics.json").read_text())["metrics"]
    assert m["beyond_max_speed"]
    line = next(ln for ln in r.stdout.splitlines() if "is beyond NAO's" in ln)
    assert (f"speed x4 is beyond NAO's {m['limited_by']} limit for this pattern (feasible up to "
            f"x{m['max_speed_factor']:.2f}, {m[m['limited_by'] + '_limiting_joint']})") in line
    assert "torque saturated 0.0 %" not in r.stdout or "expect saturated torques" not in r.stdout


def test_python_learn_errors_name_the_recording_when_the_source_does(tmp_path):
    t = np.arange(0, 3, 1 / 30)
    with pytest.raises(pcpg.errors.LearningError) as info:
        pcpg.learn(t, np.tanh(t - 1.5), ["LShoulderPitch"], source={"path": "take-7.csv"})
    assert str(info.value).startswith("take-7.csv: ")
    with pytest.raises(pcpg.errors.LearningError) as info:  # without a path: the message alone
        pcpg.learn(t, np.tanh(t - 1.5), ["LShoulderPitch"])
    assert not str(info.value).startswith("take-7.csv")


def test_the_cli_names_the_recording_once(tmp_path):
    t = np.arange(0, 6, 1 / 30)
    rec = tmp_path / "still.csv"
    rec.write_text("time,LShoulderPitch\n" + "\n".join(f"{a:.4f},{np.tanh(a - 3):.5f}" for a in t) + "\n")
    r = run("learn", rec, "-o", tmp_path / "p.json")
    error = next(ln for ln in r.stderr.splitlines() if ln.startswith("pcpg learn: error: "))
    assert r.returncode == 1 and error.count(str(rec)) == 1, error


def test_format_takes_the_names_and_the_aliases_that_format_takes(tmp_path, capsys):
    """--format accepts what load_demonstration(format=) accepts: the formats and their aliases
    (``csv``: detect), in any case; another name is refused with both lists."""
    from pcpg import cli
    from pcpg.loaders import FORMAT_ALIASES, FORMATS
    from pcpg.testing.recordings import write_angles

    t = np.arange(240) / 30.0
    table = tmp_path / "a.csv"
    write_angles(table, t, np.column_stack([0.4 * np.sin(2 * np.pi * t)]), ["LShoulderPitch"])
    for name in ("angles", "CSV"):
        assert cli.main(["learn", str(table), "--format", name, "-o", str(tmp_path / "a.json"), "--quiet"]) == 0, name
    with pytest.raises(SystemExit) as info:
        cli.main(["learn", str(table), "--format", "xls", "-o", str(tmp_path / "a.json")])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "unknown format 'xls'" in err and all(n in err for n in (*FORMATS, *FORMAT_ALIASES))
