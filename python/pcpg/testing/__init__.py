"""``pcpg.testing``: generated signals, patterns and recordings with a known answer, for the
tests, the benchmarks and anyone checking pcpg on their own machine.

This module holds the generated signals and patterns. A generated signal is a function of time
whose period and shape are known exactly; :func:`signal_error` judges a learned Pattern against
that clean shape with the project's one waveform error (:func:`pcpg.metrics.cycle_error`), so a
test, a benchmark and the report of a real recording (:func:`pcpg.metrics.waveform_error`)
measure the same thing.

Its submodules, each imported on its own:

* :mod:`pcpg.testing.recordings`: synthetic human arm poses from NAO-convention angles (arm
  kinematics written independently of :mod:`pcpg.retarget`) and writers of recordings in the
  formats the loaders read (Kinect v1, MSR Real3D, position and angle tables, BVH);
* :mod:`pcpg.testing.reference`: the NumPy reference of the learning dynamics, the executable
  specification of the equations of docs/design.md ("The oscillator pool"), used to check the
  C++ core and as its speed baseline;
* :mod:`pcpg.testing.fake_nao`: a stand-in for NAO behind the real transport (a ``qi.Session``
  on 127.0.0.1 with a fake ``ALMotion``), run in a subprocess; needs the ``qi`` package.

Nothing here imports pytest.
"""

from __future__ import annotations

import math

import numpy as np

from ..metrics import cycle_error

__all__ = ["harmonic_signal", "phase_of_fundamental", "signal_error", "drum_components", "drum_pattern", "DRUM_HZ",
           "crossing_pattern"]


def harmonic_signal(w, harmonics, amplitudes, phases, offset=0.0):
    """``f(t) = offset + sum_k a_k sin(k w t + p_k)`` as a function of time (s)."""
    ks = [int(k) for k in harmonics]
    amps = [float(a) for a in amplitudes]
    phs = [float(p) for p in phases]

    def f(t):
        t = np.asarray(t, dtype=float)
        return offset + sum(a * np.sin(k * w * t + p) for k, a, p in zip(ks, amps, phs))

    return f


def signal_error(pattern, channel, reference, w_true, bins=512) -> float:
    """Waveform error of channel ``channel`` of ``pattern`` against one period of the generated
    signal ``reference`` (a function of time, fundamental ``w_true`` rad/s): one cycle against
    the clean cycle on ``bins`` phases, best circular shift, RMS over the reference's standard
    deviation (:func:`pcpg.metrics.cycle_error`)."""
    phase = 2 * np.pi * (np.arange(bins) + 0.5) / bins
    return cycle_error(pattern, reference(phase / w_true), channels=[channel])


def phase_of_fundamental(pattern, channel) -> float:
    """Phase (rad) of the k = 1 component of a channel (index or name)."""
    for k, a, p in pattern.components(channel):
        if int(k) == 1:
            return float(p)
    raise ValueError(f"channel {channel!r} has no fundamental component")


# Drumming: both arms anti-phase, ~1.7 Hz; shoulder pitch and elbow roll carry most of the
# motion (they lift and drop the sticks together), the other joints move a little.
DRUM_HZ = 1.7
DRUM_COMPONENTS = {
    # name: (offset, [(k, amplitude, phase), ...])   left arm
    "LShoulderPitch": (0.95, [(1, 0.22, 0.0), (2, 0.04, 0.6), (3, 0.015, 1.1)]),
    "LShoulderRoll": (0.12, [(1, 0.03, 0.3)]),
    "LElbowYaw": (-1.45, [(1, 0.05, 0.2)]),
    "LElbowRoll": (-1.0, [(1, 0.25, 0.0), (2, 0.05, 0.6), (3, 0.02, 1.1)]),
    "LWristYaw": (0.0, [(1, 0.08, 0.4)]),
}


def drum_components():
    """Components of both arms: the right arm mirrors the left and runs half a cycle later."""
    comps = dict(DRUM_COMPONENTS)
    mirror = {"ShoulderPitch": 1.0, "ShoulderRoll": -1.0, "ElbowYaw": -1.0, "ElbowRoll": -1.0,
              "WristYaw": -1.0}
    for name, (off, parts) in DRUM_COMPONENTS.items():
        base = name[1:]
        s = mirror[base]
        right = []
        for k, a, p in parts:
            # half a cycle later; a mirrored (negated) component is the same one shifted by pi
            shift = k * math.pi + (math.pi if s < 0 else 0.0)
            right.append((k, a, math.remainder(p + shift, 2 * math.pi)))
        comps["R" + base] = (s * off if base != "ShoulderPitch" else off, right)
    return comps


def drum_pattern():
    """The drumming pattern of :func:`drum_components` at DRUM_HZ as a :class:`pcpg.Pattern`."""
    from ..pattern import Pattern

    return Pattern.from_components(2 * math.pi * DRUM_HZ, drum_components())


def crossing_pattern(hz: float = 0.8):
    """Both forearms bent across the body in front of the chest; the elbows bend further in
    during the second half of each cycle, and the drumsticks cross (stick-stick contact) there.
    Without sticks nothing touches; at amplitude 0 (the start pose) nothing touches."""
    from ..pattern import Pattern

    left = {"LShoulderPitch": (0.3, []), "LShoulderRoll": (0.3, []), "LElbowYaw": (-0.5, []),
            "LElbowRoll": (-0.75, [(1, 0.5, 0.0)])}
    comps = dict(left)
    for name, (off, parts) in left.items():
        same = name.endswith("Pitch")  # pitch is not mirrored; roll and yaw are
        comps["R" + name[1:]] = (off if same else -off,
                                 [(k, a, p if same else p + math.pi) for k, a, p in parts])
    return Pattern.from_components(2 * math.pi * hz, comps)
