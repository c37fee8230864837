"""Real-time factor of the simulated NAO arms at 1 kHz.

Measures, in one run and on one machine, side by side:

* ``dart_step``: the bare DART world step of the arms (no controller, no generator; a constant
  gravity-compensating torque keeps the arms in the default pose, so that joint-limit
  constraints do not inflate the floor);
* ``dart_step_dynamics``: the same plus the inverse-dynamics call the servo makes every step;
* ``generator``: the pattern generator alone (pcpg.PatternGenerator.step in a Python loop);
* ``playback``: :func:`pcpg.sim.simulate` with controller and generator in the loop, both arms;
* ``playback_drum``: the same with the drumsticks, the pad and contact/hit detection.

Each case runs ``--repeats`` times; the JSON reports the median and the worst (slowest) repeat.
Real-time factor = simulated seconds / wall seconds of the loop (setup excluded); the CPU-time
factor (simulated seconds / process CPU seconds) is reported beside it, since the machine may be
shared and wall time then includes waiting for a core.

    python benchmarks/bench_sim.py [--seconds 5] [--repeats 3] [--out benchmarks/results/bench_sim.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def drumming_pattern():
    from pcpg.testing import drum_pattern  # the same drumming pattern the tests use

    return drum_pattern()


def bench_dart(seconds, dynamics):
    from pcpg.sim import DEFAULT_POSE, make_arms
    from pcpg.nao import JOINT_NAMES

    arms = make_arms(dt=0.001)
    arms.set_state(np.array([DEFAULT_POSE[j] for j in JOINT_NAMES]))
    hold = arms.coriolis_gravity()
    zero = np.zeros_like(hold)
    n = int(seconds / 0.001)
    c0 = time.process_time()
    t0 = time.perf_counter()
    if dynamics:
        for _ in range(n):
            arms.set_torques(arms.inverse_dynamics(zero))
            arms.step()
    else:
        for _ in range(n):
            arms.set_torques(hold)
            arms.step()
    wall = time.perf_counter() - t0
    return seconds / wall, seconds / (time.process_time() - c0)


def bench_generator(seconds, pattern):
    import pcpg

    gen = pcpg.PatternGenerator(pattern, dt=0.001)
    n = int(seconds / 0.001)
    c0 = time.process_time()
    t0 = time.perf_counter()
    for _ in range(n):
        gen.step()
        gen.position
        gen.velocity
        gen.acceleration
    wall = time.perf_counter() - t0
    return seconds / wall, seconds / (time.process_time() - c0)


def bench_playback(seconds, pattern, scene):
    from pcpg.sim import simulate

    r = simulate(pattern, seconds, scene=scene)
    m = r.metrics
    return (m["real_time_factor"], m["real_time_factor_cpu"]), {"rms_error_deg_worst": m["rms_error_deg_worst"],
                                   "saturation_share_any": m["saturation_share_any"],
                                   "hits": m.get("drum", {}).get("hits")}


def _load():
    try:
        import os

        return os.getloadavg()[0]
    except (OSError, AttributeError):
        return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench_sim.json")
    args = ap.parse_args(argv)

    from importlib.metadata import PackageNotFoundError, version

    try:
        dart_version = version("dartpy")
    except PackageNotFoundError:
        dart_version = "unknown"
    pattern = drumming_pattern()
    cases = {
        "dart_step": lambda: (bench_dart(args.seconds, False), None),
        "dart_step_dynamics": lambda: (bench_dart(args.seconds, True), None),
        "generator": lambda: (bench_generator(args.seconds, pattern), None),
        "playback": lambda: bench_playback(args.seconds, pattern, None),
        "playback_drum": lambda: bench_playback(args.seconds, pattern, "drum"),
    }
    results = {}
    for name, fn in cases.items():
        rtfs, cpus, info = [], [], None
        for _ in range(args.repeats):
            (rtf, cpu), info = fn()
            rtfs.append(rtf)
            cpus.append(cpu)
        results[name] = {"real_time_factor_median": statistics.median(rtfs),
                         "real_time_factor_worst": min(rtfs),
                         "real_time_factors": rtfs,
                         "cpu_time_factor_median": statistics.median(cpus),
                         "cpu_time_factor_worst": min(cpus)}
        if info:
            results[name]["quality"] = info
        print(f"{name:20s} median {statistics.median(rtfs):7.1f}x  worst {min(rtfs):7.1f}x real time"
              f"   (CPU time: median {statistics.median(cpus):7.1f}x)")
    out = {
        "benchmark": "bench_sim",
        "control_rate_hz": 1000,
        "simulated_seconds_per_repeat": args.seconds,
        "repeats": args.repeats,
        "target_real_time_factor": 20.0,
        "results": results,
        "meets_target": {k: results[k]["real_time_factor_worst"] >= 20.0 for k in ("playback", "playback_drum")},
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "python": platform.python_version(), "numpy": np.__version__,
                    "dartpy": dart_version},
        "load_average_1min": _load(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2), encoding="utf-8")
    print(f"wrote {args.out}")
    return out


if __name__ == "__main__":
    main()
