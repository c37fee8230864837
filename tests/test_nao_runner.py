"""``pcpg run-nao`` against a stand-in for NAO behind the real transport.

pcpg.testing.fake_nao is a real qi.Session listening on 127.0.0.1 with a service registered as
``ALMotion``; it records every call with its time and enforces NAO's limits like the robot
(unknown names rejected, angles clamped). The command line runs in a subprocess against it.
Timing is not asserted here (machines are shared): benchmarks/bench_nao_stream.py measures it.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from nao_helpers import needs_qi
from sim_helpers import make_pattern, needs_dart

from pcpg import nao
from pcpg.nao_runner import ARM_CHAINS, MIN_MOVE_TIME, PEAK_TO_MEAN, start_pose
from pcpg.testing import crossing_pattern
from pcpg.testing.fake_nao import FakeRobot

pytestmark = [needs_dart]

ARM_AND_HANDS = set(nao.JOINT_NAMES) | {"LHand", "RHand"}


def run_nao(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "pcpg", "run-nao", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def popen_nao(*args):
    return subprocess.Popen([sys.executable, "-m", "pcpg", "run-nao", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


@pytest.fixture
def robot(tmp_path):
    r = FakeRobot(tmp_path / "calls.jsonl")
    yield r
    r.stop()


@pytest.fixture(scope="module")
def drum_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("nao") / "drum.json"
    make_pattern().save(path)
    return path


@pytest.fixture(scope="module")
def crossing_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("nao") / "crossing.json"
    crossing_pattern().save(path)
    return path


def _joints_of(call):
    names = call["args"][0]
    return [names] if isinstance(names, str) else names


def _assert_safe_sequence(robot, pattern):
    """Stiffness on the arms only, then the bounded move, every command inside the limits."""
    calls = robot.calls()
    methods = [c["method"] for c in calls]
    assert methods[0] == "getAngles"
    stiff = [c for c in calls if c["method"] in ("setStiffnesses", "stiffnessInterpolation")]
    assert stiff and all(set(c["args"][0]) == set(ARM_CHAINS) for c in stiff)
    assert set().union(*(c["joints"] for c in stiff)) == ARM_AND_HANDS  # no head, no legs
    first_motion = next(i for i, c in enumerate(calls) if c["method"] in ("angleInterpolation", "setAngles"))
    assert methods.index(stiff[0]["method"]) < first_motion
    move = calls[first_motion]
    assert move["method"] == "angleInterpolation"
    # the move starts where the robot was and lasts at least distance / (fraction vmax)
    before = dict(zip(nao.JOINT_NAMES, calls[0]["result"]))
    start = start_pose(pattern)
    names = _joints_of(move)
    assert [a if isinstance(a, float) else a[-1] for a in move["args"][1]] == pytest.approx([start[n] for n in names])
    duration = move["duration"]
    fraction = 0.5
    bound = max(abs(start[n] - before[n]) / (fraction * nao.joint(n).velocity) for n in names)
    assert duration >= bound and duration >= PEAK_TO_MEAN * bound - 1e-6 and duration >= MIN_MOVE_TIME
    assert move["max_velocity_ratio"] <= fraction
    for c in calls:
        if c["method"] in ("setAngles", "angleInterpolation"):
            assert c["clamped"] == [], c  # nothing beyond NAO's position limits
            assert set(_joints_of(c)) <= set(nao.JOINT_NAMES)
        if c["method"] == "setAngles":
            assert c["fraction_ok"]
        if c["method"] == "angleInterpolation":
            assert c["max_velocity_ratio"] <= 1.0, c  # key frames within the velocity limits
    return calls


def _deviation(pattern, names, angles):
    """Largest distance (rad) of each row of ``angles`` (m, C) from the start pose."""
    start = start_pose(pattern)
    return np.max(np.abs(np.asarray(angles) - np.array([start[n] for n in names])[None, :]), axis=1)


def _final_pose(robot, names):
    import qi

    s = qi.Session()
    s.connect(robot.url)
    try:
        return dict(zip(names, s.service("ALMotion").getAngles(names, True)))
    finally:
        s.close()


@needs_qi
def test_timeline_run_is_safe_ramped_and_ends_at_the_start_pose(robot, drum_file):
    pattern = make_pattern()
    r = run_nao(drum_file, "--url", robot.url, "--periods", 4, "--move-fraction", 0.5)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "pre-flight check passed" in r.stderr
    calls = _assert_safe_sequence(robot, pattern)
    interp = [c for c in calls if c["method"] == "angleInterpolation"]
    assert len(interp) == 2  # the move, then the whole run as one call
    run = interp[1]
    names = _joints_of(run)
    times = np.array(run["args"][2][0])
    assert all(t == run["args"][2][0] for t in run["args"][2])  # the same exact times for every joint
    period = pattern.period
    assert times[-1] == pytest.approx(4 * period, rel=1e-9)
    assert np.all(np.diff(times) > 0) and np.diff(times) == pytest.approx(1 / 50, rel=0.05)
    dev = _deviation(pattern, names, np.array(run["args"][1]).T)
    q = lambda a, b: dev[(times > a * period) & (times <= b * period)].max()  # noqa: E731
    # amplitude grows over the first period, is full in the middle, shrinks over the last
    assert q(0, 0.25) < q(0.25, 0.5) < q(0.5, 1.0) <= q(1, 3) + 1e-9
    assert q(3.5, 4) < q(3, 3.5) <= q(1, 3) + 1e-9
    assert dev[-1] < 1e-9  # the last key frame is the start pose
    final = _final_pose(robot, names)
    start = start_pose(pattern)
    assert [final[n] for n in names] == pytest.approx([start[n] for n in names], abs=1e-6)


@needs_qi
def test_stream_run_is_safe_ramped_and_follows_the_control_file(robot, drum_file, tmp_path):
    pattern = make_pattern()
    control = tmp_path / "control.json"
    control.write_text(json.dumps({"amplitude": 1.0}))
    proc = popen_nao(drum_file, "--url", robot.url, "--mode", "stream", "--periods", 12, "--move-fraction", 0.5,
                     "--control", control, "--max-amplitude", 1.0)
    try:
        robot.wait_for("setAngles", 100)
        control.write_text(json.dumps({"amplitude": 0.4}))  # smaller while it runs
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "control: amplitude x0.4" in err
    calls = _assert_safe_sequence(robot, pattern)
    sets = [c for c in calls if c["method"] == "setAngles"]
    names = _joints_of(sets[0])
    dev = _deviation(pattern, names, [c["args"][1] for c in sets])
    t = np.array([c["t"] for c in sets]) - sets[0]["t"]
    period = pattern.period
    first = [dev[(t >= a * period) & (t < (a + 0.25) * period)].max() for a in (0, 0.25, 0.5, 0.75)]
    assert first == sorted(first) and first[0] < 0.5 * first[-1]  # ramped in over the first period
    full = dev[(t > 1.5 * period) & (t < 4 * period)].max()
    late = np.nonzero(dev > 0.5 * full)[0][-1]
    assert dev[late:].max() <= full + 1e-9 and dev[-1] < 1e-3  # ramped out to the start pose
    # the smaller amplitude took effect while running, with no jump: no command asks for more than
    # NAO's velocity limits in the time since the previous one (at least one tick: arrival jitter)
    assert dev[(t > 8 * period) & (t < 10 * period)].max() < 0.6 * full
    step = np.abs(np.diff(np.array([c["args"][1] for c in sets]), axis=0))
    vmax = np.array([nao.joint(n).velocity for n in names])
    assert np.max(step / np.maximum(np.diff(t), 1 / 50)[:, None] / vmax[None, :]) <= 1.0
    back = [c for c in calls if c["method"] == "angleInterpolation"][-1]
    assert back["t"] > sets[-1]["t"]
    final = _final_pose(robot, names)
    start = start_pose(pattern)
    assert [final[n] for n in names] == pytest.approx([start[n] for n in names], abs=1e-6)


@needs_qi
@pytest.mark.parametrize("mode", ["stream", "timeline"])
def test_ctrl_c_ramps_down_and_returns_to_the_start_pose(robot, drum_file, mode):
    pattern = make_pattern()
    proc = popen_nao(drum_file, "--url", robot.url, "--mode", mode, "--periods", 200, "--move-fraction", 0.5)
    try:
        robot.wait_for("setAngles" if mode == "stream" else "angleInterpolation", 60 if mode == "stream" else 2)
        time.sleep(1.5)  # well into the rhythm
        t_int = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:  # the test failed before the run ended: do not leave it behind
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert "returned to the start pose" in out
    calls = robot.calls()
    names = list(pattern.channel_names)
    if mode == "stream":
        after = [c for c in calls if c["method"] == "setAngles" and c["t"] > t_int]
        before = [c for c in calls if c["method"] == "setAngles" and t_int - pattern.period <= c["t"] <= t_int]
        # in the rhythm before the stop (over its last period), down to the start pose after it,
        # and the first command after the stop continues from the last one before it
        assert max(_deviation(pattern, names, [c["args"][1] for c in before])) > 0.05
        dev = _deviation(pattern, names, [c["args"][1] for c in after])
        assert dev[-1] < 1e-3
        from pcpg import nao

        vmax = np.array([nao.joint(n).velocity for n in names])
        step = np.abs(np.array(after[0]["args"][1]) - np.array(before[-1]["args"][1]))
        assert np.all(step <= vmax * (after[0]["t"] - before[-1]["t"]) + 1e-9)
        assert len(after) * 0.02 < 3 * pattern.period + 5  # ramped down, not the 200 periods
    else:
        kill = [c for c in calls if c["method"] == "killTasksUsingResources"]
        assert len(kill) == 1 and kill[0]["t"] > t_int
        down = [c for c in calls if c["method"] == "angleInterpolation"][-1]
        assert down["t"] >= kill[0]["t"]
        frames = np.array(down["args"][1]).T  # (key frames, joints)
        dev = _deviation(pattern, names, frames)
        assert dev[-1] < 1e-9 and down["max_velocity_ratio"] <= 1.0
        # It starts where the robot was when stopped (read after the kill), wherever in the cycle
        # that was: the first key frame is within what each joint can move by its time.
        read = [c for c in calls if c["method"] == "getAngles" and c["t"] >= kill[0]["t"]]
        assert read, "the pose at the stop was not read"
        where = dict(zip(_joints_of(read[-1]), read[-1]["result"]))
        first_time = down["args"][2][0][0]
        from pcpg import nao

        vmax = np.array([nao.joint(n).velocity for n in names])
        assert np.all(np.abs(frames[0] - np.array([where[n] for n in names])) <= vmax * first_time + 1e-9)
    final = _final_pose(robot, names)
    start = start_pose(pattern)
    assert [final[n] for n in names] == pytest.approx([start[n] for n in names], abs=1e-6)


@needs_qi
def test_a_dropped_connection_is_reported_with_a_nonzero_exit(robot, drum_file):
    proc = popen_nao(drum_file, "--url", robot.url, "--mode", "stream", "--periods", 200, "--move-fraction", 0.5)
    try:
        robot.wait_for("setAngles", 30)
        robot.kill()
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 1, err
    assert "Traceback" not in err and "internal error" not in err
    assert f"connection to {robot.url} lost" in err
    assert "could not reconnect" in err and "holds its last command" in err


@needs_qi
def test_crossing_sticks_are_refused_and_run_only_with_force_after_a_warning(robot, crossing_file):
    r = run_nao(crossing_file, "--url", robot.url, "--periods", 2, "--move-fraction", 0.5)
    assert r.returncode == 1
    assert "pre-flight check refused" in r.stderr and "LStick-RStick (stick-stick)" in r.stderr
    assert "--force" in r.stderr and "Traceback" not in r.stderr
    assert [c["method"] for c in robot.calls()] == ["getAngles"]  # nothing moved, no stiffness
    r = run_nao(crossing_file, "--url", robot.url, "--periods", 2, "--move-fraction", 0.5, "--force")
    assert r.returncode == 0, r.stderr
    warn = r.stderr.index("WARNING: running anyway because of --force")
    assert r.stderr.index("LStick-RStick") < warn < r.stderr.index("moving to the start pose")
    assert any(c["method"] == "angleInterpolation" for c in robot.calls())
    # without sticks in the hands the same pattern passes
    r = run_nao(crossing_file, "--url", robot.url, "--periods", 2, "--move-fraction", 0.5, "--no-sticks")
    assert r.returncode == 0 and "WARNING" not in r.stderr


@needs_qi
def test_the_fake_robot_rejects_unknown_names_and_clamps_like_almotion(robot):
    import qi

    s = qi.Session()
    s.connect(robot.url)
    m = s.service("ALMotion")
    with pytest.raises(RuntimeError, match="unknown joint or chain name 'LFoo'"):
        m.setAngles(["LFoo"], [0.1], 0.5)
    m.angleInterpolation(["LElbowRoll"], [[0.5]], [[0.2]], True)  # beyond its upper limit -0.035
    assert m.getAngles(["LElbowRoll"], True)[0] == pytest.approx(nao.joint("LElbowRoll").upper, abs=1e-6)
    assert robot.calls("angleInterpolation")[-1]["clamped"] == ["LElbowRoll"]
    s.close()


def test_dry_run_writes_the_plan_without_connecting_or_qi(tmp_path, drum_file):
    plan = tmp_path / "plan.json"
    code = ("import sys; sys.modules['qi'] = None; from pcpg.cli import main; "
            f"sys.exit(main(['run-nao', {str(drum_file)!r}, '--dry-run', {str(plan)!r}, '--periods', '3']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    data = json.loads(plan.read_text())
    assert data["dry_run"] and data["preflight"]["ok"]
    methods = [c["method"] for c in data["calls"]]
    assert methods == ["getAngles", "stiffnessInterpolation", "angleInterpolation", "angleInterpolation"]
    move = data["calls"][2]
    assert move["t"] == pytest.approx(0.5)  # after the stiffness ramp
    # planned from the farthest angles within the limits: the longest move at 0.1 of max speed
    start = start_pose(make_pattern())
    worst = max(max(start[n] - nao.joint(n).lower, nao.joint(n).upper - start[n]) / (0.1 * nao.joint(n).velocity)
                for n in start)
    assert move["duration_s"] == pytest.approx(PEAK_TO_MEAN * worst)
    assert data["calls"][3]["t"] == pytest.approx(0.5 + move["duration_s"])
    assert data["calls"][3]["duration_s"] == pytest.approx(3 * make_pattern().period)
    # stream mode: every setAngles planned at 50 Hz
    r = subprocess.run([sys.executable, "-c", code.replace("'3']", "'3', '--mode', 'stream']")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    sets = [c for c in json.loads(plan.read_text())["calls"] if c["method"] == "setAngles"]
    assert np.diff([c["t"] for c in sets]) == pytest.approx(0.02)


def test_run_nao_needs_a_url_or_a_dry_run_and_refuses_without_qi(tmp_path, drum_file):
    r = run_nao(drum_file)
    assert r.returncode == 2 and "give --url" in r.stderr  # a missing argument: wrong usage
    code = ("import sys; sys.modules['qi'] = None; from pcpg.cli import main; "
            f"sys.exit(main(['run-nao', {str(drum_file)!r}, '--url', 'tcp://127.0.0.1:9']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "needs the 'qi' package" in r.stderr and "pcpg[nao]" in r.stderr


@needs_qi
def test_an_unreachable_robot_is_one_clear_line(drum_file):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = run_nao(drum_file, "--url", f"tcp://127.0.0.1:{port}", "--periods", 2)
    assert r.returncode == 1 and "cannot reach ALMotion" in r.stderr and "Traceback" not in r.stderr


def test_the_control_file_is_read_when_it_changes_and_bounded_by_the_checked_maxima(tmp_path):
    from pcpg.nao_runner import RunOptions, _Control

    path = tmp_path / "control.json"
    said = []
    opts = RunOptions(mode="stream", speed=1.0, amplitude=1.0, max_speed=1.5).validate()
    c = _Control(str(path), opts, said.append)
    c.poll(0.0)  # no file yet: nothing changes
    assert (c.speed, c.amplitude, c.stop) == (1.0, 1.0, False)
    path.write_text('{"speed": 1.2, "amplitude": 0.5}')
    c.poll(1.0)
    assert (c.speed, c.amplitude) == (1.2, 0.5)
    path.write_text('{"speed": 3, "amplitude": 2}')  # beyond what the pre-flight check checked
    c.poll(2.0)
    assert (c.speed, c.amplitude) == (1.5, 1.0)
    assert any("beyond the checked maximum 1.5" in s for s in said)
    path.write_text("{not json")
    c.poll(3.0)  # maybe caught half-written: judged again at the next look ...
    c.poll(3.1)  # ... and reported once it stays so
    assert (c.speed, c.amplitude) == (1.5, 1.0) and any("ignored" in s for s in said)
    path.write_text('{"speed": 0, "amplitude": "x", "stop": true}')
    c.poll(4.0)
    assert c.speed == 1.5 and c.amplitude == 1.0 and c.stop


def test_options_out_of_range_are_refused_with_the_reason():
    from pcpg.errors import RobotError
    from pcpg.nao_runner import RunOptions

    for kwargs, text in (({"periods": 1}, "periods"), ({"mode": "fast"}, "mode"), ({"rate": 1000}, "rate"),
                         ({"move_fraction": 2}, "move fraction"), ({"speed": 1.2, "max_speed": 1.0}, "max_speed")):
        with pytest.raises(RobotError, match=text):
            RunOptions(**kwargs).validate()


@needs_qi
def test_keys_on_a_terminal_change_the_amplitude_and_stop_the_run(robot, drum_file):
    import os
    import pty

    master, slave = pty.openpty()
    try:
        proc = subprocess.Popen([sys.executable, "-m", "pcpg", "run-nao", str(drum_file), "--url", robot.url,
                                 "--mode", "stream", "--periods", "200", "--move-fraction", "0.5", "--keys"],
                                stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        robot.wait_for("setAngles", 60)
        os.write(master, b"[[[[]")  # amplitude 1 -> 0.6 -> 0.7; ']' beyond the maximum 1 is cut
        time.sleep(1.0)
        os.write(master, b"+")  # speed 1.1 is beyond the checked --max-speed (1): stays 1
        time.sleep(0.5)
        os.write(master, b"q")
        out, err = proc.communicate(timeout=60)
    finally:
        os.close(master)
        os.close(slave)
    assert proc.returncode == 0, err
    assert "keys: amplitude x0.6" in err and "keys: amplitude x0.7" in err
    assert "keys: speed" not in err and "keys: stop" in err
    assert "stopped by a key (q)" in out and "Traceback" not in err
    pattern = make_pattern()
    names = list(pattern.channel_names)
    final = _final_pose(robot, names)
    start = start_pose(pattern)
    assert [final[n] for n in names] == pytest.approx([start[n] for n in names], abs=1e-6)
    sets = robot.calls("setAngles")
    assert len(sets) * 0.02 < 60  # stopped long before its 200 periods


def test_keys_without_a_terminal_and_control_in_timeline_mode_are_refused_before_connecting(drum_file, tmp_path):
    r = subprocess.run([sys.executable, "-m", "pcpg", "run-nao", str(drum_file), "--url", "tcp://127.0.0.1:9",
                        "--mode", "stream", "--keys"], stdin=subprocess.DEVNULL, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 1 and "--keys needs a terminal" in r.stderr and "connecting" not in r.stderr
    r = run_nao(drum_file, "--url", "tcp://127.0.0.1:9", "--control", tmp_path / "c.json")
    assert r.returncode == 1 and "apply to --mode stream" in r.stderr and "connecting" not in r.stderr


@pytest.mark.parametrize("kind", ["fifo", "device", "directory", "link to a device"])
def test_a_control_file_that_is_not_a_regular_file_is_refused_before_connecting(tmp_path, drum_file, kind):
    import os

    from pcpg.errors import RobotError
    from pcpg.nao_runner import RunOptions

    path = tmp_path / "control"
    if kind == "fifo":
        os.mkfifo(path)  # reading it would block until a writer comes: the robot would hold, stiff
    elif kind == "device":
        path = "/dev/zero"  # reading it would never end
    elif kind == "directory":
        path.mkdir()
    else:
        path.symlink_to("/dev/zero")
    with pytest.raises(RobotError, match="not a regular file"):
        RunOptions(mode="stream", control=str(path)).validate()
    r = run_nao(drum_file, "--url", "tcp://127.0.0.1:9", "--mode", "stream", "--control", path, timeout=60)
    assert r.returncode == 1 and "not a regular file" in r.stderr and "connecting" not in r.stderr
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr


def _poll_in_time(control, now):
    """poll() in a thread: a read that blocks fails the test instead of hanging it."""
    done = threading.Event()

    def target():
        control.poll(now)
        done.set()

    threading.Thread(target=target, daemon=True).start()
    assert done.wait(10.0), "reading the control file blocked"


def test_the_control_file_is_read_without_blocking_bounded_and_judged_once_written(tmp_path):
    import os

    from pcpg.nao_runner import MAX_CONTROL_BYTES, RunOptions, _Control

    path = tmp_path / "control.json"
    said = []
    opts = RunOptions(mode="stream", speed=1.0, amplitude=1.0, max_amplitude=2.0).validate()
    c = _Control(str(path), opts, said.append)
    t = [0.0]

    def poll():
        t[0] += 1.0
        _poll_in_time(c, t[0])

    # a file caught half-written (``echo`` truncates, then writes) is not complained about ...
    path.write_text('{"amplitude": 0.')
    poll()
    assert said == [] and c.amplitude == 1.0
    path.write_text('{"amplitude": 0.5}')  # ... and is taken once whole
    poll()
    assert c.amplitude == 0.5 and not any("ignored" in s for s in said)
    # JSON nested too deeply to parse: ignored with the reason once it stays so, the run goes on
    depth = (MAX_CONTROL_BYTES - 2) // 2
    path.write_text("[" * depth + "]" * depth)
    poll()
    poll()
    assert any("ignored (JSON nested too deeply to read)" in s for s in said), said
    # larger than a control file can be: not read at all
    with open(path, "wb") as f:
        f.truncate(MAX_CONTROL_BYTES + 1)
    poll()
    assert any(f"at most {MAX_CONTROL_BYTES} bytes" in s for s in said), said
    # replaced by a FIFO while running: refused, not read (no writer would block the read forever)
    path.unlink()
    os.mkfifo(path)
    poll()
    assert any("a FIFO (named pipe), not a regular file" in s for s in said), said
    n = len(said)
    poll()  # said once, not at every look
    assert len(said) == n
    path.unlink()
    path.write_text('{"amplitude": 1.5, "stop": true}')
    poll()
    assert c.amplitude == 1.5 and c.stop


def test_motion_options_that_cannot_give_a_bounded_or_honest_plan_are_refused(drum_file, tmp_path):
    from pcpg.errors import RobotError
    from pcpg.nao_runner import MAX_MOVE_TIME, RunOptions, plan

    pattern = make_pattern()
    with pytest.raises(RobotError, match=r"at most 30 s is accepted: use --move-fraction 0\.\d+ or more"):
        plan(pattern, RunOptions(move_fraction=1e-12))
    with pytest.raises(RobotError, match="--duration applies to --mode stream"):
        RunOptions(mode="timeline", duration=2.0).validate()
    ok = plan(pattern, RunOptions(move_fraction=0.1))
    assert ok["calls"][2]["duration_s"] <= MAX_MOVE_TIME
    # a pattern that does not move reaches no limit at any speed: null in the plan, not Infinity
    still = tmp_path / "still.json"
    path = tmp_path / "plan.json"
    make_pattern({n: (o, []) for n, o in zip(pattern.channel_names, pattern.offsets)}).save(still)
    r = run_nao(still, "--dry-run", path, timeout=120)
    assert r.returncode == 0, r.stderr
    text = path.read_text()
    assert "Infinity" not in text and "NaN" not in text
    data = json.loads(text)
    assert data["preflight"]["velocity"]["speed_factor"] is None


@needs_qi
@pytest.mark.parametrize("mode", ["stream", "timeline"])
def test_a_failure_with_the_arms_stiff_ramps_down_and_says_so(robot, mode):
    """Whatever fails once stiffness is on (here the runner's own wait, as a RecursionError or a
    MemoryError would), the robot is moved back to the start pose before the error is raised."""
    from pcpg.errors import RobotError
    from pcpg.nao_runner import QiMotion, RunOptions, run

    pattern = make_pattern()
    motion = QiMotion(robot.url)
    waits = [0]
    real_sleep = motion.sleep_until

    def failing_sleep(t):
        waits[0] += 1
        if waits[0] == 60:  # about a second into the rhythm
            raise RecursionError("maximum recursion depth exceeded")
        real_sleep(t)

    motion.sleep_until = failing_sleep
    opts = RunOptions(mode=mode, periods=200, move_fraction=0.5)
    with pytest.raises(RobotError, match=r"the run failed with the arms stiff \(RecursionError: maximum recursion") as err:
        run(pattern, motion, opts, info=lambda s: None)
    assert "ramped down to the start pose over" in str(err.value)
    calls = robot.calls()
    names = list(pattern.channel_names)
    assert any(c["method"] in ("setAngles", "angleInterpolation") for c in calls[3:])  # it was moving
    kill = [i for i, c in enumerate(calls) if c["method"] == "killTasksUsingResources"]
    last = [c for c in calls if c["method"] == "angleInterpolation"][-1]
    assert kill and calls.index(last) > kill[-1]
    assert [a if isinstance(a, float) else a[-1] for a in last["args"][1]] == pytest.approx(
        [start_pose(pattern)[n] for n in names])
    final = _final_pose(robot, names)
    start = start_pose(pattern)
    assert [final[n] for n in names] == pytest.approx([start[n] for n in names], abs=1e-6)


@pytest.mark.parametrize("fundamental", [1e-300, 1e-6, 6.3e-6, 0.05])
def test_a_pattern_too_slow_to_check_is_refused_before_anything_is_allocated(tmp_path, fundamental):
    import tracemalloc

    import pcpg
    from pcpg.errors import SimulationError
    from pcpg.nao_runner import RunOptions, plan

    base = make_pattern()
    slow = pcpg.Pattern.from_components(fundamental, {n: (float(base.offsets[i]), base.components(i))
                                                      for i, n in enumerate(base.channel_names)})
    tracemalloc.start()
    try:
        with pytest.raises(SimulationError, match="at most 60 s can be checked"):
            plan(slow, RunOptions(mode="stream"))
        assert tracemalloc.get_traced_memory()[1] < 64 * 2**20
    finally:
        tracemalloc.stop()
    path = tmp_path / "slow.json"
    slow.save(path)
    r = run_nao(path, "--dry-run", tmp_path / "plan.json", "--mode", "stream", timeout=120)
    assert r.returncode == 1 and "at most 60 s can be checked" in r.stderr and "internal error" not in r.stderr
