"""How long a command takes before it starts: ``pcpg --version``, ``pcpg --help``,
``pcpg learn --help`` and ``pcpg inspect PATTERN`` against a bare ``python -c pass``, side by side.

Every command runs as a whole process, ``--repeats`` times, the commands interleaved so that a
change of the machine's load touches them alike; the JSON gives each run, the minimum, the median
and the median's ratio to the bare interpreter's. The machine may be shared: compare the ratios,
not the seconds, between machines. Run it with bytecode caching on (``PYTHONDONTWRITEBYTECODE``
unset), as an installed package has it: without a cache every start compiles pcpg's modules
from source; the JSON records which it was.

    python benchmarks/bench_startup.py [--repeats 15] [--out benchmarks/results/bench_startup.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _pattern(directory: Path) -> Path:
    import math

    import pcpg

    path = directory / "p.json"
    pcpg.Pattern.from_components(2 * math.pi, {"LShoulderPitch": (1.0, [(1, 0.3, 0.0)])}).save(path)
    return path


def commands(pattern: Path) -> dict[str, list[str]]:
    py = sys.executable
    return {
        "python -c pass": [py, "-c", "pass"],
        "pcpg --version": [py, "-m", "pcpg", "--version"],
        "pcpg --help": [py, "-m", "pcpg", "--help"],
        "pcpg learn --help": [py, "-m", "pcpg", "learn", "--help"],
        "pcpg inspect PATTERN": [py, "-m", "pcpg", "inspect", str(pattern)],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_startup.json"))
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        cmds = commands(_pattern(Path(tmp)))
        runs: dict[str, list[float]] = {k: [] for k in cmds}
        for _ in range(args.repeats):
            for name, cmd in cmds.items():
                t0 = time.perf_counter()
                r = subprocess.run(cmd, capture_output=True, text=True)
                runs[name].append(time.perf_counter() - t0)
                if r.returncode != 0:
                    raise SystemExit(f"{name} failed ({r.returncode}): {r.stderr.strip()}")
    bare = statistics.median(runs["python -c pass"])
    results = {name: {"runs_s": [round(x, 4) for x in v], "min_s": min(v), "median_s": statistics.median(v),
                      "median_over_bare_python": statistics.median(v) / bare} for name, v in runs.items()}
    doc = {"benchmark": "bench_startup", "python": platform.python_version(), "machine": platform.machine(),
           "repeats": args.repeats, "bytecode_cached": not sys.dont_write_bytecode, "results": results}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    for name, r in results.items():
        print(f"{name:24s} median {1000 * r['median_s']:7.1f} ms  min {1000 * r['min_s']:7.1f} ms  "
              f"x{r['median_over_bare_python']:.1f} of a bare python")
    return 0


if __name__ == "__main__":
    sys.exit(main())
