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
- rsl's count is at least fourier's and afs's;
- cycle by cycle (pcpg.metrics.cycle_fidelity, each of the person's cycles time-normalised and
  compared with the pattern's, against the person's own cycle-to-cycle variation), on every
  trustworthy recording of 3 cycles or more: rsl's error within 1.5x the person's variation
  (ratio <= MAX_FIDELITY_RATIO), every joint that carries the rhythm moved within 0.75-1.33 of the
  person's amplitude (none lost or overshooting), and rsl's median cycle error no worse than the
  Fourier fit's (the ``fourier`` method) over the same recordings.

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
from pcpg.metrics import LOST_RATIO, MAX_FIDELITY_RATIO, OVERSHOOT_RATIO, RATIO_CYCLES, cycle_fidelity, waveform_error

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


def _cycle(pattern, demo):
    """The cycle-by-cycle measure of a pattern against the joints of the recording it drives, as
    JSON-ready figures (joints by name); None when the recording holds less than one period."""
    names = list(demo.joint_names)
    try:
        idx = [names.index(n) for n in pattern.channel_names]
        f = cycle_fidelity(pattern, demo.time, demo.angles[:, idx])
    except (ValueError, pcpg.PcpgError):
        return None

    def num(v):
        return None if not np.isfinite(v) else float(v)

    return dict(error=float(f.error), variation=num(f.variation), ratio=num(f.ratio), cycles=int(f.cycles),
                period=float(f.period), drift=float(f.drift), carriers=f.names(f.carriers), lost=f.names(f.lost),
                overshoot=f.names(f.overshoot), invented=f.names(f.invented), faithful=bool(f.faithful),
                amplitude_ratio={f.channel_names[c]: num(f.amplitude_ratio[c]) for c in f.carriers})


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
                         waveform_error=_error(result.pattern, demo), cycle=_cycle(result.pattern, demo))
            if method == "rsl":
                fit, why, _ = _learn(demo, "fourier", period=period)
                entry["fourier_at_rsl_period"] = _error(fit.pattern, demo) if fit is not None else None
                entry["fourier_at_rsl_period_cycle"] = _cycle(fit.pattern, demo) if fit is not None else None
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
            cycle=_cycle_summary(e),
        )
    rs = out["methods"].get("rsl")
    if rs and "fourier" in out["methods"]:
        # rsl against the fit on the recordings both learned within 5 % with RATIO_CYCLES cycles
        both = [(r["methods"]["rsl"]["cycle"]["error"], r["methods"]["fourier"]["cycle"]["error"]) for r in learn
                if _judged(r["methods"]["rsl"]) and _judged(r["methods"]["fourier"])]
        rs["cycle"]["against_fourier"] = dict(
            recordings=len(both), rsl_median_error=float(np.median([a for a, _ in both])) if both else None,
            fourier_median_error=float(np.median([b for _, b in both])) if both else None)
        # and against the fit at rsl's own period, on the recordings rsl was judged on
        at = [(r["methods"]["rsl"]["cycle"]["error"], r["methods"]["rsl"]["fourier_at_rsl_period_cycle"]["error"])
              for r in learn if _judged(r["methods"]["rsl"]) and r["methods"]["rsl"].get("fourier_at_rsl_period_cycle")]
        rs["cycle"]["against_fourier_at_rsl_period"] = dict(
            recordings=len(at), rsl_median_error=float(np.median([a for a, _ in at])) if at else None,
            fourier_median_error=float(np.median([b for _, b in at])) if at else None,
            rsl_better=int(sum(a <= b for a, b in at)))
    if rs:
        out["targets"] = {
            "rsl learns every trustworthy recording within 5 %": rs["learned_within"] == len(learn),
            "rsl waveform error <= 1.1x fourier at rsl's period on each": rs["within_1_1x_fourier"] == rs["learned_within"],
            "every unusable recording refused with a true reason": rs["refused_truly"] == len(refuse),
            "rsl count >= fourier's and afs's": all(rs["learned_within"] >= out["methods"][m]["learned_within"]
                                                  for m in ("fourier", "afs") if m in out["methods"]),
            f"rsl cycle error <= {MAX_FIDELITY_RATIO}x the person's variation on every trustworthy recording of "
            f"{RATIO_CYCLES}+ cycles": rs["cycle"]["within_ratio"] == rs["cycle"]["judged"] > 0,
            f"every carrier within {LOST_RATIO}-{OVERSHOOT_RATIO} of the person's amplitude on those (rsl)":
                rs["cycle"]["amplitude_kept"] == rs["cycle"]["judged"] > 0,
        }
        vs = rs["cycle"].get("against_fourier")
        if vs is not None:
            out["targets"]["rsl median cycle error <= the fit's"] = bool(
                vs["recordings"] and vs["rsl_median_error"] <= vs["fourier_median_error"])
    return out


def _judged(entry) -> bool:
    """Learned within 5 %, with a cycle measure of RATIO_CYCLES cycles or more."""
    c = entry.get("cycle")
    return bool(entry.get("within")) and c is not None and c["cycles"] >= RATIO_CYCLES


