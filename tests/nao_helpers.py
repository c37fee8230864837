"""Helpers for the NAO runner tests: a pattern whose sticks cross, and the fake robot process."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def has_qi() -> bool:
    try:
        import qi  # noqa: F401
    except ImportError:
        return False
    return True


needs_qi = pytest.mark.skipif(not has_qi(), reason="the qi package (NAOqi messaging, pcpg[nao]) is not installed")


def crossing_pattern(hz: float = 0.8):
    """Both forearms bent across the body in front of the chest; the elbows bend further in
    during the second half of each cycle, and the drumsticks cross (stick-stick contact) there.
    Without sticks nothing touches; at amplitude 0 (the start pose) nothing touches."""
    import pcpg

    left = {"LShoulderPitch": (0.3, []), "LShoulderRoll": (0.3, []), "LElbowYaw": (-0.5, []),
            "LElbowRoll": (-0.75, [(1, 0.5, 0.0)])}
    comps = dict(left)
    for name, (off, parts) in left.items():
        same = name.endswith("Pitch")  # pitch is not mirrored; roll and yaw are
        comps["R" + name[1:]] = (off if same else -off,
                                 [(k, a, p if same else p + math.pi) for k, a, p in parts])
    return pcpg.Pattern.from_components(2 * math.pi * hz, comps)


class FakeRobot:
    """tests/fake_almotion.py in a subprocess: ``url``, ``calls()`` (the recorded calls)."""

    def __init__(self, record: Path):
        self.record = Path(record)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
        self.log = self.record.with_suffix(".stderr")
        with open(self.log, "w") as err:
            self.proc = subprocess.Popen([sys.executable, str(HERE / "fake_almotion.py"), str(self.record)],
                                         stdout=subprocess.PIPE, stderr=err, text=True, env=env)
        line = self.proc.stdout.readline()
        self.proc.stdout.close()
        if not line.startswith("URL "):
            self.proc.kill()
            self.proc.wait(10)
            raise RuntimeError(f"the fake robot did not start: {line!r} {self.log.read_text()}")
        self.url = line.split()[1]

    def calls(self, method: str | None = None) -> list[dict]:
        if not self.record.exists():
            return []
        text = self.record.read_text()
        lines = text.split("\n")
        if not text.endswith("\n"):
            lines = lines[:-1]  # the line the robot is writing now: not a whole record yet
        out = [json.loads(line) for line in lines if line.strip()]
        return [c for c in out if method is None or c["method"] == method]

    def wait_for(self, method: str, count: int = 1, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while len(self.calls(method)) < count:
            if time.monotonic() > end:
                raise AssertionError(f"no {count} {method} calls within {timeout} s")
            time.sleep(0.05)

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
