"""Throughput of pcpg.learn_batch (recordings per minute) with 1 and 2 local Dask workers.

Each configuration runs twice (interleaved; best and worst reported, the CPUs being shared). A
folder of generated Kinect recordings of drumming (pcpg.write_default_recording, different
seeds; 10 NAO joints each) is learned three ways: in this process one after another (no Dask,
the reference), and by learn_batch on a LocalCluster of 1 and of 2 worker processes, each into a
fresh output folder. Wall times include starting and closing the cluster, which is also timed on
its own. A last run over the finished folder measures a rerun that has nothing to do.

Writes benchmarks/results/bench_batch.json.

Usage:  python benchmarks/bench_batch.py [--recordings N] [--quick]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import tempfile
import time
from pathlib import Path

import pcpg
from pcpg.batch import learn_batch

HERE = Path(__file__).resolve().parent


def _cluster_start_stop(n):
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                      scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        client.submit(sum, [1, 2]).result()
    return time.perf_counter() - t0


def _contention_probe(path: Path) -> dict:
    """The same learning work in one process alone and in two processes at once: whether this
    machine has a second CPU free for a second worker right now."""
    import subprocess
    import sys

    code = (f"import pcpg, time; d = pcpg.load_demonstration({str(path)!r}); t = time.perf_counter(); "
            "[pcpg.learn(d) for _ in range(4)]; print(time.perf_counter() - t)")
    alone = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) for _ in range(2)]
    both = [float(p.communicate()[0]) for p in procs]
    return {"alone_s": alone, "two_at_once_s": both, "slowdown": sum(both) / 2 / alone}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--recordings", type=int, default=24)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="4 recordings, one repeat")
    ap.add_argument("--out", default=str(HERE / "results" / "bench_batch.json"))
    args = ap.parse_args(argv)
    n = 4 if args.quick else args.recordings
    if args.quick:
        args.repeats = 1
    result = {"recordings": n, "machine": {"cpus": os.cpu_count(), "machine": platform.machine(),
                                           "python": platform.python_version(), "pcpg": pcpg.__version__},
              "date": time.strftime("%Y-%m-%d %H:%M"), "runs": {}, "load_average_before": os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix="pcpg-bench-batch-") as tmp:
        src = Path(tmp) / "recordings"
        src.mkdir()
        for seed in range(n):
            pcpg.write_default_recording(src / f"drumming_{seed:03d}.txt", seed=seed)
        # Each configuration twice, interleaved, since the CPUs are shared: best and worst reported.
        runs = {"serial, no Dask": [], "learn_batch, 1 worker": [], "learn_batch, 2 workers": []}
        probe = _contention_probe(sorted(src.iterdir())[0])
        result["contention_probe"] = probe
        print(f"probe: 4 learns alone {probe['alone_s']:.2f} s, in two processes at once "
              f"{probe['two_at_once_s'][0]:.2f} / {probe['two_at_once_s'][1]:.2f} s", flush=True)
        for repeat in range(args.repeats):
            t0 = time.perf_counter()
            for p in sorted(src.iterdir()):
                d = pcpg.load_demonstration(p)
                pcpg.learn(d)
            serial = time.perf_counter() - t0
            runs["serial, no Dask"].append({"wall_time": serial, "per_minute": 60 * n / serial})
            print(f"serial           {serial:6.1f} s  {60 * n / serial:6.1f} recordings/min", flush=True)
            for workers in (1, 2):
                startup = _cluster_start_stop(workers)
                out = Path(tmp) / f"out{workers}-{repeat}"
                rep = learn_batch(src, out, workers=workers, progress=False)
                assert rep.ok and rep.learned == n, rep.table()
                per_task = [i.learn_time_s for i in rep.items]
                runs[f"learn_batch, {workers} worker{'s' * (workers > 1)}"].append({
                    "wall_time": rep.wall_time, "per_minute": rep.throughput, "cluster_start_stop_s": startup,
                    "per_minute_without_cluster_start": 60 * n / max(1e-9, rep.wall_time - startup),
                    "mean_task_s": sum(per_task) / n, "max_task_s": max(per_task)})
                print(f"{workers} worker(s)      {rep.wall_time:6.1f} s  {rep.throughput:6.1f} recordings/min  "
                      f"(cluster start+stop {startup:.1f} s, task mean {sum(per_task) / n:.2f} s)", flush=True)
        for name, rs in runs.items():
            rates = [r["per_minute"] for r in rs]
            result["runs"][name] = {"best_per_minute": max(rates), "worst_per_minute": min(rates), "repeats": rs}
        rerun = learn_batch(src, Path(tmp) / "out2-0", workers=2, progress=False)
        result["runs"]["rerun, all up to date"] = {"wall_time": rerun.wall_time, "computed": rerun.computed}
        print(f"rerun            {rerun.wall_time:6.2f} s  ({rerun.computed} computed)")
    one = result["runs"]["learn_batch, 1 worker"]["best_per_minute"]
    two = result["runs"]["learn_batch, 2 workers"]["best_per_minute"]
    result["speedup_2_over_1"] = two / one
    result["load_average_after"] = os.getloadavg()
    result["note"] = ("2 CPUs shared with other work (see the load averages and the contention probe: a "
                      "slowdown near 2 means no second CPU was free, so 2 workers cannot beat 1); wall times "
                      "include the LocalCluster start and stop (measured separately as cluster_start_stop_s)")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(f"speed-up 2 over 1 worker (best runs): {result['speedup_2_over_1']:.2f}; wrote {args.out}")


if __name__ == "__main__":
    main()
