"""Run a learned drumming pattern on the simulated NAO (DART) and save what happened.

    python examples/04_simulate.py -o out/

Learns the built-in drumming demonstration (or loads ``--pattern``), plays it on NAO's arms with
drumsticks and a drum pad for a few seconds at 1 kHz, prints the tracking and drum metrics and
saves metrics.json, trajectories, plots, stills and a GIF into ``OUT/simulation``.
"""

import argparse
from pathlib import Path

import pcpg

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("-o", "--output", default="example-output", help="output directory")
parser.add_argument("--pattern", help="a pattern file (default: learn the built-in demonstration)")
parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds")
parser.add_argument("--speed", type=float, default=1.0, help="frequency scale")
args = parser.parse_args()
out = Path(args.output)

if args.pattern:
    pattern = pcpg.Pattern.load(args.pattern)
else:
    demo = pcpg.default_demonstration()
    demo = demo.select([n for n in demo.joint_names if not n.endswith("WristYaw")])
    pattern = pcpg.learn(demo).pattern
print(pattern)

result = pcpg.simulate(pattern, args.duration, scene="drum", speed=args.speed)
m = result.metrics
print(f"tracking: worst RMS error {m['rms_error_deg_worst']:.2f} deg; "
      f"feasible up to speed x{m['max_speed_factor']:.2f} ({m['limited_by']} limit)")
drum = m["drum"]
print(f"drum: {drum['hits']} hits of {drum['expected_hits']} expected, {drum['missed']} missed, {drum['extra']} extra")
paths = result.save(out / "simulation", stills=2)
print(f"wrote {out / 'simulation'}: " + ", ".join(sorted(p.name for p in paths.values() if hasattr(p, "name"))))
