"""Arms that move without a rhythm: how often each method learns a rhythm that is not there.

Each take is a generated Kinect recording (``pcpg.testing.recordings.restless_points``): every arm
angle a moving average of 15, 30 or 60 samples (0.5, 1 or 2 s at 30 Hz) of white noise about a
raised pose, 0.5 cm of sensor noise, 20 seeds each, over 20 s and 45 s. Each take is loaded as a
file and learned by rsl and the Fourier fit, with the hands rule (``min_hand_repeat``, the
default) and without it (0). Anything learned is a false rhythm; the counts are the result, with
the hands' figure (``pcpg.learning.hand_repetition``) at the period each false rhythm had.

Usage: python benchmarks/bench_restless.py [--durations 20,45] [--seeds 20]
Writes benchmarks/results/bench_restless.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import pcpg
from pcpg.learning import hand_repetition
from pcpg.testing.recordings import restless_points, write_kinect

ROOT = Path(__file__).resolve().parents[1]
WINDOWS = (15, 30, 60)
METHODS = ("rsl", "fourier")


def evaluate(durations, seeds, progress=None):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for duration in durations:
            for seed in range(seeds):
                for window in WINDOWS:
                    path = Path(tmp) / f"restless_{duration:g}_{seed}_{window}.txt"
                    write_kinect(path, *restless_points(seed, window, duration=duration))
                    demo = pcpg.load_demonstration(path)
                    row = dict(duration=duration, seed=seed, window=window, methods={})
                    for method in METHODS:
                        for rule in (True, False):
                            key = method if rule else f"{method}_without_the_rule"
                            start = time.perf_counter()
                            try:
                                options = {} if rule else {"min_hand_repeat": 0}
                                period = float(pcpg.learn(demo, method=method, options=options).pattern.period)
                                hands = hand_repetition(demo.cleaning, period)
                                entry = dict(learned=True, period=period, hands=hands["repeat"] if hands else None)
                            except pcpg.PcpgError as exc:
                                entry = dict(learned=False, reason=str(exc).split(": ", 1)[-1][:160])
                            entry["wall_time"] = time.perf_counter() - start
                            row["methods"][key] = entry
                    rows.append(row)
                if progress:
                    progress(duration, seed)
    keys = [m if rule else f"{m}_without_the_rule" for m in METHODS for rule in (True, False)]
    summary = {}
    for duration in durations:
        sel = [r for r in rows if r["duration"] == duration]
        summary[f"{duration:g} s"] = dict(takes=len(sel), learned={
            k: int(sum(r["methods"][k]["learned"] for r in sel)) for k in keys})
    return rows, summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", default="20,45")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args(argv)
    durations = [float(d) for d in args.durations.split(",") if d]
    start = time.perf_counter()
    rows, summary = evaluate(durations, args.seeds,
                             progress=lambda d, s: print(f"[{d:g} s] seed {s}", file=sys.stderr, flush=True))
    result = dict(benchmark="bench_restless", date=time.strftime("%Y-%m-%d"), machine=platform.machine(),
                  python=platform.python_version(), pcpg=pcpg.__version__, wall_time=time.perf_counter() - start,
                  windows=list(WINDOWS), seeds=args.seeds, summary=summary, rows=rows)
    from pcpg._files import write_text

    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "bench_restless.json", json.dumps(result, indent=1) + "\n")
    for duration, s in summary.items():
        print(f"{duration}: {s['takes']} takes; false rhythms learned: "
              + ", ".join(f"{k} {v}" for k, v in s["learned"].items()))
    for r in rows:
        for k, e in r["methods"].items():
            if e["learned"]:
                hands = "-" if e["hands"] is None else f"{e['hands']:.2f}"
                print(f"  {r['duration']:g} s seed {r['seed']:2d} window {r['window']:2d}  {k:26s} "
                      f"{e['period']:.2f} s  hands {hands}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
