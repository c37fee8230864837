"""``pcpg.testing.fake_nao``: a stand-in for NAO behind the real transport, a ``qi.Session``
listening on 127.0.0.1 with a service registered as ``ALMotion``.

It implements the ALMotion calls pcpg uses, with NAOqi's signatures (``getAngles(names,
useSensors)``, ``setAngles(names, angles, fractionMaxSpeed)``, ``angleInterpolation(names,
angleLists, timeLists, isAbsolute)`` (blocking), ``setStiffnesses``, ``stiffnessInterpolation``,
``getStiffnesses``, ``killTasksUsingResources``), keeps a joint state that moves like the
robot's (``setAngles`` towards the target at ``fractionMaxSpeed`` times the joint's velocity
limit; interpolations through their key frames), and enforces NAO's limits as ALMotion does:
a joint or chain name it does not know is rejected (the call raises), angles beyond a joint's
limits are clamped (and the clamp is recorded). Every call is appended to a JSON-lines file
with its time (``time.monotonic()``, the same clock in every process) and, for motion calls,
what the fake saw (clamps, the fastest key-frame velocity as a share of the joint's limit).
Not a physics model: the joints follow their commands exactly.

Run it in its own process: ``python -m pcpg.testing.fake_nao RECORD.jsonl`` prints ``URL
tcp://127.0.0.1:PORT`` and serves until SIGTERM or Ctrl-C. :class:`FakeRobot` does that from
Python (``url``, ``calls()``, ``wait_for()``, ``stop()``, ``kill()``)::

    from pcpg.testing.fake_nao import FakeRobot

    robot = FakeRobot("calls.jsonl")
    try:
        ...  # pcpg run-nao PATTERN --url robot.url
        print(len(robot.calls("setAngles")))
    finally:
        robot.stop()

The service needs the ``qi`` package (NAOqi's messaging, ``pip install 'pcpg[nao]'``); it is
imported only when the service starts, and its absence is reported as a
:class:`ModuleNotFoundError` that says so. Importing this module, and reading a record with
:func:`read_calls`, need no ``qi``.
"""

from __future__ import annotations

import importlib.util
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from .. import nao

__all__ = ["FakeRobot", "FakeALMotion", "read_calls", "main", "REST", "CHAINS"]

QI_MISSING = ("pcpg.testing.fake_nao needs the 'qi' package (NAOqi's messaging) to serve a fake ALMotion; "
              "install it with pip install 'pcpg[nao]'")


def _import_qi():
    try:
        import qi
    except ImportError:
        raise ModuleNotFoundError(QI_MISSING, name="qi") from None
    return qi


