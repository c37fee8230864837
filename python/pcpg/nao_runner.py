"""Run a learned pattern on a real NAO over NAOqi's messaging (the ``qi`` package).

Two modes:

``timeline``
    The whole run (``periods`` cycles, amplitude ramped in over the first and out over the last)
    is computed in closed form and sent as one ``ALMotion.angleInterpolation`` call with exact
    key-frame times, at ``rate`` key frames a second. Precise; not interactive. Because the robot
    holds the whole timeline, it ends at the start pose by itself even if the connection drops.
``stream``
    The C++ :class:`pcpg.PatternGenerator` is stepped at ``rate`` (50 Hz: ALMotion's cycle) and
    each command is sent with ``ALMotion.setAngles``. Speed and amplitude can change while it
    runs through a small JSON control file (``{"speed": 1.2, "amplitude": 0.8, "stop": true}``,
    read whenever it changes) or single keys on the terminal (``keys``, see :data:`KEYS`); the
    generator keeps the phase across changes and filters them.

Safety, in both modes, in this order: the pre-flight check (:mod:`pcpg.preflight`, at the
largest speed and amplitude the run may reach) refuses the run unless ``force``; the straight
move from the robot's current angles (``getAngles(names, True)``) to the start pose is checked
for self-collision too; stiffness is set on the arm chains ``LArm`` and ``RArm`` only
(``stiffnessInterpolation``); the move to the start pose is one ``angleInterpolation`` lasting
at least ``2 * distance / (move_fraction * vmax)`` for every joint (the interpolation's peak
speed is below twice its mean); the amplitude ramps in from 0 over the first period and back to 0
on stop; the start (and end) pose is the pattern's offsets, where the amplitude-0 cycle sits.
SIGINT (Ctrl-C) or a stop in the control file ramps down and returns to the start pose; a lost
connection is reported with what the robot was left doing, after one attempt to reconnect and
return to the start pose. Any other failure once stiffness is on stops what runs and moves the
arms back to the start pose before the error is raised. A second Ctrl-C aborts at once.

The control file must be a regular file (a FIFO or a device is refused before connecting, and
ignored if one replaces it while running); at most :data:`MAX_CONTROL_BYTES` of it are read.

``dry_run`` writes the plan (every call with its time) without connecting; ``qi`` is not needed.
The robot's current angles are unknown then: the plan's move to the start pose starts from the
angles inside NAO's limits farthest from it (the longest move the run can make).
"""

from __future__ import annotations

import json
import math
import os
import signal
import stat
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from . import nao
from .errors import RobotError, one_line

__all__ = ["RunOptions", "run", "plan", "QiMotion", "PlannedMotion", "start_pose", "move_time",
           "ARM_CHAINS", "DEFAULT_RATE_HZ", "DEFAULT_MOVE_FRACTION"]

#: ALMotion's cycle is 20 ms (50 Hz); streaming faster sends commands it cannot use.
DEFAULT_RATE_HZ = 50.0
MAX_RATE_HZ = 200.0
#: Fraction of each joint's maximum speed for the move to the start pose and back.
DEFAULT_MOVE_FRACTION = 0.1
#: Shortest move to (or back to) the start pose (s), and the longest accepted.
MIN_MOVE_TIME, MAX_MOVE_TIME = 1.0, 30.0
#: ALMotion's interpolation peaks above the mean speed; the move time keeps the peak under the fraction.
PEAK_TO_MEAN = 2.0
#: Stiffness ramp time (s) on the arm chains.
STIFFNESS_TIME = 0.5
ARM_CHAINS = ("LArm", "RArm")
#: Step of the pattern generator inside one stream tick (s); a tick is several steps.
GENERATOR_DT = 0.005
#: How often the control file is looked at (s).
CONTROL_POLL = 0.2
#: Largest control file read (bytes); a larger one is ignored, not read.
MAX_CONTROL_BYTES = 64 * 1024
#: Most periods of one run, and the longest run (s).
MAX_PERIODS = 10_000
MAX_DURATION = 3600.0


