"""Quality and speed of repeated suggestion learning (issue: RSL and multi-joint patterns).

On a seeded suite of generated signals (missing fundamentals, many harmonics, noise, drift) and
on the recordings in ../shared/demos (skipped when absent), for each signal: fundamental error,
playback error, oscillators used, rounds, simulated and wall time, side by side with
- a fixed pool of the same final size for the same total simulated time (RSL off), and
- an offline least-squares Fourier fit given the true period (generated signals only), with as
  many harmonics as RSL used: the best a fit of that size can do.
Playback error is the waveform error of docs/design.md ("Measuring how well a pattern was
learned"): one learned cycle against one period of the clean reference (generated) or the
recording's last periods (recordings), best circular shift, RMS over the reference's standard
deviation.

Also times 10-channel demonstrations: a generated 30 s one (ten joints sharing a 1.2 Hz rhythm at
30 Hz, the Kinect's rate, with 2 % noise) and the built-in 21.4 s drumming recording's ten joints.
Evaluates the issue's targets (the "targets" entry): the fundamental never missed; playback error
within 1.5x of the Fourier fit (per class; where the fit is exact, 1e-12 on noise-free signals, no
ratio applies and the absolute errors are reported); RSL better than the pool on every class; the
30 s, 10-channel demonstration under 2 s.
Writes benchmarks/results/bench_learning.json. Usage: python benchmarks/bench_learning.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

import pcpg
from pcpg.metrics import waveform_error
from pcpg.testing import harmonic_signal
from pcpg.testing import signal_error

HERE = Path(__file__).resolve().parent

DEMOS = HERE.parents[1] / "shared" / "demos"


def suite(rng, per_class):
    """(name, class, time, signal, clean function or None, true w)"""
    out = []
    for i in range(per_class):
        for cls in ("missing-2-3", "missing-3-4-5", "harmonics-6", "noise-5pct", "drift-10pct"):
            f = rng.uniform(0.3, 3.0)
            w = 2 * np.pi * f
            ks = {"missing-2-3": (2, 3), "missing-3-4-5": (3, 4, 5)}.get(cls, tuple(range(1, 7)))
            if cls in ("noise-5pct", "drift-10pct"):
                ks = tuple(range(1, int(rng.integers(2, 5)) + 1))
            amps, phases = rng.uniform(0.3, 1.0, len(ks)), rng.uniform(0, 2 * np.pi, len(ks))
            clean = harmonic_signal(w, ks, amps, phases)
            rate = max(30.0, 8 * max(ks) * f)
            t = np.arange(0.0, max(20.0, 15 / f), 1 / rate)
            if cls == "drift-10pct":
                inst = w * (1 + 0.1 * np.sin(2 * np.pi * t / t[-1]))
                phase = np.concatenate([[0.0], np.cumsum(0.5 * (inst[1:] + inst[:-1]) * np.diff(t))])
                x = sum(a * np.sin(k * phase + p) for k, a, p in zip(ks, amps, phases))
                w = phase[-1] / t[-1]
                clean = harmonic_signal(w, ks, amps, phases)
            else:
                x = clean(t)
            if cls == "noise-5pct":
                x = x + 0.05 * np.std(x) * rng.normal(size=t.size)
            out.append((f"{cls}#{i}", cls, t, x, clean, w))
    return out


def fourier_fit(t, x, w, harmonics):
    """The project's least-squares Fourier fit (method "fourier"), given the true period."""
    return pcpg.learn(t, x, method="fourier", options=dict(period=2 * np.pi / w, harmonics=harmonics)).pattern


def count_oscillators(result):
    last = result.rounds[-1] if result.rounds else None
    return int(sum(last["oscillators"])) if last else int(result.options.get("oscillators", 0))


