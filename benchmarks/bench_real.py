"""Real human recordings: every shared recording, every learning method, against periods measured
without pcpg (../shared/demos/reference_periods.json).

For each recording: learned or refused (and why), the learned period against the reference, the
waveform error (pcpg.metrics.waveform_error, the project's one definition), the segment the loader
kept, and the wall time; then counts per class of recording and the targets:

- rsl learns every recording with a trustworthy reference (acf_peak >= 0.45 and >= 2 periods)
  within 5 % of that period;
- on each, rsl's waveform error is at most 1.1x that of the Fourier fit at rsl's own period;
- every recording without a usable rhythm is refused with a reason that is true (one learned at
  the period its reference measured, though too weakly for the reference to trust it, is counted
  apart: ``learned_unusable_at_reference``);
- rsl's count is at least fourier's and afs's.

A refusal's reason is true when it says "too short" of a recording that holds fewer than two
reference periods, "no periodic component" of one whose reference repeats weakly
(acf_peak < 0.45) or holds fewer than two periods, or "the hands repeat too weakly" of one whose
reference, the same kind of measure of the hands, repeats weakly (acf_peak < 0.45).

Usage: python benchmarks/bench_real.py [--shared ../shared] [--methods rsl,pool,afs,fourier]
Writes benchmarks/results/bench_real.json and bench_real.md (the README table rows).
tests/test_real_recordings.py runs the same evaluation and asserts the counts.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

import pcpg
from pcpg.metrics import waveform_error

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("rsl", "pool", "afs", "fourier")
TRUST_ACF, TRUST_PERIODS, WITHIN = 0.45, 2.0, 0.05


def trustworthy(ref: dict) -> bool:
    return ref["acf_peak"] >= TRUST_ACF and ref["periods_in_clip"] >= TRUST_PERIODS


def reason_is_true(reason: str, ref: dict) -> bool:
    """Whether a refusal's reason agrees with the reference measurement."""
    if "at least two are needed" in reason or "too short" in reason:
        return ref["periods_in_clip"] < TRUST_PERIODS
    if "the hands repeat too weakly" in reason:  # the reference's own measure: the hands' autocorrelation
        return ref["acf_peak"] < TRUST_ACF
    if "no periodic component" in reason:
        return ref["acf_peak"] < TRUST_ACF or ref["periods_in_clip"] < TRUST_PERIODS
    return False


def _error(pattern, demo):
    """The waveform error, or None when the pattern's period is longer than the recording."""
    try:
        return waveform_error(pattern, demo.time, demo.angles)
    except pcpg.PcpgError:
        return None


def _learn(demo, method, **options):
    start = time.perf_counter()
    try:
        result = pcpg.learn(demo, method=method, options=options)
    except pcpg.PcpgError as exc:
        return None, str(exc), time.perf_counter() - start
    return result, None, time.perf_counter() - start


def evaluate_recording(path: Path, ref: dict, methods=METHODS) -> dict:
    demo = pcpg.load_demonstration(path)
    row = dict(recording=path.name, kind=path.parent.name, reference_period=ref["period_s"],
               reference_acf=ref["acf_peak"], reference_periods=ref["periods_in_clip"],
               trustworthy=trustworthy(ref), duration=float(demo.duration),
               segment=[float(v) for v in demo.cleaning["segment"]],
               recorded=float(ref["duration_s"]), methods={})
    for method in methods:
        result, reason, wall = _learn(demo, method)
        entry = dict(wall_time=wall)
        if result is None:
            entry.update(learned=False, reason=reason, reason_true=reason_is_true(reason, ref))
        else:
            period = float(result.pattern.period)
            entry.update(learned=True, period=period, period_error=abs(period / ref["period_s"] - 1),
                         within=abs(period / ref["period_s"] - 1) <= WITHIN,
                         waveform_error=_error(result.pattern, demo))
            if method == "rsl":
                fit, why, _ = _learn(demo, "fourier", period=period)
                entry["fourier_at_rsl_period"] = _error(fit.pattern, demo) if fit is not None else None
        row["methods"][method] = entry
    return row


