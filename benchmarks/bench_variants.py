"""Variants of the shared real recordings: faster and slower takes, other frame rates, noisier
sensors. Each trustworthy recording of ../shared/demos (reference_periods.json, by bench_real's rule:
acf_peak >= 0.45 and >= 2 periods) is changed before cleaning, as another person, camera or mocap rig would give it,
and learned by each method; a period within 5 % of the reference (scaled by the speed) counts.

- ``speed0.7``, ``speed1.4``: the same motion 0.7 or 1.4 times as fast (timestamps scaled);
- ``rate60``, ``rate120``, ``rate480``: positions resampled to 60, 120 or 480 Hz (linear; an optical
  mocap rig records at 480 Hz);
- ``noise1``, ``noise2``, ``noise3``: Gaussian noise of 1, 2 or 3 cm on every point, scaled to
  the person (shoulder width taken as 36 cm), drawn from a fixed seed;
- ``rest1.5``, ``rest3``: the person stands still for 1.5 or 3 s before and after the take (its
  first and last pose held, with 0.3 cm of sensor noise). The loader cuts at most 45 % of a
  recording at each end and judges the ends by the mean over a period, so up to about half a
  period of the rest is kept.

The loader's cleaning, retargeting and trimming run on each variant as on a file.

Usage: python benchmarks/bench_variants.py [--shared ../shared] [--methods rsl,fourier] [--kinds ...]
Writes benchmarks/results/bench_variants.json and bench_variants.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

import pcpg
from bench_real import WITHIN, trustworthy  # the same trust rule and tolerance as bench_real (this folder)
from pcpg.loaders import load_points, points_to_demonstration

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("speed0.7", "speed1.4", "rate60", "rate120", "rate480", "noise1", "noise2", "noise3", "rest1.5", "rest3")
REST_NOISE_CM = 0.3
SHOULDER_WIDTH_CM = 36.0


def _person_scaled(pts, cm: float) -> float:
    """``cm`` centimetres in the recording's units, scaled by the person's shoulder width."""
    width = float(np.nanmedian(np.linalg.norm(pts["LShoulder"] - pts["RShoulder"], axis=1)))
    return cm / SHOULDER_WIDTH_CM * width


def variant(rec, kind: str, rng: np.random.Generator):
    """The PointRecording ``rec`` changed as ``kind`` says; returns (recording, speed factor)."""
    t = rec.time.copy()
    pts = {k: v.copy() for k, v in rec.points.items()}
    conf = {k: c.copy() for k, c in rec.confidence.items()}
    speed = 1.0
    if kind.startswith("speed"):
        speed = float(kind[5:])
        t = t / speed
    elif kind.startswith("rate"):
        grid = np.arange(t[0], t[-1], 1.0 / float(kind[4:]))
        pts = {k: np.column_stack([np.interp(grid, t, v[:, j]) for j in range(3)]) for k, v in pts.items()}
        conf = {k: np.interp(grid, t, c) for k, c in conf.items()}
        t = grid
    elif kind.startswith("noise"):
        sigma = _person_scaled(pts, float(kind[5:]))
        pts = {k: v + rng.normal(0.0, sigma, v.shape) for k, v in pts.items()}
    elif kind.startswith("rest"):
        sigma = _person_scaled(pts, REST_NOISE_CM)
        dt = float(np.median(np.diff(t)))
        k = int(round(float(kind[4:]) / dt))

        def still(pose):  # one pose held for k frames, with sensor noise
            return np.repeat(pose[None, :], k, axis=0) + rng.normal(0.0, sigma, (k, 3))

        pts = {n: np.concatenate([still(v[0]), v, still(v[-1])]) for n, v in pts.items()}
        conf = {n: np.concatenate([np.repeat(c[:1], k), c, np.repeat(c[-1:], k)]) for n, c in conf.items()}
        t = np.concatenate([t[0] - dt * np.arange(k, 0, -1), t, t[-1] + dt * np.arange(1, k + 1)])
    else:
        raise ValueError(f"unknown variant {kind!r}")
    return dataclasses.replace(rec, time=t, points=pts, confidence=conf), speed


def evaluate(shared: Path, methods, kinds, progress=None):
    demos = shared / "demos"
    refs = json.loads((demos / "reference_periods.json").read_text())["recordings"]
    names = [n for n, r in sorted(refs.items()) if trustworthy(r)]
    rows = []
    for i, name in enumerate(names):
        rec = load_points(demos / name)
        rng = np.random.default_rng([i, 7])
        for kind in kinds:
            v, speed = variant(rec, kind, rng)
            expected = refs[name]["period_s"] / speed
            row = dict(recording=name, kind=kind, expected_period=expected, methods={})
            try:
                demo = points_to_demonstration(v)
            except pcpg.PcpgError as exc:
                row["load_error"] = str(exc)
                rows.append(row)
                continue
            for m in methods:
                start = time.perf_counter()
                try:
                    period = float(pcpg.learn(demo, method=m).pattern.period)
                    entry = dict(learned=True, period=period, within=abs(period / expected - 1) <= WITHIN)
                except pcpg.PcpgError as exc:
                    entry = dict(learned=False, within=False, reason=str(exc))
                entry["wall_time"] = time.perf_counter() - start
                row["methods"][m] = entry
            rows.append(row)
        if progress:
            progress(i + 1, len(names), name)
    summary = {"recordings": len(names), "kinds": {}}
    for kind in kinds:
        sel = [r for r in rows if r["kind"] == kind]
        summary["kinds"][kind] = {m: int(sum(r["methods"].get(m, {}).get("within", False) for r in sel))
                                  for m in methods}
    summary["total"] = {m: int(sum(s[m] for s in summary["kinds"].values())) for m in methods}
    return rows, summary


def markdown(summary, methods, kinds) -> str:
    n = summary["recordings"]
    lines = ["| variant | " + " | ".join(f"`{m}`" for m in methods) + " |", "|---|" + "---|" * len(methods)]
    for kind in kinds:
        lines.append(f"| {kind} | " + " | ".join(f"{summary['kinds'][kind][m]}/{n}" for m in methods) + " |")
    lines.append("| all | " + " | ".join(f"{summary['total'][m]}/{n * len(kinds)}" for m in methods) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared")
    ap.add_argument("--methods", default="rsl,fourier")
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    kinds = [k for k in args.kinds.split(",") if k]
    if not (args.shared / "demos" / "reference_periods.json").exists():
        print(f"bench_variants: no {args.shared / 'demos' / 'reference_periods.json'}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    rows, summary = evaluate(args.shared, methods, kinds,
                             progress=lambda i, n, name: print(f"[{i}/{n}] {name}", file=sys.stderr, flush=True))
    args.out.mkdir(parents=True, exist_ok=True)
    result = dict(benchmark="bench_variants", date=time.strftime("%Y-%m-%d"), machine=platform.machine(),
                  python=platform.python_version(), pcpg=pcpg.__version__, wall_time=time.perf_counter() - start,
                  methods=methods, kinds=kinds, summary=summary, rows=rows)
    from pcpg._files import write_text

    write_text(args.out / "bench_variants.json", json.dumps(result, indent=1) + "\n")
    table = markdown(summary, methods, kinds)
    write_text(args.out / "bench_variants.md", table)
    print(table)
    for r in rows:
        for m, e in r["methods"].items():
            if not e["within"]:
                got = f"{e['period']:.3f} s" if e["learned"] else "refused: " + e["reason"].split(": ", 1)[-1][:80]
                print(f"  {m:8s} {r['kind']:9s} {Path(r['recording']).name[:36]:36s} "
                      f"expected {r['expected_period']:.3f} s, {got}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