def run_signal(name, cls, t, x, clean, w):
    start = time.perf_counter()
    try:
        rsl = pcpg.learn(t, x)
    except pcpg.PcpgError as exc:  # counted as missed, with the reason
        wall = time.perf_counter() - start
        pool = pcpg.learn(t, x, method="pool", options=dict(oscillators=8, learn_time=300.0))
        return dict(signal=name, signal_class=cls, true_frequency_hz=w / (2 * np.pi),
                    rsl=dict(fundamental_error=None, playback_error=None, error=str(exc),
                             oscillators=0, rounds=0, simulated_time=0.0, wall_time=wall),
                    pool=dict(fundamental_error=abs(pool.pattern.fundamental / w - 1),
                              playback_error=float(signal_error(pool.pattern, 0, clean, w)),
                              oscillators=8, simulated_time=300.0, wall_time=0.0),
                    fourier_true_period=dict(playback_error=float(signal_error(
                        fourier_fit(t, x, w, 6), 0, clean, w)), harmonics=6))
    wall = time.perf_counter() - start
    sim = sum(r["simulated_time"] for r in rsl.rounds)
    size = max(1, count_oscillators(rsl))
    start = time.perf_counter()
    pool = pcpg.learn(t, x, method="pool", options=dict(oscillators=size, learn_time=sim))
    pool_wall = time.perf_counter() - start
    harmonics = max(1, rsl.pattern.max_harmonic)
    row = dict(signal=name, signal_class=cls, true_frequency_hz=w / (2 * np.pi),
               rsl=dict(fundamental_error=abs(rsl.pattern.fundamental / w - 1),
                        playback_error=float(signal_error(rsl.pattern, 0, clean, w)),
                        oscillators=size, rounds=len(rsl.rounds), simulated_time=sim, wall_time=wall),
               pool=dict(fundamental_error=abs(pool.pattern.fundamental / w - 1),
                         playback_error=float(signal_error(pool.pattern, 0, clean, w)),
                         oscillators=size, simulated_time=sim, wall_time=pool_wall))
    fit = fourier_fit(t, x, w, harmonics)
    row["fourier_true_period"] = dict(playback_error=float(signal_error(fit, 0, clean, w)), harmonics=harmonics)
    return row


def run_recordings(quick):
    rows = []
    if not DEMOS.is_dir():
        return rows, f"skipped: {DEMOS} is absent"
    files = sorted(p for p in DEMOS.rglob("*") if p.suffix in (".bvh", ".txt"))
    if quick:
        files = files[::6]
    for path in files:
        row = dict(recording=path.name)
        try:
            demo = pcpg.load_demonstration(path)
            moving = np.ptp(demo.angles, axis=0) > np.radians(2)
            names = [n for n, m in zip(demo.joint_names, moving) if m]
            angles = demo.angles[:, moving]
            start = time.perf_counter()
            # the loader trimmed the recording: its angles are learned whole, not trimmed twice
            result = pcpg.learn(demo.time, angles, names, options={"trim": False})
            row.update(status="ok", wall_time=time.perf_counter() - start, channels=len(names),
                       fundamental_hz=result.pattern.frequency_hz, rounds=len(result.rounds),
                       oscillators=count_oscillators(result),
                       playback_error=float(waveform_error(result.pattern, demo.time, angles)))
        except pcpg.PcpgError as exc:
            row.update(status="error", reason=str(exc))
        rows.append(row)
    return rows, "ok"


def _timed_learning(t, x, names, repeats, trim=True):
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        result = pcpg.learn(t, x, names, options={"trim": trim})
        best = min(best, time.perf_counter() - start)
    return dict(channels=x.shape[1], duration=float(t[-1] - t[0]), best_wall_time=best,
                rounds=len(result.rounds), fundamental_hz=result.pattern.frequency_hz)


def ten_channel_timing(repeats):
    demo = pcpg.default_demonstration()
    t, x = demo.time, demo.angles
    keep = t <= t[0] + 30.0
    return _timed_learning(t[keep], x[keep], list(demo.joint_names), repeats, trim=False)  # trimmed by the loader


def ten_channel_generated_timing(repeats, seed=7):
    """Ten joints for 30 s at 30 Hz sharing a 1.2 Hz rhythm (1-3 harmonics each, 2 % noise)."""
    rng = np.random.default_rng(seed)
    w = 2 * np.pi * 1.2
    t = np.arange(0.0, 30.0, 1 / 30)
    x = np.empty((t.size, 10))
    for c in range(10):
        ks = tuple(range(1, int(rng.integers(1, 4)) + 1))
        sig = harmonic_signal(w, ks, rng.uniform(0.1, 0.6, len(ks)), rng.uniform(0, 2 * np.pi, len(ks)),
                              offset=rng.uniform(-0.5, 0.5))(t)
        x[:, c] = sig + 0.02 * np.std(sig) * rng.normal(size=t.size)
    row = _timed_learning(t, x, [f"joint{c}" for c in range(10)], repeats)
    row["true_frequency_hz"] = 1.2
    return row


def _finite_or_none(value):
    return float(value) if np.isfinite(value) else None


def summarise(rows):
    classes = sorted({r["signal_class"] for r in rows})
    table = {}
    for cls in classes:
        rs = [r for r in rows if r["signal_class"] == cls]
        table[cls] = dict(
            signals=len(rs),
            rsl_missed=int(sum(r["rsl"]["fundamental_error"] is None or r["rsl"]["fundamental_error"] > 0.005
                               for r in rs)),
            rsl_failed=int(sum(r["rsl"]["fundamental_error"] is None for r in rs)),
            pool_missed=int(sum(r["pool"]["fundamental_error"] > 0.005 for r in rs)),
            # a failed signal counts as an infinite error; None when half or more failed
            rsl_playback_median=_finite_or_none(np.median([np.inf if r["rsl"]["playback_error"] is None
                                                          else r["rsl"]["playback_error"] for r in rs])),
            pool_playback_median=float(np.median([r["pool"]["playback_error"] for r in rs])),
            fourier_playback_median=float(np.median([r["fourier_true_period"]["playback_error"] for r in rs])),
            rsl_wall_median=float(np.median([r["rsl"]["wall_time"] for r in rs])),
        )
    return table