ARM = {j.name: j for j in nao.ARM_JOINTS}
HANDS = ("LHand", "RHand")
OTHER = ("HeadYaw", "HeadPitch", "LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch",
         "LAnkleRoll", "RHipYawPitch", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll")
CHAINS = {
    "LArm": [*nao.LEFT_ARM, "LHand"],
    "RArm": [*nao.RIGHT_ARM, "RHand"],
    "Head": ["HeadYaw", "HeadPitch"],
    "LLeg": [n for n in OTHER if n.startswith("L")],
    "RLeg": [n for n in OTHER if n.startswith("R")],
}
CHAINS["Body"] = [*CHAINS["Head"], *CHAINS["LArm"], *CHAINS["LLeg"], *CHAINS["RLeg"], *CHAINS["RArm"]]
ALL = CHAINS["Body"]
#: Where the fake's arms start: hanging down beside the body.
REST = {"LShoulderPitch": 1.45, "LShoulderRoll": 0.2, "LElbowYaw": -1.2, "LElbowRoll": -0.4, "LWristYaw": 0.0,
        "RShoulderPitch": 1.45, "RShoulderRoll": -0.2, "RElbowYaw": 1.2, "RElbowRoll": 0.4, "RWristYaw": 0.0}


def _names(names, method):
    names = [names] if isinstance(names, str) else list(names)
    out = []
    for n in names:
        if n in CHAINS:
            out += CHAINS[n]
        elif n in ALL:
            out.append(n)
        else:
            raise RuntimeError(f"ALMotion::{method}: unknown joint or chain name {n!r}")
    return out


def _per_joint(values, count, method, what):
    """ALMotion's flexible lists: a number, one per name, or one list per name."""
    if isinstance(values, (int, float)):
        return [[float(values)]] * count
    values = list(values)
    if len(values) != count:
        raise RuntimeError(f"ALMotion::{method}: {count} names but {len(values)} {what}")
    return [[float(v)] if isinstance(v, (int, float)) else [float(x) for x in v] for v in values]


class _Track:
    """One joint's motion: piecewise-linear in time from (t0, a0) through key frames."""

    def __init__(self, angle):
        self.times = [time.monotonic()]
        self.angles = [angle]

    def at(self, t):
        ts, qs = self.times, self.angles
        if t <= ts[0]:
            return qs[0]
        for i in range(1, len(ts)):
            if t <= ts[i]:
                f = (t - ts[i - 1]) / (ts[i] - ts[i - 1]) if ts[i] > ts[i - 1] else 1.0
                return qs[i - 1] + f * (qs[i] - qs[i - 1])
        return qs[-1]


def _clamp(name, angle):
    j = ARM.get(name)
    if j is None:
        return angle, False
    c = min(max(angle, j.lower), j.upper)
    return c, c != angle


class FakeALMotion:
    """The fake ALMotion service; :func:`main` registers it (as qi's ``multiThreaded``: its calls
    may run concurrently, a lock guards the state) and records every call to ``record_path``."""

    def __init__(self, record_path):
        self._lock = threading.Lock()
        self._file = open(record_path, "a", encoding="utf-8")
        self.tracks = {n: _Track(REST.get(n, 0.0)) for n in ALL}
        self.stiffness = {n: 0.0 for n in ALL}
        self._kill = threading.Event()
        self._generation = 0

    def _log(self, method, args, **extra):
        entry = {"t": time.monotonic(), "method": method, "args": args, **extra}
        with self._lock:
            self._file.write(json.dumps(entry) + "\n")
            self._file.flush()

    # -- sensors ----------------------------------------------------------------------------
    def getAngles(self, names, useSensors):
        js = _names(names, "getAngles")
        now = time.monotonic()
        with self._lock:
            out = [float(self.tracks[n].at(now)) for n in js]
        self._log("getAngles", [names, bool(useSensors)], result=out)
        return out

    def getStiffnesses(self, names):
        js = _names(names, "getStiffnesses")
        with self._lock:
            out = [self.stiffness[n] for n in js]
        self._log("getStiffnesses", [names], result=out)
        return out

    # -- stiffness ----------------------------------------------------------------------------
    def setStiffnesses(self, names, stiffnesses):
        js = _names(names, "setStiffnesses")
        vals = _per_joint(stiffnesses, len(names) if not isinstance(names, str) else 1, "setStiffnesses",
                          "stiffnesses")
        self._apply_stiffness(names, [v[-1] for v in vals])
        self._log("setStiffnesses", [names, stiffnesses], joints=js)

    def stiffnessInterpolation(self, names, stiffnessLists, timeLists):
        js = _names(names, "stiffnessInterpolation")
        count = len(names) if not isinstance(names, str) else 1
        vals = _per_joint(stiffnessLists, count, "stiffnessInterpolation", "stiffness lists")
        times = _per_joint(timeLists, count, "stiffnessInterpolation", "time lists")
        self._log("stiffnessInterpolation", [names, stiffnessLists, timeLists], joints=js)
        time.sleep(max(t[-1] for t in times))
        self._apply_stiffness(names, [v[-1] for v in vals])

    def _apply_stiffness(self, names, values):
        names = [names] if isinstance(names, str) else list(names)
        with self._lock:
            for n, v in zip(names, values):
                for j in _names(n, "stiffness"):
                    self.stiffness[j] = min(max(float(v), 0.0), 1.0)

    # -- joints ---------------------------------------------------------------------------------
    def setAngles(self, names, angles, fractionMaxSpeed):
        js = _names(names, "setAngles")
        angles = [float(angles)] if isinstance(angles, (int, float)) else [float(a) for a in angles]
        if len(angles) != len(js):
            raise RuntimeError(f"ALMotion::setAngles: {len(js)} joints but {len(angles)} angles")
        frac = min(max(float(fractionMaxSpeed), 0.0), 1.0)
        now = time.monotonic()
        clamped = []
        with self._lock:
            for n, a in zip(js, angles):
                a, c = _clamp(n, a)
                if c:
                    clamped.append(n)
                a0 = self.tracks[n].at(now)
                v = frac * (ARM[n].velocity if n in ARM else 8.0)
                dt = abs(a - a0) / v if v > 0 else 0.0
                tr = _Track(a0)
                tr.times = [now, now + dt]
                tr.angles = [a0, a]
                self.tracks[n] = tr
        self._log("setAngles", [names, angles, fractionMaxSpeed], clamped=clamped,
                  fraction_ok=0.0 < float(fractionMaxSpeed) <= 1.0)

    def angleInterpolation(self, names, angleLists, timeLists, isAbsolute):
        js = _names(names, "angleInterpolation")
        count = len(js)
        angs = _per_joint(angleLists, count, "angleInterpolation", "angle lists")
        times = _per_joint(timeLists, count, "angleInterpolation", "time lists")
        now = time.monotonic()
        clamped, ratio = [], 0.0
        with self._lock:
            self._kill.clear()
            self._generation += 1
            gen = self._generation
            for n, qa, ta in zip(js, angs, times):
                if len(qa) != len(ta):
                    raise RuntimeError(f"ALMotion::angleInterpolation: {n}: {len(qa)} angles but {len(ta)} times")
                if any(b <= a for a, b in zip([0.0, *ta], ta)):
                    raise RuntimeError(f"ALMotion::angleInterpolation: {n}: times must increase from > 0")
                a0 = self.tracks[n].at(now)
                target = [a if isAbsolute else a0 + a for a in qa]
                fixed = []
                for a in target:
                    a, c = _clamp(n, a)
                    if c and n not in clamped:
                        clamped.append(n)
                    fixed.append(a)
                tr = _Track(a0)
                tr.times = [now, *(now + t for t in ta)]
                tr.angles = [a0, *fixed]
                if n in ARM:
                    for i in range(1, len(tr.times)):
                        v = abs(tr.angles[i] - tr.angles[i - 1]) / (tr.times[i] - tr.times[i - 1])
                        ratio = max(ratio, v / ARM[n].velocity)
                self.tracks[n] = tr
        end = now + max(t[-1] for t in times)
        self._log("angleInterpolation", [names, angleLists, timeLists, bool(isAbsolute)], clamped=clamped,
                  max_velocity_ratio=ratio, duration=end - now)
        while time.monotonic() < end:  # blocking, like ALMotion; killTasksUsingResources ends it
            if self._kill.wait(min(0.01, max(0.0, end - time.monotonic()))) and self._generation == gen:
                break

    def killTasksUsingResources(self, resourceNames):
        js = _names(resourceNames, "killTasksUsingResources")
        now = time.monotonic()
        with self._lock:
            for n in js:
                self.tracks[n] = _Track(self.tracks[n].at(now))
            self._kill.set()
        self._log("killTasksUsingResources", [resourceNames])


def main(argv=None) -> int:
    """``python -m pcpg.testing.fake_nao RECORD.jsonl``: serve until SIGTERM or SIGINT."""
    argv = sys.argv if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m pcpg.testing.fake_nao RECORD.jsonl", file=sys.stderr)
        return 2
    try:
        qi = _import_qi()
    except ModuleNotFoundError as exc:
        print(exc, file=sys.stderr)
        return 2
    qi.logging.setLevel(qi.logging.SILENT)
    record = argv[1]
    session = qi.Session()
    session.listenStandalone("tcp://127.0.0.1:0")
    service = qi.multiThreaded()(FakeALMotion)(record)
    session.registerService("ALMotion", service)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *a: done.set())
    signal.signal(signal.SIGINT, lambda *a: done.set())
    print("URL", session.endpoints()[0], flush=True)
    while not done.wait(0.1):
        pass
    session.close()
    return 0


