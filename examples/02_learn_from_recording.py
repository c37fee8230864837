"""Learn a rhythmic pattern from a recording and save it.

    python examples/02_learn_from_recording.py                 # the built-in drumming demonstration
    python examples/02_learn_from_recording.py wave.txt -o out/ --arms right

Loads the recording as NAO joint angles (cleaned and retargeted), learns it with repeated
suggestion learning, prints what every round did, and writes ``pattern.json`` into the output
directory. The C++ mirror, learning from sampled joint angles without the loaders, is
examples/cpp/02_learn_from_signal.cpp.
"""

import argparse
import sys
from pathlib import Path

import pcpg
from pcpg.errors import PcpgError

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("recording", nargs="?", help="a recording file (default: the built-in demonstration)")
parser.add_argument("-o", "--output", default="example-output", help="output directory")
parser.add_argument("--arms", default="both", choices=("left", "right", "both"))
args = parser.parse_args()
out = Path(args.output)
out.mkdir(parents=True, exist_ok=True)

# 1. a Demonstration: time (s), angles (T, J) in rad, joint names
if args.recording:
    try:  # a file pcpg cannot read: its message names the file and the problem
        demo = pcpg.load_demonstration(args.recording, arms=args.arms)
    except PcpgError as exc:
        sys.exit(f"cannot load the recording: {exc}")
else:
    demo = pcpg.default_demonstration(seed=0, arms=args.arms)
print(demo)

# WristYaw cannot be seen by a skeleton tracker (held at 0): learn the joints that move
moving = [name for name in demo.joint_names if demo[name].std() > 1e-6]
demo = demo.select(moving)

# 2. learn: rounds of suggest -> learn -> assess -> re-suggest around adaptive Hopf oscillators
try:  # a recording without a rhythm (or too short for two periods) is refused with the reason
    result = pcpg.learn(demo)  # the method "rsl" with its default options (pcpg.RslOptions)
except PcpgError as exc:
    sys.exit(f"nothing learned: {exc}")
for r in result.rounds:
    print(f"round {r['round']}: fundamental {r['fundamental'] / (2 * 3.141592653589793):.3f} Hz, "
          f"error {r['error']:.3f} -- {r['decision']}")

# 3. the Pattern: one fundamental, per joint an offset and harmonics
pattern = result.pattern
print(pattern)
for name in pattern.channel_names:
    k, a, phase = pattern.components(name).T
    print(f"  {name:15s} harmonics {k.astype(int).tolist()}  amplitudes (rad) {a.round(3).tolist()}")
if "generated" in demo.source:
    true_hz = demo.source["generated"]["frequency_hz"]
    print(f"frequency error: {100 * (pattern.frequency_hz - true_hz) / true_hz:+.3f} % (generated at {true_hz:.4f} Hz)")

path = pattern.save(out / "pattern.json")
print(f"wrote {path}")