def markdown_rows(summary):
    """The README's table rows (tests/test_cli_readme.py checks them against the JSON)."""
    rows = []
    for cls, s in summary.items():
        rsl = "failed" if s["rsl_playback_median"] is None else f"{s['rsl_playback_median']:.2g}"
        rows.append(f"| {cls} | {s['rsl_missed']}/{s['signals']} | {s['pool_missed']}/{s['signals']} | {rsl} | "
                    f"{s['pool_playback_median']:.2g} | {s['fourier_playback_median']:.2g} | "
                    f"{s['rsl_wall_median']:.2f} s |")
    return rows


def evaluate_targets(rows, summary, generated, exact=1e-9):
    """The issue's four targets, each with what was measured and whether it was met."""
    within = {}
    for cls in summary:
        rs = [r for r in rows if r["signal_class"] == cls]
        fits = [r["fourier_true_period"]["playback_error"] for r in rs]
        rsl = [np.inf if r["rsl"]["playback_error"] is None else r["rsl"]["playback_error"] for r in rs]
        if max(fits) < exact:
            within[cls] = dict(met=None, fourier_exact=True, rsl_median=_finite_or_none(np.median(rsl)),
                               rsl_max=_finite_or_none(np.max(rsl)),
                               note="the fit given the true period is exact on a noise-free signal: no ratio applies")
        else:
            ratios = [e / f for e, f in zip(rsl, fits)]
            within[cls] = dict(met=bool(np.median(ratios) <= 1.5), ratio_median=_finite_or_none(np.median(ratios)),
                               ratio_max=_finite_or_none(np.max(ratios)))
    missed = sum(s["rsl_missed"] for s in summary.values())
    better = {cls: bool(s["rsl_playback_median"] is not None and s["rsl_playback_median"] < s["pool_playback_median"])
              for cls, s in summary.items()}
    return dict(
        fundamental_never_missed=dict(met=missed == 0, missed=missed, signals=len(rows)),
        playback_within_1_5x_of_fourier=within,
        rsl_better_than_pool_every_class=dict(met=all(better.values()), per_class=better),
        ten_channel_30s_under_2s=dict(met=bool(generated["best_wall_time"] < 2.0),
                                      wall_time=generated["best_wall_time"]),
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smaller suite (a smoke run)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-o", "--output", default=str(HERE / "results" / "bench_learning.json"))
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    rows = []
    for name, cls, t, x, clean, w in suite(rng, 1 if args.quick else 4):
        row = run_signal(name, cls, t, x, clean, w)
        rows.append(row)
        if "error" in row["rsl"]:
            print(f"{name:18s} f={row['true_frequency_hz']:.2f} Hz  RSL failed: {row['rsl']['error']}")
            continue
        print(f"{name:18s} f={row['true_frequency_hz']:.2f} Hz  RSL: df={100 * row['rsl']['fundamental_error']:.3f}% "
              f"e={row['rsl']['playback_error']:.3f} ({row['rsl']['oscillators']} osc, {row['rsl']['rounds']} rounds, "
              f"{row['rsl']['wall_time']:.2f} s)  pool: df={100 * row['pool']['fundamental_error']:.2f}% "
              f"e={row['pool']['playback_error']:.3f}  fit: e={row['fourier_true_period']['playback_error']:.3f}")
    recordings, rec_status = run_recordings(args.quick)
    for r in recordings:
        print(r)
    timing = ten_channel_timing(1 if args.quick else 3)
    print(f"10 channels, {timing['duration']:.1f} s: {timing['best_wall_time']:.2f} s wall")
    generated = ten_channel_generated_timing(1 if args.quick else 3)
    print(f"10 generated channels, {generated['duration']:.1f} s: {generated['best_wall_time']:.2f} s wall "
          f"({generated['fundamental_hz']:.4f} Hz)")
    summary = summarise(rows)
    for cls, s in summary.items():
        print(cls, s)
    result = dict(benchmark="bench_learning", machine=platform.machine(), seed=args.seed, quick=args.quick,
                  summary=summary, signals=rows, recordings=recordings, recordings_status=rec_status,
                  ten_channel=timing, ten_channel_generated=generated,
                  targets=evaluate_targets(rows, summary, generated))
    for name, target in result["targets"].items():
        print(name, target)
    print("\n".join(markdown_rows(summary)))
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2, allow_nan=False) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