def read_calls(record, method: str | None = None) -> list[dict]:
    """The calls recorded in ``record`` (a JSON-lines file the fake writes), oldest first; only
    those of ``method`` if given. A last line still being written is left out."""
    record = Path(record)
    if not record.exists():
        return []
    text = record.read_text()
    lines = text.split("\n")
    if not text.endswith("\n"):
        lines = lines[:-1]  # the line the robot is writing now: not a whole record yet
    out = [json.loads(line) for line in lines if line.strip()]
    return [c for c in out if method is None or c["method"] == method]


class FakeRobot:
    """The fake ALMotion in a subprocess (``python -m pcpg.testing.fake_nao record``), started
    at construction: ``url`` is where it listens, :meth:`calls` what it has recorded, ``log`` its
    stderr (``record`` with the suffix ``.stderr``).

    Raises :class:`ModuleNotFoundError` if ``qi`` is not installed, :class:`RuntimeError` (with
    the process's stderr) if the process does not start.
    """

    def __init__(self, record):
        if importlib.util.find_spec("qi") is None:
            raise ModuleNotFoundError(QI_MISSING, name="qi")
        self.record = Path(record)
        self.log = self.record.with_suffix(".stderr")
        with open(self.log, "w") as err:
            self.proc = subprocess.Popen([sys.executable, "-m", "pcpg.testing.fake_nao", str(self.record)],
                                         stdout=subprocess.PIPE, stderr=err, text=True)
        line = self.proc.stdout.readline()
        self.proc.stdout.close()
        if not line.startswith("URL "):
            self.proc.kill()
            self.proc.wait(10)
            raise RuntimeError(f"the fake robot did not start: {line!r} {self.log.read_text()}")
        self.url = line.split()[1]

    def calls(self, method: str | None = None) -> list[dict]:
        """The calls recorded so far (see :func:`read_calls`)."""
        return read_calls(self.record, method)

    def wait_for(self, method: str, count: int = 1, timeout: float = 60.0) -> None:
        """Wait until ``count`` calls of ``method`` are recorded; AssertionError after ``timeout`` s."""
        end = time.monotonic() + timeout
        while len(self.calls(method)) < count:
            if time.monotonic() > end:
                raise AssertionError(f"no {count} {method} calls within {timeout} s")
            time.sleep(0.05)

    def kill(self) -> None:
        """End the robot process at once (SIGKILL): it answers no more calls."""
        self.proc.kill()
        self.proc.wait(10)

    def stop(self) -> None:
        """End the robot (SIGTERM, then SIGKILL after 10 s) if it still runs."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()


if __name__ == "__main__":
    sys.exit(main())
