"""Play a learned pattern and change its speed and amplitude while it runs.

    python examples/01_playback.py -o out/

The PatternGenerator runs the pattern as a limit cycle at 1 kHz for 12 s. At 3 s it is asked for
1.5x the speed, at 6 s for half the amplitude, and at 9 s the oscillator is knocked off its cycle:
the outputs follow the commands smoothly and return to the cycle by themselves. Saves
``modulation.png`` into the output directory. The C++ mirror is examples/cpp/01_playback.cpp.
"""

import argparse
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import pcpg

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("-o", "--output", default="example-output", help="output directory")
parser.add_argument("--pattern", help="a pattern file (default: learn the built-in demonstration's left arm)")
args = parser.parse_args()
out = Path(args.output)
out.mkdir(parents=True, exist_ok=True)

if args.pattern:
    pattern = pcpg.Pattern.load(args.pattern)
else:
    demo = pcpg.default_demonstration(arms="left").select(["LShoulderPitch", "LElbowRoll"])
    pattern = pcpg.learn(demo).pattern
print(pattern)

dt = 0.001
gen = pcpg.PatternGenerator(pattern, dt)
# (time at which it happens, what happens)
events = [(3.0, "speed x1.5", lambda: gen.set_frequency_scale(1.5)),
          (6.0, "amplitude x0.5", lambda: gen.set_amplitude_scale(0.5)),
          (9.0, "push: phase +1.5 rad, radius -0.5", lambda: gen.perturb(phase=1.5, radius=-0.5))]
n = int(round(12.0 / dt))
t, q, freq, radius = np.empty(n), np.empty((n, pattern.n_channels)), np.empty(n), np.empty(n)
pending = list(events)
for i in range(n):
    if pending and i * dt >= pending[0][0]:
        when, label, action = pending.pop(0)
        action()
        print(f"t = {when:4.1f} s: {label}")
    q[i] = gen.step()          # one 1 ms step; returns the joint positions (rad)
    t[i], freq[i], radius[i] = gen.time, gen.frequency / (2 * np.pi), gen.radius

fig = Figure(figsize=(10, 7.5))
FigureCanvasAgg(fig)
axes = fig.subplots(pattern.n_channels + 2, 1, sharex=True)
for c, name in enumerate(pattern.channel_names):
    axes[c].plot(t, np.degrees(q[:, c]), lw=1.1, color=f"C{c}")
    axes[c].set_ylabel(f"{name}\n(deg)", fontsize=8)
axes[-2].plot(t, freq, color="k", lw=1.2)
axes[-2].set_ylabel("frequency\n(Hz)", fontsize=8)
axes[-1].plot(t, radius, color="k", lw=1.2)
axes[-1].set_ylabel("oscillator\nradius", fontsize=8)
axes[-1].set_xlabel("time (s)")
for ax in axes:
    for when, label, _ in events:
        ax.axvline(when, color="tab:red", ls="--", lw=0.8)
    ax.grid(alpha=0.25)
    ax.tick_params(labelsize=8)
for when, label, _ in events:
    axes[0].text(when, 1.02, " " + label, fontsize=8, color="tab:red", transform=axes[0].get_xaxis_transform())
fig.suptitle("PatternGenerator: live speed and amplitude commands, and a push off the limit cycle", fontsize=11)
fig.tight_layout()
path = out / "modulation.png"
fig.savefig(path)
print(f"wrote {path}")