def _cycle_summary(entries) -> dict:
    """The cycle measure over one method's trustworthy recordings: of those learned within 5 %,
    the ones with RATIO_CYCLES cycles or more are judged."""
    judged = [x["cycle"] for x in entries if _judged(x)]
    within = [x for x in entries if x.get("within")]
    measured = [x["cycle"] for x in within if x.get("cycle") is not None]
    return dict(
        judged=len(judged),
        # every recording learned within 5 % that holds a whole cycle, however few
        measured=len(measured),
        amplitude_kept_measured=int(sum(not c["lost"] and not c["overshoot"] for c in measured)),
        fewer_cycles=int(sum(x.get("cycle") is not None and x["cycle"]["cycles"] < RATIO_CYCLES for x in within)),
        not_measured=int(sum(x.get("cycle") is None for x in within)),
        within_ratio=int(sum(c["ratio"] is not None and c["ratio"] <= MAX_FIDELITY_RATIO for c in judged)),
        amplitude_kept=int(sum(not c["lost"] and not c["overshoot"] for c in judged)),
        with_lost=int(sum(bool(c["lost"]) for c in judged)),
        with_overshoot=int(sum(bool(c["overshoot"]) for c in judged)),
        with_invented=int(sum(bool(c["invented"]) for c in judged)),
        faithful=int(sum(c["faithful"] for c in judged)),
        median_error=float(np.median([c["error"] for c in judged])) if judged else None,
        median_variation=float(np.median([c["variation"] for c in judged])) if judged else None,
        median_ratio=float(np.median([c["ratio"] for c in judged])) if judged else None,
        worst_ratio=float(max(c["ratio"] for c in judged)) if judged else None,
    )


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
             "median period error | median cycle error (x the person's variation) | faithful, of those of "
             f"{RATIO_CYCLES}+ cycles | median wall time |", "|---|---|---|---|---|---|---|"]
    for m in methods:
        s = summary["methods"][m]
        pe = "–" if s["median_period_error"] is None else f"{100 * s['median_period_error']:.1f} %"
        c = s["cycle"]
        ce = "–" if c["median_error"] is None else f"{c['median_error']:.3f} (x{c['median_ratio']:.2f})"
        lines.append(f"| `{m}` | {s['learned_within']}/{summary['trustworthy']} | "
                     f"{s['refused_truly']}/{summary['unusable']} | {pe} | {ce} | {c['faithful']}/{c['judged']} | "
                     f"{s['median_wall_time']:.2f} s |")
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
    lines += ["", f"Cycle by cycle (pcpg.metrics.cycle_fidelity) on the trustworthy recordings learned within 5 % "
                  f"with {RATIO_CYCLES}+ cycles: error / the person's variation = ratio (faithful: ratio <= "
                  f"{MAX_FIDELITY_RATIO}, no joint lost, overshooting or invented).", "",
              "| method | judged | ratio <= " + f"{MAX_FIDELITY_RATIO}" + " | carriers' amplitude kept | with lost | "
              "with overshoot | with invented | faithful | median error | median variation | median ratio | worst ratio |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in methods:
        c = summary["methods"][m]["cycle"]
        med = ["–" if c[k] is None else f"{c[k]:.3f}" for k in ("median_error", "median_variation", "median_ratio")]
        worst = "–" if c["worst_ratio"] is None else f"{c['worst_ratio']:.2f}"
        lines.append(f"| `{m}` | {c['judged']} | {c['within_ratio']} | {c['amplitude_kept']} | {c['with_lost']} | "
                     f"{c['with_overshoot']} | {c['with_invented']} | {c['faithful']} | " + " | ".join(med) +
                     f" | {worst} |")
    vs = summary["methods"].get("rsl", {}).get("cycle", {}).get("against_fourier")
    if vs and vs["recordings"]:
        lines += ["", f"On the {vs['recordings']} recordings both rsl and the Fourier fit were judged on: median cycle "
                      f"error rsl {vs['rsl_median_error']:.3f}, the fit {vs['fourier_median_error']:.3f}."]
    at = summary["methods"].get("rsl", {}).get("cycle", {}).get("against_fourier_at_rsl_period")
    if at and at["recordings"]:
        lines += ["", f"Against the fit at rsl's own period, on the {at['recordings']} recordings rsl was judged on: "
                      f"median cycle error rsl {at['rsl_median_error']:.3f}, the fit {at['fourier_median_error']:.3f}; "
                      f"rsl no worse on {at['rsl_better']}."]
    lines += ["", "| recording | cycles | person's variation (rsl's alignment) | " + " | ".join(f"{m} error (ratio)" for m in methods) +
              " | rsl lost / overshoot / invented |", "|---|---|---|" + "---|" * len(methods) + "---|"]
    for r in rows:
        if not r["trustworthy"]:
            continue
        rc = r["methods"].get("rsl", {}).get("cycle") or next(
            (e["cycle"] for e in r["methods"].values() if e.get("cycle")), None)
        if rc is None:
            continue
        var = "–" if rc["variation"] is None else f"{rc['variation']:.3f}"
        cells = []
        for m in methods:
            c = r["methods"][m].get("cycle")
            if c is None:
                cells.append("–")
            else:
                ratio = "–" if c["ratio"] is None else f"{c['ratio']:.2f}"
                cells.append(f"{c['error']:.3f} ({ratio}){'' if c['faithful'] else ' ✗'}")
        flags = "–"
        if r["methods"].get("rsl", {}).get("cycle"):
            c = r["methods"]["rsl"]["cycle"]
            flags = " / ".join(", ".join(c[k]) or "–" for k in ("lost", "overshoot", "invented"))
        lines.append(f"| {r['recording']} | {rc['cycles']} | {var} | " + " | ".join(cells) + f" | {flags} |")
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
