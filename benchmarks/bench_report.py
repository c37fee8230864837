"""Time to write the pictures of a simulation: the demo's "saving the simulation" step.

Measures, in one run, on one machine, side by side and on the same simulation (the drumming
pattern learned from the built-in demonstration, 10 s on NAO with the drum):

* ``baseline``: the pictures as they were drawn before the saving was made faster
  (benchmarks/legacy/render_c728d86.py, a frozen copy of python/pcpg/sim/render.py): tracking.png,
  torques.png, three stills, and robot.gif as ``pcpg demo`` asked for it (at most 120 frames: every
  third recorded frame, 8 frames/s);
* ``current``: what ``pcpg demo`` does now (``pcpg.cli._save_simulation``): the same files, the GIF
  with every recorded frame at 25 frames/s (250 frames for 10 s);
* both include the simulation's data files (metrics.json, trajectories.npz, trajectories.csv),
  written by the same code.

Each case runs ``--repeats`` times alternately; the JSON reports every repeat, the median, and the
speed-up of the medians. The machine may be shared: the CPU time of the process is given beside the
wall time.

    python benchmarks/bench_report.py [--repeats 3] [--out benchmarks/results/bench_report.json]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def demo_simulation(duration: float = 10.0):
    from pcpg.builtin_demo import write_default_recording
    from pcpg.learning import learn
    from pcpg.loaders import load_demonstration
    from pcpg.sim import simulate

    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / "drumming.kinect.txt"
        write_default_recording(rec, seed=0)
        demo = load_demonstration(rec, format="kinect")
    moving = [n for i, n in enumerate(demo.joint_names) if float(demo.angles[:, i].std()) > 1e-6]
    demo = demo.select(moving)
    result = learn(demo)
    return simulate(result.pattern, duration, scene="drum")


def legacy_module(name: str):
    """A module of benchmarks/legacy (the former code, kept unchanged), loaded from its file."""
    spec = importlib.util.spec_from_file_location(f"legacy_{name}", HERE / "legacy" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def baseline_save(sim, directory: Path) -> list[Path]:
    old = legacy_module("render_c728d86")

    sim.save(directory, gif=False, stills=0, plots=False)  # the data files, unchanged code
    out = [old.plot_tracking(sim, directory / "tracking.png"), old.plot_torques(sim, directory / "torques.png")]
    out += old.stills(sim, directory, count=3)
    out.append(old.animate(sim, directory / "robot.gif", max_frames=120))
    return out


def current_save(sim, directory: Path) -> list[Path]:
    from pcpg.cli import _save_simulation

    paths = _save_simulation(sim, directory)
    return [paths["tracking"], paths["torques"], *paths["stills"], paths["gif"]]


def gif_frames(path: Path) -> tuple[int, float]:
    from PIL import Image

    with Image.open(path) as im:
        return im.n_frames, 1000.0 / float(im.info.get("duration", 0) or float("nan"))


def run_case(name, save, sim, root: Path) -> dict:
    d = root / name
    c0 = time.process_time()
    t0 = time.perf_counter()
    files = save(sim, d)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    frames, fps = gif_frames(d / "robot.gif")
    return {"wall_s": wall, "cpu_s": cpu, "pictures": sorted(p.name for p in files), "gif_frames": frames,
            "gif_fps": fps, "bytes": {p.name: p.stat().st_size for p in files}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_report.json"))
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import pcpg

    sim = demo_simulation()
    runs = {"baseline": [], "current": []}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        current_save(sim, root / "warm-up")  # fonts and imports loaded once, for both
        for k in range(args.repeats):
            for name, save in (("baseline", baseline_save), ("current", current_save)):
                runs[name].append(run_case(f"{name}-{k}", save, sim, root))
    summary = {}
    for name, rs in runs.items():
        summary[name] = {
            "median_wall_s": statistics.median(r["wall_s"] for r in rs),
            "median_cpu_s": statistics.median(r["cpu_s"] for r in rs),
            "pictures": rs[0]["pictures"], "gif_frames": rs[0]["gif_frames"], "gif_fps": rs[0]["gif_fps"],
            "bytes": rs[0]["bytes"], "repeats_wall_s": [r["wall_s"] for r in rs],
        }
    speedup = summary["baseline"]["median_wall_s"] / summary["current"]["median_wall_s"]
    cpu_speedup = summary["baseline"]["median_cpu_s"] / summary["current"]["median_cpu_s"]
    out = {
        "benchmark": "writing the pictures of a 10 s drum simulation (the demo's 'saving the simulation')",
        "pcpg_version": pcpg.__version__, "python": platform.python_version(), "machine": platform.machine(),
        "matplotlib": matplotlib.__version__, "repeats": args.repeats,
        "cases": summary, "speedup_wall": speedup, "speedup_cpu": cpu_speedup,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    for name, s in summary.items():
        print(f"{name:9s} {s['median_wall_s']:6.2f} s wall, {s['median_cpu_s']:6.2f} s CPU; GIF {s['gif_frames']} "
              f"frames at {s['gif_fps']:.0f} fps; {len(s['pictures'])} pictures")
    print(f"speed-up  x{speedup:.2f} wall, x{cpu_speedup:.2f} CPU  -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
