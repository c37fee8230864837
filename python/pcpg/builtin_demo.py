"""The built-in demonstration: a generated Kinect recording of a person drumming with both arms.

Nothing here was recorded: pcpg generates the data so that its examples and tests need no
external files, and so that the generated recording goes through the same loader, cleaning and
retargeting as a real one.

How the recording is made (:func:`synthesize_drumming`, :func:`write_default_recording`):

1. Arm joint angles in NAO's convention for drumming: both arms alternate (left and right in
   anti-phase) at a frequency between 1.5 and 2 Hz drawn from the seed; ShoulderPitch and
   ElbowRoll carry most of the motion, with second and third harmonics; ShoulderRoll and ElbowYaw
   move a little. The drumming pose is a drummer's: elbows by the sides, forearms forward (ElbowYaw
   -1.2 on the left: the elbow bends in a vertical plane), the hands 11-18 cm either side of the
   midline, so that sticks held along the forearms point forward and a little inward without
   crossing. The person stands with the arms hanging, raises them into the drumming pose
   (1.5 s), drums for about 20 s and lowers them again.
2. Forward kinematics of a human-proportioned skeleton (shoulders 0.36 m apart, upper arm 0.30 m,
   forearm 0.26 m, hand 0.08 m) standing 2.2 m in front of the sensor and facing it, with a slow
   sway of the torso, gives the 20 Kinect SDK v1 joint positions (sensor frame: x to the sensor's
   left, y up, z away from the sensor, metres).
3. Sensor effects: timestamps in integer milliseconds at a nominal 30 fps with jitter and a few
   late frames, 5 mm position noise, whole frames lost (written as rows of zeros) and single joints
   lost for a few frames (zeros).

:func:`default_demonstration` writes that recording to a temporary Kinect SDK v1 table and loads it
with :func:`pcpg.loaders.load_demonstration`. Everything is deterministic for a seed.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from .loaders import load_demonstration
from .loaders.kinect import KINECT_V1_JOINTS
from .retarget import arm_forward_kinematics

__all__ = ["synthesize_drumming", "write_default_recording", "default_demonstration", "NOMINAL_RATE"]

NOMINAL_RATE = 30.0
_REST = {"ShoulderPitch": 1.45, "ShoulderRoll": 0.12, "ElbowYaw": -1.2, "ElbowRoll": -0.15}
_REST_S, _RAISE_S, _DRUM_S = 1.0, 1.5, 20.0

# human proportions (m)
SHOULDER_WIDTH = 0.36
UPPER_ARM = 0.30
FOREARM = 0.26
HAND = 0.08


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def synthesize_drumming(t: np.ndarray, seed: int = 0) -> tuple[dict, dict]:
    """Left and right arm angles (rad, NAO convention) of the drummer at times ``t`` (s).

    Returns ``(angles, meta)``: ``angles`` maps NAO joint names (without WristYaw) to arrays of the
    shape of ``t``; ``meta`` holds the generating parameters (``frequency_hz``, the drumming
    interval ``drum_start_s`` / ``drum_stop_s`` at full amplitude, harmonic amplitudes).
    """
    rng = np.random.default_rng(seed)
    f = float(1.5 + 0.5 * rng.random())
    w = 2 * np.pi * f
    ph0 = float(2 * np.pi * rng.random())
    h2, h3 = 0.25 + 0.1 * rng.random(), 0.08 + 0.05 * rng.random()
    drum_start = _REST_S + _RAISE_S
    drum_stop = drum_start + _DRUM_S
    b = _smoothstep((t - _REST_S) / _RAISE_S) * (1.0 - _smoothstep((t - drum_stop) / _RAISE_S))
    out = {}
    for side, sgn, off in (("L", 1.0, 0.0), ("R", -1.0, np.pi)):
        ph = w * t + ph0 + off
        wave = np.sin(ph) + h2 * np.sin(2 * ph + 0.7) + h3 * np.sin(3 * ph + 1.9)
        drum = {
            "ShoulderPitch": 1.0 + 0.28 * wave,
            "ShoulderRoll": 0.15 + 0.04 * np.sin(ph + 0.3),
            "ElbowYaw": -1.2 + 0.06 * np.sin(ph + 1.0),
            "ElbowRoll": -(1.0 + 0.30 * (np.sin(ph + 0.6) + 0.5 * h2 * np.sin(2 * ph + 1.3))),
        }
        for k, v in drum.items():
            rest = _REST[k]
            val = (1.0 - b) * rest + b * v
            if k != "ShoulderPitch":
                val = sgn * val
            out[side + k] = val
    meta = {
        "frequency_hz": f,
        "phase": ph0,
        "harmonics": [1.0, h2, h3],
        "rest_s": _REST_S,
        "raise_s": _RAISE_S,
        "drum_start_s": drum_start,
        "drum_stop_s": drum_stop,
        "duration_s": drum_stop + _RAISE_S + _REST_S,
    }
    return out, meta


def _skeleton(t, angles, rng):
    """Kinect SDK v1 joint positions (T, 20, 3) in the sensor frame."""
    T = t.size
    yaw = np.radians(4.0) * np.sin(2 * np.pi * 0.07 * t + rng.random() * 6.0)
    lean = np.radians(3.0) + np.radians(1.0) * np.sin(2 * np.pi * 0.05 * t)
    # torso frame in the sensor frame: forward = towards the sensor (-z), up = +y, left = -x
    c, s = np.cos(yaw), np.sin(yaw)
    fwd = np.stack([-s, np.zeros(T), -c], -1)
    left = np.stack([-c, np.zeros(T), s], -1)
    up = np.broadcast_to([0.0, 1.0, 0.0], (T, 3))
    # lean forward about the left axis
    fwd, up = np.cos(lean)[:, None] * fwd - np.sin(lean)[:, None] * up, np.sin(lean)[:, None] * fwd + np.cos(lean)[:, None] * up
    R = np.stack([fwd, left, up], -1)  # (T,3,3): torso -> sensor
    hips = np.array([0.05, 0.95, 2.2]) + 0.01 * np.sin(2 * np.pi * 0.1 * t)[:, None] * np.array([1.0, 0.0, 0.5])

    def world(local):  # local (T,3) or (3,), torso frame relative to the hip centre
        return hips + np.einsum("tij,tj->ti", R, np.broadcast_to(local, (T, 3)))

    P = {}
    P["HipCenter"] = hips.copy()
    P["Spine"] = world([0.0, 0.0, 0.25])
    P["ShoulderCenter"] = world([0.0, 0.0, 0.50])
    P["Head"] = world([0.02, 0.0, 0.72])
    for side, sy in (("Left", 1.0), ("Right", -1.0)):
        sh = np.array([0.0, sy * SHOULDER_WIDTH / 2, 0.48])
        k = "L" if side == "Left" else "R"
        a = np.column_stack([angles[k + n] for n in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")])
        fk = arm_forward_kinematics(a, k, shoulder=sh, upper_length=UPPER_ARM, fore_length=FOREARM, hand_length=HAND)
        P["Shoulder" + side] = world(fk["Shoulder"])
        P["Elbow" + side] = world(fk["Elbow"])
        P["Wrist" + side] = world(fk["Wrist"])
        P["Hand" + side] = world(fk["Hand"])
        P["Hip" + side] = world([0.0, sy * 0.1, -0.03])
        P["Knee" + side] = world([0.02, sy * 0.1, -0.48])
        P["Ankle" + side] = world([0.0, sy * 0.1, -0.88])
        P["Foot" + side] = world([0.1, sy * 0.1, -0.93])
    return np.stack([P[n] for n in KINECT_V1_JOINTS], axis=1)


def write_default_recording(path, seed: int = 0) -> dict:
    """Write the generated drumming recording as a Kinect SDK v1 table; return its parameters."""
    rng = np.random.default_rng([seed, 1])
    _, meta = synthesize_drumming(np.zeros(1), seed)
    n = int(round(meta["duration_s"] * NOMINAL_RATE))
    # timestamps: nominal 33.3 ms, jitter of a few ms, some frames late by one frame time
    dt = 1.0 / NOMINAL_RATE + rng.normal(0.0, 0.003, n)
    dt[rng.random(n) < 0.02] += 1.0 / NOMINAL_RATE
    t = np.concatenate([[0.0], np.cumsum(np.clip(dt, 0.01, None))[:-1]])
    stamps_ms = np.round(1_000_000.0 + 1000.0 * t)
    t = (stamps_ms - stamps_ms[0]) / 1000.0
    angles, meta = synthesize_drumming(t, seed)
    xyz = _skeleton(t, angles, rng) + rng.normal(0.0, 0.005, (n, len(KINECT_V1_JOINTS), 3))
    w = np.ones((n, len(KINECT_V1_JOINTS), 1))
    data = np.concatenate([xyz, w], axis=2)
    # dropouts: whole frames, and single joints for a few frames
    lost_frames = []
    for start in rng.choice(n - 10, size=6, replace=False):
        length = int(rng.integers(1, 5))
        data[start : start + length] = 0.0
        lost_frames += list(range(start, start + length))
    arm_joints = [KINECT_V1_JOINTS.index(j) for j in ("WristLeft", "WristRight", "HandLeft", "HandRight", "ElbowLeft", "ElbowRight")]
    lost_joints = 0
    for _ in range(12):
        start = int(rng.integers(0, n - 10))
        length = int(rng.integers(2, 8))
        j = arm_joints[int(rng.integers(0, len(arm_joints)))]
        data[start : start + length, j] = 0.0
        lost_joints += length
    from ._files import write_text

    lines = ["# pcpg built-in demonstration: GENERATED (not recorded) Kinect SDK v1 skeleton of a person drumming",
             f"# seed {seed}, drumming at {meta['frequency_hz']:.4f} Hz, timestamps in ms, positions in m, "
             "zeros = not tracked",
             " ".join(["timestamp"] + [f"{j}.{c}" for j in KINECT_V1_JOINTS for c in "xyzw"])]
    flat = data.reshape(n, -1)
    for ts, row in zip(stamps_ms, flat):
        lines.append(f"{int(ts)} " + " ".join("0" if v == 0.0 else f"{v:.4f}" for v in row))
    write_text(path, "\n".join(lines) + "\n")  # complete or not at all
    meta = dict(meta, seed=seed, frames=n, lost_frames=len(set(lost_frames)), lost_joint_samples=lost_joints)
    return meta


def default_demonstration(seed: int = 0, **load_options):
    """The built-in (generated) drumming demonstration, loaded through the normal pipeline.

    ``load_options`` go to :func:`pcpg.loaders.load_demonstration` (e.g. ``arms="left"``). The
    returned Demonstration's ``source["generated"]`` holds the generating parameters, among them
    ``frequency_hz``.
    """
    with tempfile.TemporaryDirectory(prefix="pcpg-demo-") as d:
        path = os.path.join(d, f"pcpg_drumming_seed{seed}.kinect.txt")
        meta = write_default_recording(path, seed)
        demo = load_demonstration(path, format="kinect", **load_options)
    src = dict(demo.source, path=f"<built-in drumming demonstration, seed {seed}>", generated=meta)
    return type(demo)(demo.time, demo.angles, demo.joint_names, src, demo.cleaning)
