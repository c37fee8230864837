"""Cost of learning against the length of the recording (issue: long recordings).

Generated 10-joint recordings at 30 Hz (a 1.1 Hz rhythm with two harmonics and 5 % noise) of
10 s to 1000 s; for each: the wall time of the period estimate (pcpg.metrics.estimate_period),
of rsl, and, as the baseline measured in the same run, of the offline Fourier fit. Repeated
three times; the best and worst are reported (the machine is shared).

Also the loader on a long depth-camera file: a generated MSR Action3D skeleton text of 100,000
frames (about 75 MB), its wall time and the peak of Python's heap while loading (tracemalloc),
against the file's size.

Usage: python benchmarks/bench_long.py [--lengths 10,30,100,300,1000] [--loader-frames 100000]
Writes benchmarks/results/bench_long.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

import pcpg
from pcpg.metrics import estimate_period

HERE = Path(__file__).resolve().parent


def recording(duration: float, rate: float = 30.0, channels: int = 10, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / rate)
    w = 2 * np.pi * 1.1
    x = np.column_stack([a * np.sin(w * t + p) + 0.3 * a * np.sin(2 * w * t + 2 * p) + 0.1 * a * np.sin(3 * w * t)
                         for a, p in zip(rng.uniform(0.2, 1.0, channels), rng.uniform(0, 2 * np.pi, channels))])
    return t, x + 0.05 * x.std() * rng.normal(size=x.shape)


def measure_loader(frames: int) -> dict:
    import tempfile
    import tracemalloc

    rng = np.random.default_rng(1)
    base = np.zeros((20, 4))
    base[:, 3] = 1.0
    base[:, :3] = rng.uniform(-0.5, 0.5, (20, 3)) + [0.0, 0.0, 2.6]
    t = np.arange(frames) / 15.0
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "long_skeleton3D.txt"
        a = np.repeat(base[None], frames, axis=0)
        a[:, 7:13, 1] += 0.2 * np.sin(2 * np.pi * 1.0 * t)[:, None]  # elbows, wrists, hands wave
        np.savetxt(path, a.reshape(-1, 4), fmt="%.6f")
        size = path.stat().st_size
        tracemalloc.start()
        start = time.perf_counter()
        demo = pcpg.load_demonstration(path)
        wall = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return dict(frames=frames, file_mb=size / 1e6, wall_s=wall, peak_heap_mb=peak / 1e6,
                peak_over_file=peak / size, demonstration_frames=demo.n_frames)


def timed(f, repeats=3):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - start)
    return out, min(times), max(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lengths", default="10,30,100,300,1000")
    ap.add_argument("--loader-frames", type=int, default=100_000)
    ap.add_argument("-o", "--output", type=Path, default=HERE / "results" / "bench_long.json")
    args = ap.parse_args(argv)
    rows = []
    for duration in (float(v) for v in args.lengths.split(",")):
        t, x = recording(duration)
        est, est_best, est_worst = timed(lambda: estimate_period(t, x))
        rsl, rsl_best, rsl_worst = timed(lambda: pcpg.learn(t, x))
        _, fou_best, fou_worst = timed(lambda: pcpg.learn(t, x, method="fourier"))
        row = dict(duration_s=duration, frames=int(t.size), channels=int(x.shape[1]),
                   estimate_s=[est_best, est_worst], rsl_s=[rsl_best, rsl_worst], fourier_s=[fou_best, fou_worst],
                   rsl_frequency_hz=float(rsl.pattern.frequency_hz), rsl_rounds=len(rsl.rounds),
                   estimate_period_s=float(est.period))
        rows.append(row)
        print(f"{duration:7.0f} s {t.size:7d} frames  estimate {est_best:6.3f} s  rsl {rsl_best:6.2f} s "
              f"({row['rsl_rounds']} rounds, {row['rsl_frequency_hz']:.4f} Hz)  fourier {fou_best:6.3f} s", flush=True)
    first, last = rows[0], rows[-1]
    growth = (last["rsl_s"][0] / first["rsl_s"][0]) / (last["frames"] / first["frames"])
    loader = measure_loader(args.loader_frames)
    print(f"loader: {loader['frames']} frames, {loader['file_mb']:.0f} MB file, {loader['wall_s']:.1f} s, "
          f"peak heap {loader['peak_heap_mb']:.0f} MB", flush=True)
    result = dict(benchmark="bench_long", loader=loader, date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                  machine=platform.machine(), python=platform.python_version(), pcpg=pcpg.__version__,
                  rows=rows, rsl_cost_growth_over_frames_growth=growth)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(result, indent=1) + "\n")
    print(f"rsl wall time grew {last['rsl_s'][0] / first['rsl_s'][0]:.1f}x for {last['frames'] / first['frames']:.0f}x "
          f"the frames; wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