@dataclass
class RunOptions:
    """What :func:`run` does. ``speed`` and ``amplitude`` are the start values; in stream mode
    ``max_speed`` / ``max_amplitude`` (default: the start values) bound later changes and are
    what the pre-flight check checks."""

    mode: str = "timeline"
    periods: int = 10
    speed: float = 1.0
    amplitude: float = 1.0
    max_speed: float | None = None
    max_amplitude: float | None = None
    rate: float = DEFAULT_RATE_HZ
    move_fraction: float = DEFAULT_MOVE_FRACTION
    force: bool = False
    drumsticks: bool = True
    control: str | None = None
    duration: float | None = None  # stream: seconds of rhythm instead of periods
    keys: bool = False  # stream: single keys from the terminal (see KEYS)

    def validate(self) -> "RunOptions":
        if self.mode not in ("timeline", "stream"):
            raise RobotError(f"mode must be 'timeline' or 'stream', got {self.mode!r}")
        if not 2 <= int(self.periods) <= MAX_PERIODS:
            raise RobotError(f"periods must be in [2, {MAX_PERIODS}] (one to ramp in, one to ramp out), got {self.periods}")
        for name in ("speed", "amplitude"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise RobotError(f"{name} must be > 0, got {v}")
        self.max_speed = self.speed if self.max_speed is None else float(self.max_speed)
        self.max_amplitude = self.amplitude if self.max_amplitude is None else float(self.max_amplitude)
        if self.max_speed < self.speed or self.max_amplitude < self.amplitude:
            raise RobotError("max_speed / max_amplitude must not be below the start speed / amplitude")
        if not 1.0 <= float(self.rate) <= MAX_RATE_HZ:
            raise RobotError(f"rate must be in [1, {MAX_RATE_HZ:g}] Hz, got {self.rate}")
        if not 0.0 < float(self.move_fraction) <= 1.0:
            raise RobotError(f"move fraction must be in (0, 1], got {self.move_fraction}")
        if (self.keys or self.control) and self.mode != "stream":
            raise RobotError("--keys and --control apply to --mode stream (a timeline is sent whole)")
        if self.duration is not None and not 0 < float(self.duration) <= MAX_DURATION:
            raise RobotError(f"duration must be in (0, {MAX_DURATION:g}] s, got {self.duration}")
        if self.duration is not None and self.mode != "stream":
            raise RobotError(f"--duration applies to --mode stream; a timeline runs whole periods "
                             f"(--periods, now {self.periods})")
        if self.control:
            _check_control_file(Path(self.control))
        return self


# ---------------------------------------------------------------------------------------------
# what the runner talks to: the robot over qi, or a plan recorder
# ---------------------------------------------------------------------------------------------
class _Motion:
    """The calls the runner makes, each recorded with its time (s from the first call)."""

    def __init__(self):
        self.calls: list[dict] = []
        self._t0: float | None = None

    def now(self) -> float:
        raise NotImplementedError

    def sleep_until(self, t: float) -> None:
        raise NotImplementedError

    def _record(self, method: str, args: tuple, duration: float | None = None) -> None:
        t = self.now()
        if self._t0 is None:
            self._t0 = t
        entry = {"t": round(t - self._t0, 6), "method": method, "args": _jsonable(args)}
        if duration is not None:
            entry["duration_s"] = round(duration, 6)
        self.calls.append(entry)

    def call(self, method: str, *args, duration: float | None = None):
        """Call ``ALMotion.method(*args)`` and wait for it (``duration``: the time it takes)."""
        raise NotImplementedError

    def start(self, method: str, *args, duration: float):
        """Start a long ``ALMotion.method(*args)``; return a handle with ``done()`` and ``wait()``."""
        raise NotImplementedError


def _jsonable(x):
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.integer):
        return int(x)
    return x


class _Done:
    def done(self) -> bool:
        return True

    def wait(self) -> None:
        return None


class PlannedMotion(_Motion):
    """A dry run: nothing connects; time is virtual; ``getAngles`` answers ``pose``."""

    def __init__(self, pose: dict[str, float]):
        super().__init__()
        self._time = 0.0
        self.pose = dict(pose)

    def now(self) -> float:
        return self._time

    def sleep_until(self, t: float) -> None:
        self._time = max(self._time, t)

    def call(self, method, *args, duration=None):
        self._record(method, args, duration)
        if duration:
            self._time += duration
        if method == "getAngles":
            names = args[0] if isinstance(args[0], (list, tuple)) else [args[0]]
            return [float(self.pose[n]) for n in names]
        return None

    def start(self, method, *args, duration):
        self.call(method, *args, duration=duration)
        return _Done()