def summarise(rows, methods=METHODS) -> dict:
    learn = [r for r in rows if r["trustworthy"]]
    refuse = [r for r in rows if not r["trustworthy"]]
    out = dict(trustworthy=len(learn), unusable=len(refuse), methods={})
    for m in methods:
        e = [r["methods"][m] for r in learn if m in r["methods"]]
        f = [r["methods"][m] for r in refuse if m in r["methods"]]
        ratio = [x["waveform_error"] / x["fourier_at_rsl_period"] for x in e
                 if x.get("within") and x.get("waveform_error") is not None and x.get("fourier_at_rsl_period")]
        out["methods"][m] = dict(
            learned_within=int(sum(bool(x.get("within")) for x in e)),
            refused_of_trustworthy=int(sum(not x["learned"] for x in e)),
            refused_truly=int(sum((not x["learned"]) and x["reason_true"] for x in f)),
            learned_unusable=int(sum(x["learned"] for x in f)),
            # of those, learned at the period the reference measured, too weakly for it to trust
            learned_unusable_at_reference=int(sum(bool(x.get("within")) for x in f)),
            median_period_error=float(np.median([x["period_error"] for x in e if x["learned"]])) if any(
                x["learned"] for x in e) else None,
            median_waveform_error=float(np.median([x["waveform_error"] for x in e if x.get("within")])) if any(
                x.get("within") for x in e) else None,
            worst_ratio_to_fourier=float(max(ratio)) if ratio else None,
            within_1_1x_fourier=int(sum(q <= 1.1 for q in ratio)) if m == "rsl" else None,
            median_wall_time=float(np.median([x["wall_time"] for x in e + f])),
        )
    rs = out["methods"].get("rsl")
    if rs:
        out["targets"] = {
            "rsl learns every trustworthy recording within 5 %": rs["learned_within"] == len(learn),
            "rsl waveform error <= 1.1x fourier at rsl's period on each": rs["within_1_1x_fourier"] == rs["learned_within"],
            "every unusable recording refused with a true reason": rs["refused_truly"] == len(refuse),
            "rsl count >= fourier's and afs's": all(rs["learned_within"] >= out["methods"][m]["learned_within"]
                                                  for m in ("fourier", "afs") if m in out["methods"]),
        }
    return out


def evaluate(shared: Path, methods=METHODS, progress=None):
    demos = shared / "demos"
    refs = json.loads((demos / "reference_periods.json").read_text())["recordings"]
    rows = []
    for i, (name, ref) in enumerate(sorted(refs.items())):
        rows.append(evaluate_recording(demos / name, ref, methods))
        if progress:
            progress(i + 1, len(refs), name)
    return rows, summarise(rows, methods)


def markdown(rows, summary, methods=METHODS) -> str:
    lines = ["| method | trustworthy recordings learned within 5 % | unusable ones refused with a true reason | "
             "median period error | median waveform error | median wall time |", "|---|---|---|---|---|---|"]
    for m in methods:
        s = summary["methods"][m]
        pe = "–" if s["median_period_error"] is None else f"{100 * s['median_period_error']:.1f} %"
        we = "–" if s["median_waveform_error"] is None else f"{s['median_waveform_error']:.3f}"
        lines.append(f"| `{m}` | {s['learned_within']}/{summary['trustworthy']} | "
                     f"{s['refused_truly']}/{summary['unusable']} | {pe} | {we} | {s['median_wall_time']:.2f} s |")
    lines += ["", "| recording | reference (s) | " + " | ".join(methods) + " |", "|---|---|" + "---|" * len(methods)]
    for r in rows:
        cells = []
        for m in methods:
            e = r["methods"][m]
            if e["learned"]:
                we = "–" if e["waveform_error"] is None else f"{e['waveform_error']:.2f}"
                cells.append(f"{e['period']:.3f} s{'' if e['within'] else ' ✗'} ({we})")
            else:
                cells.append("refused" + ("" if e["reason_true"] else " ✗"))
        mark = "" if r["trustworthy"] else " (no usable rhythm)"
        lines.append(f"| {r['recording']}{mark} | {r['reference_period']:.3f} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args(argv)
    methods = tuple(m for m in args.methods.split(",") if m)
    start = time.perf_counter()
    rows, summary = evaluate(args.shared, methods,
                             progress=lambda i, n, name: print(f"[{i}/{n}] {name}", file=sys.stderr, flush=True))
    result = dict(benchmark="bench_real", date=time.strftime("%Y-%m-%d"), machine=platform.machine(),
                  python=platform.python_version(), pcpg=pcpg.__version__,
                  wall_time=time.perf_counter() - start, summary=summary, recordings=rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_real.json").write_text(json.dumps(result, indent=1) + "\n")
    (args.out / "bench_real.md").write_text(markdown(rows, summary, methods))
    print(markdown(rows, summary, methods))
    for target, met in summary.get("targets", {}).items():
        print(f"{'met    ' if met else 'NOT met'}  {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
