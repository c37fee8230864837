"""Speed of the learning dynamics and of playback (issue: C++ oscillator core).

Measures in one run, on this machine:
- ns per oscillator-step of the C++ learner (Euler, RK4) for N = 4, 16, 64 oscillators, and the
  same for the NumPy reference (pcpg.testing.reference: the baseline, same equations);
- mean step time of a PatternGenerator with 10 channels x 8 components, through its batch
  ``run`` (C++ loop; the worst case per step is measured by benchmarks/cpp).

Writes benchmarks/results/bench_core.json. Usage: python benchmarks/bench_core.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

import pcpg
from pcpg import _core
from pcpg.testing.reference import ReferencePool

HERE = Path(__file__).resolve().parent

GAINS = dict(gamma=8.0, mu=1.0, epsilon=0.9, eta=0.5, tau=2.0)


def core_ns_per_oscillator_step(n, integrator, steps):
    t = np.linspace(0.0, 20.0, 2001)
    x = np.sin(2 * np.pi * 1.3 * t)[:, None]
    learner = _core.Learner([n], _core.LearningGains(**GAINS), integrator)
    learner.set_frequencies(np.geomspace(2.0, 30.0, n))
    best = np.inf
    for _ in range(3):
        learner.reset()
        start = time.perf_counter()
        learner.integrate(t, x, duration=steps * 1e-3, dt=1e-3, record_interval=0.0)
        best = min(best, time.perf_counter() - start)
    return best / steps / n * 1e9


def numpy_ns_per_oscillator_step(n, integrator, steps):
    ref = ReferencePool([n], GAINS)
    ref.state["w"] = np.geomspace(2.0, 30.0, n)
    start = time.perf_counter()
    for k in range(steps):
        v = np.array([np.sin(2 * np.pi * 1.3 * k * 1e-3)])
        ref.step(v, v, v, 1e-3, integrator)
    return (time.perf_counter() - start) / steps / n * 1e9


def generator_step(steps):
    rng = np.random.default_rng(0)
    channels = {f"j{c}": (0.1 * c, [(k, float(rng.uniform(0.01, 0.3)), float(rng.uniform(-3, 3))) for k in range(1, 9)])
                for c in range(10)}
    pattern = pcpg.Pattern.from_components(2 * np.pi * 1.5, channels)
    gen = _core.PatternGenerator(pattern._core, 1e-3)
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        gen.run(steps)
        best = min(best, time.perf_counter() - start)
    return best / steps * 1e9


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    parser.add_argument("-o", "--output", default=str(HERE / "results" / "bench_core.json"))
    args = parser.parse_args()
    core_steps = 20_000 if args.quick else 200_000
    numpy_steps = 200 if args.quick else 2_000
    rows = []
    for integrator, name in ((_core.Integrator.EULER, "euler"), (_core.Integrator.RK4, "rk4")):
        for n in (4, 16, 64):
            c = core_ns_per_oscillator_step(n, integrator, core_steps)
            p = numpy_ns_per_oscillator_step(n, name, numpy_steps)
            rows.append(dict(integrator=name, oscillators=n, cpp_ns_per_oscillator_step=c,
                             numpy_ns_per_oscillator_step=p, speedup=p / c))
            print(f"{name:5s} N={n:3d}  C++ {c:8.1f} ns  NumPy {p:10.1f} ns  x{p / c:8.0f}")
    g = generator_step(100_000 if args.quick else 1_000_000)
    print(f"generator 10 ch x 8 comp: mean {g:.1f} ns per step (C++ loop)")
    result = dict(benchmark="bench_core", machine=platform.machine(), processor=platform.processor(),
                  python=platform.python_version(), learner=rows,
                  generator_10x8_mean_ns_per_step=g,
                  targets=dict(euler_n16_ns_per_oscillator_step=10.0, speedup_vs_numpy_n16=100.0,
                               generator_worst_us=2.0))
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