class QiMotion(_Motion):
    """ALMotion on a robot (or anything speaking NAOqi's messaging) at ``url``."""

    def __init__(self, url: str, timeout: float = 5.0):
        super().__init__()
        try:
            import qi
        except ImportError as exc:
            raise RobotError(f"pcpg run-nao needs the 'qi' package (NAOqi's messaging; pip install 'pcpg[nao]'): "
                             f"{exc}; --dry-run works without it") from None
        qi.logging.setLevel(qi.logging.SILENT)  # pcpg reports what matters itself
        self._qi = qi
        self.url = url
        self.timeout = float(timeout)
        self._connect()

    def _connect(self) -> None:
        session = self._qi.Session()
        try:
            fut = session.connect(self.url, _async=True)
            if not fut.wait(int(self.timeout * 1000)) == self._qi.FutureState.FinishedWithValue:
                if not fut.isFinished():
                    raise RobotError(f"{self.url}: no answer within {self.timeout:g} s")
                fut.value()  # raises the connection error
            self.motion = session.service("ALMotion")
        except RobotError:
            raise
        except RuntimeError as exc:
            raise RobotError(f"{self.url}: cannot reach ALMotion: {_qi_message(exc)}") from None
        self.session = session

    def reconnect(self) -> None:
        self._connect()

    @property
    def connected(self) -> bool:
        try:
            return bool(self.session.isConnected())
        except RuntimeError:
            return False

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t: float) -> None:
        dt = t - time.monotonic()
        if dt > 0:
            time.sleep(dt)

    def call(self, method, *args, duration=None):
        self._record(method, args, duration)
        try:
            if duration:
                return self.start(method, *args, duration=duration, record=False).wait()
            return getattr(self.motion, method)(*_jsonable(args))
        except RuntimeError as exc:
            raise _failure(self, method, exc) from None

    def start(self, method, *args, duration, record=True):
        if record:
            self._record(method, args, duration)
        try:
            fut = getattr(self.motion, method)(*_jsonable(args), _async=True)
        except RuntimeError as exc:
            raise _failure(self, method, exc) from None
        return _QiCall(self, method, fut)


class _QiCall:
    def __init__(self, motion: QiMotion, method: str, fut):
        self._m, self._method, self._fut = motion, method, fut

    def done(self) -> bool:
        return bool(self._fut.isFinished())

    def wait(self):
        while not self._fut.isFinished():
            self._fut.wait(50)  # ms: Python's signal handlers run between the waits
        try:
            return self._fut.value()
        except RuntimeError as exc:
            raise _failure(self._m, self._method, exc) from None


class ConnectionLost(RobotError):
    """The robot stopped answering."""


def _qi_message(exc: Exception) -> str:
    lines = [s.strip() for s in str(exc).splitlines() if s.strip() and not s.strip().startswith("At:")]
    return lines[0] if lines else type(exc).__name__


def _failure(motion: QiMotion, method: str, exc: Exception) -> RobotError:
    text = _qi_message(exc)
    if not motion.connected or "not connected" in text.lower() or "disconnected" in text.lower():
        return ConnectionLost(f"connection to {motion.url} lost during ALMotion.{method} ({text})")
    return RobotError(f"ALMotion.{method} failed: {text}")


# ---------------------------------------------------------------------------------------------
# pieces of the run
# ---------------------------------------------------------------------------------------------
def start_pose(pattern) -> dict[str, float]:
    """The pose a run starts and ends at: the pattern's offsets (the amplitude-0 cycle)."""
    return {n: float(o) for n, o in zip(pattern.channel_names, pattern.offsets)}


def move_time(current: dict[str, float], target: dict[str, float], fraction: float) -> float:
    """Duration (s) of the move from ``current`` to ``target`` at ``fraction`` of max speed."""
    t = MIN_MOVE_TIME
    for name, goal in target.items():
        vmax = nao.joint(name).velocity
        t = max(t, PEAK_TO_MEAN * abs(goal - current[name]) / (fraction * vmax))
    return float(t)


def farthest_pose(target: dict[str, float]) -> dict[str, float]:
    """The angles within NAO's limits farthest from ``target`` (each joint at its far limit)."""
    out = {}
    for j in nao.ARM_JOINTS:
        goal = target.get(j.name, 0.5 * (j.lower + j.upper))
        out[j.name] = j.lower if goal - j.lower > j.upper - goal else j.upper
    return out


def _envelope(t, total: float, period: float):
    """Amplitude ramp: 0 -> 1 over the first period, 1, 1 -> 0 over the last one."""
    t = np.asarray(t, float)
    return np.clip(np.minimum(t / period, (total - t) / period), 0.0, 1.0)


def timeline(pattern, speed: float, amplitude: float, periods: int, rate: float):
    """Key frames of a timeline run: ``(times (m,), angles (m, C))``; times from dt to the end."""
    w = pattern.fundamental * speed
    period = 2 * math.pi / w
    total = periods * period
    n = max(2, int(math.ceil(total * rate)))
    t = np.linspace(total / n, total, n)
    env = amplitude * _envelope(t, total, period)
    offsets = np.asarray(pattern.offsets, float)
    q = offsets[None, :] + env[:, None] * (pattern.evaluate(w * t) - offsets[None, :])
    return t, q


