"""Sub-windows of the shared real recordings: a check on recordings the learner has not seen.

Each trustworthy recording of ../shared/demos (reference_periods.json: acf_peak >= 0.45, two
periods or more) is cut to six windows (the whole, the first and last 75 % and 60 %, the middle
76 %) after loading, keeping those that still hold 2.3 reference periods, and each window is
learned by rsl and by the Fourier baseline. A window starts and ends elsewhere in the motion and
holds fewer periods than the recording, so a rule fitted to the whole recordings shows here.
Counts: learned within 5 % of the reference period, per method.

Usage: python benchmarks/bench_crops.py [--shared ../shared] [--methods rsl,fourier]
Writes benchmarks/results/bench_crops.json.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

import pcpg

ROOT = Path(__file__).resolve().parents[1]
WINDOWS = ((0.0, 1.0), (0.0, 0.75), (0.25, 1.0), (0.12, 0.88), (0.0, 0.6), (0.4, 1.0))
MIN_PERIODS = 2.3
WITHIN = 0.05


def _bench_real():
    spec = importlib.util.spec_from_file_location("bench_real", ROOT / "benchmarks" / "bench_real.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def evaluate(shared: Path, methods=("rsl", "fourier"), progress=None):
    trustworthy = _bench_real().trustworthy
    demos = shared / "demos"
    refs = json.loads((demos / "reference_periods.json").read_text())["recordings"]
    rows = []
    names = [n for n, r in sorted(refs.items()) if trustworthy(r)]
    for i, name in enumerate(names):
        ref = refs[name]
        demo = pcpg.load_demonstration(demos / name)
        t, a = np.asarray(demo.time), np.asarray(demo.angles)
        D = t[-1] - t[0]
        for lo, hi in WINDOWS:
            if (hi - lo) * D < MIN_PERIODS * ref["period_s"]:
                continue
            keep = (t >= t[0] + lo * D) & (t <= t[0] + hi * D)
            row = dict(recording=name, window=[lo, hi], duration=float((hi - lo) * D),
                       reference_period=ref["period_s"], methods={})
            for m in methods:
                start = time.perf_counter()
                try:
                    r = pcpg.learn(t[keep] - t[keep][0], a[keep], demo.joint_names, method=m)
                    period = float(r.pattern.period)
                    row["methods"][m] = dict(learned=True, period=period,
                                             within=abs(period / ref["period_s"] - 1) <= WITHIN,
                                             wall_time=time.perf_counter() - start)
                except pcpg.PcpgError as exc:
                    row["methods"][m] = dict(learned=False, reason=str(exc), within=False,
                                             wall_time=time.perf_counter() - start)
            rows.append(row)
        if progress:
            progress(i + 1, len(names), name)
    summary = {m: dict(within=int(sum(r["methods"][m]["within"] for r in rows)), windows=len(rows),
                       refused=int(sum(not r["methods"][m]["learned"] for r in rows))) for m in methods}
    return rows, summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared")
    ap.add_argument("--methods", default="rsl,fourier")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args(argv)
    methods = tuple(m for m in args.methods.split(",") if m)
    start = time.perf_counter()
    rows, summary = evaluate(args.shared, methods,
                             progress=lambda i, n, name: print(f"[{i}/{n}] {name}", file=sys.stderr, flush=True))
    result = dict(benchmark="bench_crops", date=time.strftime("%Y-%m-%d"), machine=platform.machine(),
                  python=platform.python_version(), pcpg=pcpg.__version__, wall_time=time.perf_counter() - start,
                  summary=summary, windows=rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_crops.json").write_text(json.dumps(result, indent=1) + "\n")
    for m, s in summary.items():
        print(f"{m:8s} {s['within']}/{s['windows']} windows within 5 % of the reference period ({s['refused']} refused)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
