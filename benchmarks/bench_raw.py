"""Raw signals learned like recordings: ``pcpg.learn(t, x)`` on generated signals as a recording
gives them, rsl and the Fourier fit side by side, with the segment finding on and off.

Signal classes (seeded; each a fundamental between 0.5 and 1.5 Hz, stratified over the signals of
a class, with harmonics 1-3 of random amplitudes and phases, the clean cycle known):
  rest     30 Hz, 1 % noise, 12 s of rhythm with 1.5 s of rest before and after it (the pose where
           the rhythm starts and ends)
  sparse   15 Hz nominal, each interval jittered by up to +-30 %, 8 % of the frames dropped, 20 %
           noise (of the signal's standard deviation)
  drift    30 Hz, 20 s, the tempo drifting +-8 % (sinusoidally over the take, or linearly from
           -8 % to +8 %); the clean cycle is the shape at the mean tempo
  rest+sparse  the rest class sampled as the sparse class

Measure: the waveform error of the learned pattern's cycle against the clean cycle (one period
of the generated shape at the true or mean fundamental, best circular shift, RMS over its
standard deviation: pcpg.testing.signal_error, i.e. pcpg.metrics.cycle_error with the clean
cycle as reference), and the fundamental's relative error. Target (issue "raw signals learn like
recordings"): rsl's cycle within 0.15 of the clean one.

Diagnostic (``core_ceiling`` rows, sparse classes only): rsl with the core's harmonic ceiling
(``pcpg._core.RslOptions.harmonic_ceiling``, which pcpg.learn leaves at 0, the core's default of
min(12 x fundamental, a quarter of the mean sampling rate)) set to 0.45 of the nominal rate, to
show what the default ceiling costs on sparse sampling. pcpg.learn does not set it.

Writes benchmarks/results/bench_raw.json. Usage: python benchmarks/bench_raw.py [--quick]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import time
from pathlib import Path

import numpy as np

import pcpg
import pcpg.learning
from pcpg.testing import harmonic_signal, signal_error

HERE = Path(__file__).resolve().parent
TARGET = 0.15
CLASSES = ("rest", "sparse", "drift", "rest+sparse")


def _shape(rng, i, n):
    f = 0.5 + (i + float(rng.uniform())) / n  # the i-th of n strata of 0.5-1.5 Hz
    ks = (1, 2, 3)
    return f, ks, rng.uniform(0.3, 1.0, 3), rng.uniform(0, 2 * np.pi, 3)


def _sparse_times(rng, duration, rate=15.0, jitter=0.3, drop=0.08):
    n = int(duration * rate)
    t = (np.arange(n) + rng.uniform(-jitter, jitter, n)) / rate
    return np.sort(t[rng.random(n) > drop])


def generate(cls, seed, i=0, n=1):
    """(time, signal, clean shape as a function of time, its fundamental in rad/s, description): the
    ``i``-th of ``n`` signals of class ``cls``, its fundamental in the i-th of n strata of 0.5-1.5 Hz."""
    rng = np.random.default_rng(seed)
    f, ks, amps, phases = _shape(rng, i, n)
    w = 2 * np.pi * f
    clean = harmonic_signal(w, ks, amps, phases)
    if cls in ("rest", "rest+sparse"):
        rest, rhythm = 1.5, 12.0
        t = np.arange(0.0, 2 * rest + rhythm, 1 / 30.0) if cls == "rest" else _sparse_times(rng, 2 * rest + rhythm)
        x = clean(np.clip(t - rest, 0.0, rhythm))  # still before and after, at the rhythm's first and last pose
        noise = 0.01 if cls == "rest" else 0.2
        x = x + noise * np.std(clean(np.arange(0, rhythm, 0.01))) * rng.normal(size=t.size)
        what = f"{f:.2f} Hz, {rest} s of rest each side of {rhythm} s" + (", sparse" if cls != "rest" else "")
    elif cls == "sparse":
        t = _sparse_times(rng, max(20.0, 15 / f))
        x = clean(t)
        x = x + 0.2 * np.std(x) * rng.normal(size=t.size)
        what = f"{f:.2f} Hz at 15 Hz (mean {(t.size - 1) / (t[-1] - t[0]):.1f} Hz), harmonics up to {3 * f:.2f} Hz"
    elif cls == "drift":
        t = np.arange(0.0, 20.0, 1 / 30.0)
        linear = seed % 2 == 1
        m = 0.08 * (2 * t / t[-1] - 1 if linear else np.sin(2 * np.pi * t / t[-1]))
        inst = w * (1 + m)
        phase = np.concatenate([[0.0], np.cumsum(0.5 * (inst[1:] + inst[:-1]) * np.diff(t))])
        x = sum(a * np.sin(k * phase + p) for k, a, p in zip(ks, amps, phases))
        w = phase[-1] / (t[-1] - t[0])  # the mean tempo
        clean = harmonic_signal(w, ks, amps, phases)
        what = f"{f:.2f} Hz, +-8 % {'linear' if linear else 'sinusoidal'} drift"
    else:
        raise ValueError(cls)
    return t, x, clean, w, what


@contextlib.contextmanager
def core_ceiling(hz):
    """rsl with the core's harmonic ceiling at ``hz`` (diagnostic; pcpg.learn leaves it at the core's default)."""
    original = pcpg.learning._core.learn_rsl

    def learn_rsl(t, x, names, o, callback, provenance):
        o.harmonic_ceiling = 2 * np.pi * hz
        return original(t, x, names, o, callback, provenance)

    pcpg.learning._core.learn_rsl = learn_rsl
    try:
        yield
    finally:
        pcpg.learning._core.learn_rsl = original


def measure(t, x, clean, w, method, trim):
    start = time.perf_counter()
    try:
        r = pcpg.learn(t, x, method=method, options={"trim": trim})
    except pcpg.PcpgError as exc:
        return dict(error=None, failed=str(exc).splitlines()[0][:200], wall_time=time.perf_counter() - start)
    seg = r.options["segment"]
    out = dict(error=float(signal_error(r.pattern, 0, clean, w)),
               fundamental_error=float(abs(r.pattern.fundamental / w - 1)),
               components=int(len(r.pattern.components(0))), wall_time=time.perf_counter() - start,
               trimmed_start_s=seg["trimmed_start_s"], trimmed_end_s=seg["trimmed_end_s"], segment_reason=seg["reason"])
    if method == "rsl":
        out["rounds"] = len(r.rounds)
        out["last_decision"] = r.rounds[-1]["decision"] if r.rounds else ""
    return out


def _median(values):
    vals = [np.inf if v is None else v for v in values]
    m = float(np.median(vals)) if vals else None
    return m if m is not None and np.isfinite(m) else None


def summarise(rows):
    out = {}
    for cls in CLASSES:
        rs = [r for r in rows if r["signal_class"] == cls]
        if not rs:
            continue
        s = dict(signals=len(rs))
        for key in rs[0]["runs"]:
            errs = [r["runs"][key]["error"] for r in rs]
            s[key] = dict(median=_median(errs), max=None if None in errs else float(max(errs)),
                          within_target=int(sum(e is not None and e <= TARGET for e in errs)),
                          failed=int(sum(e is None for e in errs)))
        out[cls] = s
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two signals per class (a smoke run)")
    parser.add_argument("--per-class", type=int, default=8)
    parser.add_argument("--classes", default=",".join(CLASSES), help="comma-separated, of " + ", ".join(CLASSES))
    parser.add_argument("-o", "--output", default=str(HERE / "results" / "bench_raw.json"))
    args = parser.parse_args()
    per_class = 2 if args.quick else args.per_class
    rows = []
    for cls in args.classes.split(","):
        k = CLASSES.index(cls)
        for i in range(per_class):
            seed = 1000 * k + i
            t, x, clean, w, what = generate(cls, seed, i, per_class)
            runs = {}
            for method in ("rsl", "fourier"):
                for trim in (True, False):
                    runs[f"{method}{'' if trim else ' trim=False'}"] = measure(t, x, clean, w, method, trim)
            if "sparse" in cls:
                with core_ceiling(0.45 * 15.0):
                    runs["rsl core_ceiling=6.75Hz"] = measure(t, x, clean, w, "rsl", True)
            mean_rate = (t.size - 1) / (t[-1] - t[0])
            f = w / (2 * np.pi)
            rows.append(dict(signal=f"{cls}#{i}", signal_class=cls, seed=seed, description=what,
                             true_frequency_hz=f, samples=int(t.size), top_harmonic_hz=3 * f,
                             mean_rate_hz=mean_rate, median_rate_hz=float(1 / np.median(np.diff(t))),
                             # the core's default: min(12 x fundamental, a quarter of the mean rate)
                             core_default_ceiling_hz=min(12 * f, mean_rate / 4), runs=runs))
            print(f"{cls}#{i:<2d} {what:60s} " + "  ".join(
                f"{key}: {'failed' if r['error'] is None else format(r['error'], '.3f')}" for key, r in runs.items()))
    summary = summarise(rows)
    for cls, s in summary.items():
        print(cls, json.dumps(s))
    targets = {cls: dict(met=bool(s["rsl"]["max"] is not None and s["rsl"]["max"] <= TARGET),
                         rsl_within=f"{s['rsl']['within_target']}/{s['signals']}", rsl_max=s["rsl"]["max"])
               for cls, s in summary.items()}
    result = dict(benchmark="bench_raw", machine=platform.machine(), quick=args.quick, target=TARGET,
                  pcpg_version=pcpg.__version__, summary=summary, targets=targets, signals=rows)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2, allow_nan=False) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