class _Stop:
    """Stop requests: SIGINT (once: ramp down; twice: abort) and the control file."""

    def __init__(self, info: Callable[[str], None]):
        self.requested = False
        self.reason = ""
        self._info = info
        self._old = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False

    def _handler(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.request("interrupted (Ctrl-C)")
        self._info("interrupted: ramping down and returning to the start pose (Ctrl-C again aborts at once)")

    def request(self, reason: str) -> None:
        if not self.requested:
            self.requested = True
            self.reason = reason


class _Unreadable(Exception):
    """The control file is there but cannot be used (not a regular file, too large, unreadable)."""

    def __init__(self, message: str, stamp):
        super().__init__(message)
        self.stamp = stamp


def _check_control_file(path: Path) -> None:
    """RobotError when ``path`` is there and not a regular file: a FIFO, a device or a directory
    would block or never end a read. One that does not exist yet is written later."""
    from ._files import file_kind

    try:
        st = os.stat(path)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise RobotError(f"--control {path}: cannot read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise RobotError(f"--control {path}: is {file_kind(st.st_mode)}, not a regular file; give a regular file, "
                         f"written whole while the run goes on (e.g. echo '{{\"speed\": 1.2}}' > control.json)")


def _read_control(path: Path):
    """``(text, stamp)`` of the control file, or ``(None, None)`` when it does not exist (yet).

    Opened without blocking and checked on the open descriptor, so a FIFO or device put in its
    place while running is refused rather than read; at most :data:`MAX_CONTROL_BYTES` are read.
    Raises :class:`_Unreadable`."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        return None, None
    except OSError as exc:
        raise _Unreadable(exc.strerror or type(exc).__name__, ("error", str(exc))) from None
    try:
        st = os.fstat(fd)
        stamp = (st.st_mtime_ns, st.st_size, st.st_ino)
        if not stat.S_ISREG(st.st_mode):
            from ._files import file_kind

            raise _Unreadable(f"{file_kind(st.st_mode)}, not a regular file", stamp)
        if st.st_size > MAX_CONTROL_BYTES:
            raise _Unreadable(f"{st.st_size} bytes; a control file holds at most {MAX_CONTROL_BYTES} bytes", stamp)
        data = os.read(fd, MAX_CONTROL_BYTES + 1)
    except OSError as exc:
        raise _Unreadable(exc.strerror or type(exc).__name__, ("error", str(exc))) from None
    finally:
        os.close(fd)
    if len(data) > MAX_CONTROL_BYTES:
        raise _Unreadable(f"more than {MAX_CONTROL_BYTES} bytes", stamp)
    if not data.strip():
        return None, None  # empty: being written
    return data.decode("utf-8", "replace"), stamp


class _Control:
    """The control file: JSON ``{"speed": X, "amplitude": Y, "stop": true}``, read when it changes."""

    def __init__(self, path: str | None, opts: RunOptions, info: Callable[[str], None]):
        self.path = Path(path) if path else None
        self.opts = opts
        self.info = info
        self._stamp = None
        self._pending = None  # the stamp of a file that did not parse at the last look
        self._next = 0.0
        self.speed = opts.speed
        self.amplitude = opts.amplitude
        self.stop = False
        self.stop_reason = ""

    def poll(self, now: float) -> None:
        if self.path is None or now < self._next:
            return
        self._next = now + CONTROL_POLL
        try:
            text, stamp = _read_control(self.path)
        except _Unreadable as exc:
            if exc.stamp != self._stamp:  # said once per change of the file
                self._stamp = exc.stamp
                self.info(f"{self.path}: ignored ({exc})")
            return
        if text is None or stamp == self._stamp:
            return
        from ._files import loads_json  # JSON too deep to parse is a ValueError there

        try:
            data = loads_json(text)
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
        except ValueError as exc:
            # a file being written (``echo '{...}' > file``) may be read half-way: judged again at
            # the next look, and reported only when it stays the same
            if stamp != self._pending:
                self._pending = stamp
                self._next = now  # look again at the next tick
                return
            self._stamp = stamp
            self.info(f"{self.path}: ignored ({one_line(exc)}); expected e.g. {{\"speed\": 1.2, \"amplitude\": 0.8}}")
            return
        self._stamp = stamp
        for key, bound in (("speed", self.opts.max_speed), ("amplitude", self.opts.max_amplitude)):
            if key in data:
                try:
                    v = float(data[key])
                except (TypeError, ValueError):
                    self.info(f"{self.path}: {key} {data[key]!r} is not a number; ignored")
                    continue
                if not math.isfinite(v) or v < 0:
                    self.info(f"{self.path}: {key} {data[key]!r} must be >= 0; ignored")
                    continue
                if v > bound:
                    self.info(f"{self.path}: {key} {v:g} is beyond the checked maximum {bound:g} "
                              f"(--max-{key}); using {bound:g}")
                    v = bound
                if key == "speed" and v == 0:
                    self.info(f"{self.path}: speed 0 would freeze the cycle; ignored")
                    continue
                if v != getattr(self, key):
                    self.info(f"control: {key} x{v:g}")
                setattr(self, key, v)
        if data.get("stop"):
            self.stop = True
            self.stop_reason = "stopped by the control file"


#: Keys of ``keys=True`` (stream mode, a terminal): what each does to the speed or amplitude.
KEYS = {"+": ("speed", 1.1), "=": ("speed", 1.1), "-": ("speed", 1 / 1.1),
        "]": ("amplitude", 0.1), "[": ("amplitude", -0.1)}


def check_keys() -> None:
    """Raise :class:`RobotError` unless stdin is a terminal (what ``keys=True`` reads)."""
    import sys

    try:
        ok = os.isatty(sys.stdin.fileno())
    except (AttributeError, OSError, ValueError):
        ok = False
    if not ok:
        raise RobotError("--keys needs a terminal on stdin; use --control FILE instead")


class _Keys:
    """Single keys from a terminal while streaming: ``+``/``-`` speed x1.1 / /1.1, ``]``/``[``
    amplitude +-0.1 (both bounded by the checked maxima), ``q`` ramps down and ends the run."""

    def __init__(self, control: _Control, stream=None):
        import sys

        self.control = control
        self.stream = sys.stdin if stream is None else stream
        self._saved = None

    def __enter__(self):
        import termios
        import tty

        try:
            self.fd = self.stream.fileno()
            if not os.isatty(self.fd):
                raise OSError("not a terminal")
            self._saved = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)
        except (OSError, ValueError, termios.error) as exc:
            raise RobotError(f"--keys needs a terminal on stdin ({exc}); use --control FILE instead") from None
        return self

    def __exit__(self, *exc):
        import termios

        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
        return False

    def poll(self) -> None:
        import select

        while select.select([self.fd], [], [], 0)[0]:
            data = os.read(self.fd, 32).decode("utf-8", "replace")
            if not data:
                return
            for key in data:
                c = self.control
                if key in ("q", "Q"):
                    if not c.stop:
                        c.info("keys: stop")
                    c.stop = True
                    c.stop_reason = "stopped by a key (q)"
                elif key in KEYS:
                    what, step = KEYS[key]
                    bound = c.opts.max_speed if what == "speed" else c.opts.max_amplitude
                    old = getattr(c, what)
                    new = old * step if what == "speed" else max(0.0, round(old + step, 6))
                    new = min(new, bound)
                    if new != old:
                        setattr(c, what, new)
                        c.info(f"keys: {what} x{new:.3g}" + (" (the checked maximum)" if new == bound else ""))


# ---------------------------------------------------------------------------------------------
# the run
# ---------------------------------------------------------------------------------------------
def _check(pattern, opts: RunOptions, hold: dict, current: dict | None, start: dict):
    """Pre-flight check (limits and self-collision at the largest speed and amplitude) and the
    self-collision sweep of the move to the start pose; returns (report dict, problems)."""
    from . import preflight
    from .sim.simulate import make_arms

    arms = make_arms(drumsticks=opts.drumsticks)
    rep = preflight.check(pattern, opts.max_speed, opts.max_amplitude, drumsticks=opts.drumsticks,
                          hold=hold, arms=arms)
    out = rep.to_dict()
    problems = list(rep.problems)
    if current is not None:
        mv = preflight.move_collisions(arms, {n: current[n] for n in start}, start, list(start), hold)
        out["move_to_start"] = mv
        for line in preflight.collision_lines(mv, "of the move to the start pose (as a fraction of it)"):
            problems.append(f"self-collision on the move to the start pose: {line}")
    out["problems"] = problems
    out["ok"] = not problems
    return out, problems


def run(pattern, motion: _Motion, opts: RunOptions, info: Callable[[str], None] = print, *,
        known_pose: bool = True, warn: Callable[[str], None] | None = None) -> dict:
    """Run ``pattern`` on ``motion`` (:class:`QiMotion` or :class:`PlannedMotion`).

    Returns a summary dict (``preflight``, ``calls``, ``stopped`` ...). Raises
    :class:`pcpg.errors.RobotError` when the pre-flight check refuses (before anything moves),
    and :class:`ConnectionLost` when the robot stops answering (after trying to return it to
    the start pose). ``known_pose`` False: the robot's angles are not known (a dry run).
    """
    opts.validate()
    warn = info if warn is None else warn  # the pre-flight problems and the --force warning
    if opts.keys and not isinstance(motion, PlannedMotion):
        check_keys()  # before anything moves
    if opts.mode == "timeline" and opts.periods * pattern.period / opts.speed > MAX_DURATION:
        raise RobotError(f"{opts.periods} periods at speed x{opts.speed:g} last "
                         f"{opts.periods * pattern.period / opts.speed:.0f} s; a timeline run lasts at most "
                         f"{MAX_DURATION:g} s (use --mode stream for longer runs)")
    from .sim.simulate import _channel_index

    try:
        _channel_index(pattern)
    except Exception as exc:  # noqa: BLE001 - one message for the user
        raise RobotError(str(exc)) from None
    names = list(pattern.channel_names)
    start = start_pose(pattern)
    all_joints = list(nao.JOINT_NAMES)
    angles = motion.call("getAngles", all_joints, True)
    current = dict(zip(all_joints, map(float, angles)))
    hold = {j: current[j] for j in all_joints if j not in start} if known_pose else None
    summary = {"mode": opts.mode, "joints": names, "start_pose": start, "current_pose": current,
               "known_pose": known_pose}
    report, problems = _check(pattern, opts, hold, current if known_pose else None, start)
    frames = None
    if opts.mode == "timeline":  # the key frames themselves, ramps included, against the velocity limits
        frames = timeline(pattern, opts.speed, opts.amplitude, opts.periods, opts.rate)
        ratio = _frame_velocity_ratio(names, *frames)
        report["timeline_velocity_ratio"] = ratio
        if ratio > 1.0:
            problems.append(f"velocity: the timeline's key frames need {ratio:.2f} times a joint's velocity limit")
            report["problems"], report["ok"] = problems, False
    summary["preflight"] = report
    if problems:
        listing = "\n".join(f"  - {p}" for p in problems)
        if not opts.force:
            warn(f"pre-flight check: {len(problems)} problem{'s' if len(problems) != 1 else ''}:\n{listing}")
            raise RobotError(f"pre-flight check refused the pattern ({len(problems)} problem"
                             f"{'s' if len(problems) != 1 else ''}, listed above; nothing was moved): "
                             f"fix the pattern, lower --speed/--amplitude, or pass --force to run it anyway")
        warn(f"WARNING: the pre-flight check found {len(problems)} problem{'s' if len(problems) != 1 else ''}:\n"
             f"{listing}\nWARNING: running anyway because of --force: the robot may hit itself or its limits")
    else:
        info(f"pre-flight check passed: limits at speed x{opts.max_speed:g}, amplitude x{opts.max_amplitude:g}; "
             f"no self-collision ({report['self_collision']['samples']} poses, "
             f"{'with' if opts.drumsticks else 'without'} drumsticks)")

    control = _Control(None if isinstance(motion, PlannedMotion) else opts.control, opts, info)
    t_move = _bounded_move_time(current, start, opts.move_fraction)
    stopped = None
    with _Stop(info) as stop:
        try:
            motion.call("stiffnessInterpolation", list(ARM_CHAINS), [[1.0]] * len(ARM_CHAINS),
                        [[STIFFNESS_TIME]] * len(ARM_CHAINS), duration=STIFFNESS_TIME)
            info(f"moving to the start pose over {t_move:.1f} s ...")
            motion.call("angleInterpolation", names, [start[n] for n in names], [t_move] * len(names), True,
                        duration=t_move)
            if stop.requested:  # Ctrl-C during the move: already at the start pose
                stopped = stop.reason
            elif opts.mode == "timeline":
                stopped = _run_timeline(pattern, motion, opts, names, start, stop, info, frames)
            else:
                stopped = _run_stream(pattern, motion, opts, names, start, stop, control, info)
        except ConnectionLost as exc:
            summary["calls"] = motion.calls
            raise ConnectionLost(_after_lost(motion, exc, opts, names, start, info)) from None
        except Exception as exc:  # noqa: BLE001 - stiffness is on: whatever failed, ramp down first
            summary["calls"] = motion.calls
            what = str(exc) if isinstance(exc, RobotError) else f"{type(exc).__name__}: {one_line(exc, 'no message')}"
            raise RobotError(f"the run failed with the arms stiff ({what}); "
                             f"{_ramp_down_after_failure(motion, names, start, opts, info)}") from exc
    summary["stopped"] = stopped
    summary["interrupted"] = stop.requested  # Ctrl-C (not a stop from the control file or a key)
    summary["calls"] = motion.calls
    return summary


def _bounded_move_time(current: dict, start: dict, fraction: float) -> float:
    """:func:`move_time`, refused (before anything moves) beyond :data:`MAX_MOVE_TIME`."""
    t = move_time(current, start, fraction)
    if t > MAX_MOVE_TIME:
        need = move_time(current, start, 1.0) / MAX_MOVE_TIME
        raise RobotError(f"the move to the start pose at --move-fraction {fraction:g} would take {t:.3g} s; "
                         f"at most {MAX_MOVE_TIME:g} s is accepted: use --move-fraction {min(1.0, need):.2g} "
                         f"or more")
    return t


def _back_to_start(motion, names, start, opts) -> float:
    """Move the arms from where their sensors say they are to the start pose at the run's move
    fraction (at most :data:`MAX_MOVE_TIME`); returns the move's duration (s)."""
    current = dict(zip(names, map(float, motion.call("getAngles", names, True))))
    t_back = min(move_time(current, start, opts.move_fraction), MAX_MOVE_TIME)
    motion.call("angleInterpolation", names, [start[n] for n in names], [t_back] * len(names), True,
                duration=t_back)
    return t_back


def _ramp_down_after_failure(motion, names, start, opts, info) -> str:
    """After a failure with the arms stiff: stop what runs and move back to the start pose from
    where the robot is, at the run's move fraction. Returns what was done, for the message."""
    try:
        motion.call("killTasksUsingResources", names)
        info("the run failed: ramping down to the start pose ...")
        return f"ramped down to the start pose over {_back_to_start(motion, names, start, opts):.1f} s"
    except Exception as again:  # noqa: BLE001 - say what the robot was left doing
        return f"could not ramp down ({one_line(again, type(again).__name__)}): the robot holds its last command, arms stiff"


def _after_lost(motion, exc, opts, names, start, info) -> str:
    """Try once to reconnect and return to the start pose; say honestly what happened."""
    text = str(exc)
    left = ("the robot finishes the timeline it was sent (ending at the start pose)" if opts.mode == "timeline"
            else "the robot holds its last command, arms stiff")
    if not isinstance(motion, QiMotion):
        return f"{text}; {left}"
    info(f"{text}; trying to reconnect to return to the start pose ...")
    try:
        motion.reconnect()
        if opts.mode == "timeline":
            return f"{text}; reconnected: {left}"
        return f"{text}; reconnected and returned to the start pose over " \
               f"{_back_to_start(motion, names, start, opts):.1f} s"
    except RobotError as again:
        return f"{text}; could not reconnect ({again}): {left}"


def _frame_velocity_ratio(names, t, q) -> float:
    """Largest key-frame-to-key-frame speed as a share of the joint's velocity limit."""
    v = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
    vmax = np.array([nao.joint(n).velocity for n in names])
    return float(np.max(v / vmax[None, :])) if v.size else 0.0


def _run_timeline(pattern, motion, opts, names, start, stop, info, frames):
    t, q = frames
    total = float(t[-1])
    info(f"timeline: {opts.periods} periods, {total:.1f} s, {t.size} key frames per joint "
         f"(ramp in over the first period, out over the last) ...")
    t0 = motion.now()
    handle = motion.start("angleInterpolation", names, [q[:, i].tolist() for i in range(len(names))],
                          [t.tolist()] * len(names), True, duration=total)
    while not handle.done():
        if stop.requested:
            break
        motion.sleep_until(motion.now() + 0.05)
    if not stop.requested:
        handle.wait()
        return None
    # interrupted: stop the timeline and ramp down from where it is, keeping the phase
    elapsed = min(max(motion.now() - t0, 0.0), total)
    motion.call("killTasksUsingResources", names)
    try:
        handle.wait()
    except RobotError:
        pass  # the killed interpolation may report its cancellation
    # where the robot's timeline stopped: the robot started it when the call arrived, later than
    # sent (a long call takes a while to transfer); the key frame nearest its commanded angles
    # within the last two seconds before ``elapsed`` tells the time
    now_q = np.asarray(motion.call("getAngles", names, False), float)
    window = (t >= elapsed - 2.0) & (t <= elapsed + 1e-9)
    if np.any(window):
        cand = np.nonzero(window)[0]
        elapsed = float(t[cand[np.argmin(np.max(np.abs(q[cand] - now_q[None, :]), axis=1))]])
    w = pattern.fundamental * opts.speed
    period = 2 * math.pi / w
    e0 = float(_envelope(elapsed, total, period)) * opts.amplitude
    dt = 1.0 / opts.rate
    n = max(2, int(math.ceil(period / dt)))
    u = np.linspace(period / n, period, n)
    env = e0 * (1.0 - u / period)
    offsets = np.asarray(pattern.offsets, float)
    model_now = offsets + e0 * (pattern.evaluate(w * elapsed) - offsets)
    qd = offsets[None, :] + env[:, None] * (pattern.evaluate(w * (elapsed + u)) - offsets[None, :])
    qd += (now_q - model_now)[None, :] * (1.0 - u / period)[:, None]  # start exactly where it is, fade out
    motion.call("angleInterpolation", names, [qd[:, i].tolist() for i in range(len(names))],
                [u.tolist()] * len(names), True, duration=period)
    info(f"stopped at {elapsed:.1f} s; ramped down over {period:.2f} s to the start pose")
    return stop.reason


def _stream_fraction(pattern, opts) -> float:
    """``setAngles``' fractionMaxSpeed: 1.5 times the largest share of a velocity limit the
    pattern needs at the largest speed and amplitude (at least 0.1, at most 1)."""
    from .sim import metrics as _m

    phases = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
    _, dq, _ = _m.pattern_path(pattern, phases, opts.max_amplitude)
    need = 0.0
    for i, name in enumerate(pattern.channel_names):
        peak = float(np.max(np.abs(dq[:, i]))) * pattern.fundamental * opts.max_speed
        need = max(need, peak / nao.joint(name).velocity)
    return float(min(1.0, max(0.1, 1.5 * need)))


def _run_stream(pattern, motion, opts, names, start, stop, control, info):
    if opts.keys and not isinstance(motion, PlannedMotion):
        info("keys: + / - speed, ] / [ amplitude, q stop")
        with _Keys(control) as keys:
            return _stream_loop(pattern, motion, opts, names, start, stop, control, info, keys)
    return _stream_loop(pattern, motion, opts, names, start, stop, control, info, None)


def _stream_loop(pattern, motion, opts, names, start, stop, control, info, keys):
    from .pattern import PatternGenerator

    tick = 1.0 / opts.rate
    sub = max(1, int(math.ceil(tick / GENERATOR_DT - 1e-9)))
    gen = PatternGenerator(pattern, dt=tick / sub)
    gen.set_frequency_scale(opts.speed)
    gen.set_amplitude_scale(0.0)
    gen.run(int(round(4.0 / (tick / sub))))  # the amplitude filter settles at 0: the start pose
    fraction = _stream_fraction(pattern, opts)
    offsets = np.asarray(pattern.offsets, float)
    w0 = pattern.fundamental
    if opts.duration is not None:
        rhythm = float(opts.duration)
        what = f"{rhythm:g} s"
    else:
        rhythm = (opts.periods - 1) * 2 * math.pi / (w0 * opts.speed)  # the last period is the ramp out
        what = f"{opts.periods} periods"
    info(f"streaming at {opts.rate:g} Hz (setAngles, fractionMaxSpeed {fraction:.2f}) for {what}"
         + (f"; control file {opts.control}" if opts.control and not isinstance(motion, PlannedMotion) else "")
         + " ...")
    t0 = motion.now()
    k = 0
    steps = 1  # ticks the generator advances before the next command
    amp = 0.0  # the amplitude command (before the generator's filter)
    ramp_from = None  # (time, amplitude) when ramping down began
    reason = None
    while True:
        now = motion.now()
        t = now - t0
        control.poll(now)
        if keys is not None:
            keys.poll()
        if ramp_from is None:
            if control.stop:
                reason = control.stop_reason
            elif stop.requested:
                reason = stop.reason
            elif t >= rhythm:
                reason = None
            if control.stop or stop.requested or t >= rhythm:
                ramp_from = (t, amp)
        period = 2 * math.pi / (w0 * max(control.speed, 1e-9))
        if ramp_from is None:
            amp = min(control.amplitude, amp + control.amplitude * steps * tick / period)  # ramp in over a period
        else:
            amp = max(0.0, ramp_from[1] * (1.0 - (t - ramp_from[0]) / period))
        gen.set_frequency_scale(control.speed)
        gen.set_amplitude_scale(amp)
        for _ in range(sub * steps):
            gen.step()
        pos = np.asarray(gen.position, float)
        motion.call("setAngles", names, pos.tolist(), fraction)
        if ramp_from is not None and amp == 0.0 and float(np.max(np.abs(pos - offsets))) < 1e-3:
            break
        if ramp_from is not None and t - ramp_from[0] > 4 * period + 5.0:  # the filter never settled
            break
        # the next tick; when a call came back late, ticks are skipped (not sent in a burst) and
        # the generator advances by the time that passed, so the rhythm keeps the wall clock
        after = max(k + 1, int((motion.now() - t0) / tick) + 1)
        steps, k = after - k, after
        motion.sleep_until(t0 + k * tick)
    # the last commands sit at the start pose (within 1 mrad): land on it exactly
    t_back = MIN_MOVE_TIME
    motion.call("angleInterpolation", names, [start[n] for n in names], [t_back] * len(names), True,
                duration=t_back)
    info("ramped down and back at the start pose" + (f" ({reason})" if reason else ""))
    return reason


def plan(pattern, opts: RunOptions, info: Callable[[str], None] = lambda s: None,
         warn: Callable[[str], None] | None = None) -> dict:
    """The dry run: the exact call sequence with times, without connecting (see module notes).

    Refuses like :func:`run` when the pre-flight check fails and ``opts.force`` is not set."""
    start = start_pose(pattern)
    pose = farthest_pose(start)
    motion = PlannedMotion(pose)
    summary = run(pattern, motion, opts, info, known_pose=False, warn=warn)
    summary["notes"] = [
        "dry run: nothing was connected; times are planned, from the first call",
        "the robot's current angles are unknown: the move to the start pose is planned from the angles "
        "within NAO's limits farthest from it (the longest it can take)",
        "joints the pattern does not drive were checked at pcpg's default pose (pcpg.sim.model.DEFAULT_POSE); "
        "a real run checks them at the robot's angles",
        "calls with duration_s block for that long (angleInterpolation, stiffnessInterpolation)",
    ]
    return summary


def write_json(path, data: dict) -> Path:
    from . import _files

    return _files.write_text(Path(path), json.dumps(data, indent=1, allow_nan=False) + "\n")
