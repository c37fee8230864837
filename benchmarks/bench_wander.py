"""Long, slow takes whose tempo wanders: what a person lifting both arms ten times in 45 s gives.

Generated two-joint recordings at 30 Hz, 45 s long, of a rhythm at 0.22 or 0.5 Hz with three
harmonics (1, 0.3, 0.15) on one joint and one on the other, whose phase wanders by
+-A sin(2 pi f_w t) (A 0, 0.15, 0.4 rad; f_w 0.03 and 0.1 Hz: the rates at which a person's
tempo drifts over a take), with and without 2 % noise. For each: rsl's learned period, or its
refusal, and its waveform error (pcpg.metrics.waveform_error) against the recording and against
the true cycle (the shape without the wander), side by side with the offline Fourier fit at
rsl's period, measured in the same run.

The fold the waveform error takes is smeared by the wander (harmonic k by about J0(k A)): the
fit reproduces that smeared mean, while a pattern learned from a tempo-corrected copy (once the
phase strays more than 0.25 rad from a steady beat and the copy repeats clearly better) has the
true cycle, which the error against the recording then charges with the smear.

Usage: python benchmarks/bench_wander.py
Writes benchmarks/results/bench_wander.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

import pcpg
from pcpg.metrics import cycle_error, waveform_error

HERE = Path(__file__).resolve().parent
RATE, DURATION, BINS = 30.0, 45.0, 128


def shape(phase):
    return np.column_stack([np.sin(phase) + 0.3 * np.sin(2 * phase + 1.0) + 0.15 * np.sin(3 * phase + 2.0),
                            0.5 * np.cos(phase)])


def case(hz, amplitude, rate_hz, noise, seed=0):
    t = np.arange(0.0, DURATION, 1.0 / RATE)
    x = shape(2 * np.pi * hz * t + amplitude * np.sin(2 * np.pi * rate_hz * t))
    if noise:
        x = x + noise * x.std(axis=0) * np.random.default_rng(seed).normal(size=x.shape)
    return t, x


def run(hz, amplitude, rate_hz, noise):
    t, x = case(hz, amplitude, rate_hz, noise)
    true_cycle = shape(2 * np.pi * (np.arange(BINS) + 0.5) / BINS)
    row = dict(hz=hz, wander_rad=amplitude, wander_hz=rate_hz, noise=noise)
    t0 = time.perf_counter()
    try:
        r = pcpg.learn(t, x)
    except pcpg.PcpgError as exc:
        row.update(learned=False, reason=str(exc), wall_time=time.perf_counter() - t0)
        return row
    row["wall_time"] = time.perf_counter() - t0
    fit = pcpg.learn(t, x, method="fourier", options=dict(period=r.pattern.period))
    row.update(
        learned=True, period=r.pattern.period, period_error=r.pattern.frequency_hz / hz - 1,
        tempo_warped=any(rd["tempo_warped"] for rd in r.rounds),
        final_round_kept=bool(r.rounds[-1]["frequency_held"] and r.rounds[-1]["best"]),
        rsl_vs_recording=waveform_error(r.pattern, t, x), fit_vs_recording=waveform_error(fit.pattern, t, x),
        rsl_vs_true_cycle=cycle_error(r.pattern, true_cycle), fit_vs_true_cycle=cycle_error(fit.pattern, true_cycle))
    row["ratio_to_fit"] = row["rsl_vs_recording"] / row["fit_vs_recording"]
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=HERE / "results")
    args = ap.parse_args()
    rows = []
    for hz in (0.22, 0.5):
        for amplitude, rate_hz in ((0.0, 0.0), (0.15, 0.1), (0.15, 0.03), (0.4, 0.1), (0.4, 0.03)):
            for noise in (0.0, 0.02):
                row = run(hz, amplitude, rate_hz, noise)
                rows.append(row)
                what = (f"{row['period']:.3f} s ({100 * row['period_error']:+.1f} %), vs recording rsl "
                        f"{row['rsl_vs_recording']:.4f} fit {row['fit_vs_recording']:.4f}, vs true cycle rsl "
                        f"{row['rsl_vs_true_cycle']:.4f} fit {row['fit_vs_true_cycle']:.4f}"
                        f"{', warped' if row['tempo_warped'] else ''}") if row["learned"] else row["reason"]
                print(f"{hz:.2f} Hz wander {amplitude:.2f} rad at {rate_hz:.2f} Hz noise {noise:.2f}: {what}",
                      flush=True)
    learned = [r for r in rows if r["learned"]]
    summary = dict(
        cases=len(rows), learned=len(learned),
        within_1pct=sum(abs(r["period_error"]) < 0.01 for r in learned),
        within_1_1x_fit=sum(r["ratio_to_fit"] <= 1.1 for r in learned),
        median_ratio_to_fit=float(np.median([r["ratio_to_fit"] for r in learned])) if learned else None,
        rsl_nearer_true_cycle=sum(r["rsl_vs_true_cycle"] <= r["fit_vs_true_cycle"] for r in learned))
    print(summary)
    args.out.mkdir(parents=True, exist_ok=True)
    out = dict(benchmark="bench_wander", date=time.strftime("%Y-%m-%d"), machine=platform.machine(),
               python=platform.python_version(), pcpg=pcpg.__version__, summary=summary, rows=rows)
    (args.out / "bench_wander.json").write_text(json.dumps(out, indent=1))
    print(f"wrote {args.out / 'bench_wander.json'}")


if __name__ == "__main__":
    main()
