"""Command rate and jitter of ``pcpg run-nao --mode stream``, from the robot's side.

The stand-in robot (pcpg.testing.fake_nao: a qi.Session on 127.0.0.1 with a service registered
as ``ALMotion``) records the time (``time.monotonic()``) at which every ``setAngles`` call
arrives. In the same run, side by side:

* ``stream``: ``pcpg run-nao PATTERN --mode stream`` (a subprocess, the real command line)
  against the fake robot, at ``--rate`` Hz: the generator steps, one ``setAngles`` per tick
  over qi, and the loop sleeps until the next tick;
* ``baseline_sleep``: a plain ``time.sleep`` loop in this process at the same rate, with the
  same deadline scheme (sleep until t0 + k / rate), doing nothing else: what the machine's
  scheduler alone gives;
* ``baseline_qi``: the same loop sending the same ``setAngles`` over qi (no generator, no
  checks): what the transport adds.

For each: the number of ticks, the achieved rate, the interval between calls (mean, standard
deviation, 1st/99th percentile, worst) and the lateness against the ideal tick times. The
machine may be shared: run it a few times; the worst case is the number to read.

    python benchmarks/bench_nao_stream.py [--rate 50] [--seconds 10] [--out benchmarks/results/bench_nao_stream.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def stats(times, rate):
    t = np.asarray(times, float)
    d = np.diff(t)
    ideal = t[0] + np.arange(t.size) / rate
    late = t - ideal
    return {
        "ticks": int(t.size),
        "rate_hz": float((t.size - 1) / (t[-1] - t[0])) if t.size > 1 else None,
        "interval_mean_ms": float(1e3 * d.mean()),
        "interval_std_ms": float(1e3 * d.std()),
        "interval_p01_ms": float(1e3 * np.percentile(d, 1)),
        "interval_p99_ms": float(1e3 * np.percentile(d, 99)),
        "interval_max_ms": float(1e3 * d.max()),
        "lateness_max_ms": float(1e3 * (late - late.min()).max()),
    }


def sleep_loop(rate, seconds):
    out = []
    t0 = time.monotonic()
    for k in range(int(seconds * rate)):
        out.append(time.monotonic())
        dt = t0 + (k + 1) / rate - time.monotonic()
        if dt > 0:
            time.sleep(dt)
    return out


def qi_loop(url, rate, seconds, names, angles):
    import qi

    qi.logging.setLevel(qi.logging.SILENT)
    s = qi.Session()
    s.connect(url)
    m = s.service("ALMotion")
    t0 = time.monotonic()
    for k in range(int(seconds * rate)):
        m.setAngles(names, angles, 0.5)
        dt = t0 + (k + 1) / rate - time.monotonic()
        if dt > 0:
            time.sleep(dt)
    s.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_nao_stream.json"))
    args = ap.parse_args(argv)

    from pcpg.nao_runner import start_pose
    from pcpg.testing import drum_pattern
    from pcpg.testing.fake_nao import FakeRobot

    pattern = drum_pattern()
    names = list(pattern.channel_names)
    start = start_pose(pattern)
    results = {"machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                           "cpus": os.cpu_count()},
               "rate_hz": args.rate, "seconds": args.seconds, "pattern": "pcpg.testing.drum_pattern, 10 joints"}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = tmp / "drum.json"
        pattern.save(path)
        results["baseline_sleep"] = stats(sleep_loop(args.rate, args.seconds), args.rate)

        robot = FakeRobot(tmp / "qi.jsonl")
        try:
            qi_loop(robot.url, args.rate, args.seconds, names, [start[n] for n in names])
            results["baseline_qi"] = stats([c["t"] for c in robot.calls("setAngles")], args.rate)
        finally:
            robot.stop()

        robot = FakeRobot(tmp / "stream.jsonl")
        try:
            r = subprocess.run([sys.executable, "-m", "pcpg", "run-nao", str(path), "--url", robot.url,
                                "--mode", "stream", "--duration", str(args.seconds), "--rate", str(args.rate),
                                "--move-fraction", "1"], capture_output=True, text=True, timeout=args.seconds + 120)
            if r.returncode != 0:
                raise SystemExit(f"run-nao failed: {r.stderr}")
            sets = [c["t"] for c in robot.calls("setAngles")]
            results["stream"] = stats(sets, args.rate)
            results["stream"]["note"] = ("every setAngles of the run: the ramp in, the rhythm, and the ramp out "
                                         "(which lasts until the generator's amplitude filter settles)")
        finally:
            robot.stop()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    for key in ("baseline_sleep", "baseline_qi", "stream"):
        s = results[key]
        print(f"{key:15s} {s['ticks']:5d} ticks  {s['rate_hz']:7.2f} Hz  interval {s['interval_mean_ms']:6.2f} "
              f"+- {s['interval_std_ms']:5.2f} ms (p99 {s['interval_p99_ms']:6.2f}, max {s['interval_max_ms']:6.2f})  "
              f"late at most {s['lateness_max_ms']:6.2f} ms")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
