"""Retargeting of human arm positions onto NAO's arm joint angles.

Input: 3D positions of the points of a human skeleton (any unit, any up-axis), keyed by the
canonical point names of :data:`POINT_NAMES` (``LShoulder``, ``LElbow``, ``LWrist``, ``LHand``, the
``R`` side, and optionally ``Neck``, ``Spine``, ``Hips``, ``Head``), frame by frame of a recording.
Output: NAO arm angles (rad) within NAO's limits, continuous from frame to frame, and what the
retargeting could not reproduce (per joint: frames at a limit and the excess beyond it; per arm:
the Cartesian error of the elbow and the hand).

Method (``method="continuous"``, :func:`continuous_arm_angles`), for each arm:

1. Torso frame (NAO convention: x forward, y left, z up). y points from the right shoulder to the
   left one; z is the direction from the hips (else the spine) to the middle of the shoulders,
   made orthogonal to y (without hips or spine it is the declared ``up_axis``); x = y cross z.
   The upper-arm direction u (shoulder to elbow) and the forearm direction f (elbow to wrist) are
   taken in that frame. NAO's arm is ``Ry(ShoulderPitch) Rz(ShoulderRoll) Rx(ElbowYaw)
   Rz(ElbowRoll)`` with the zero pose pointing forward, so ``u = (cos p cos r, sin r, -sin p cos r)``.
2. ShoulderPitch ``p = atan2(-u_z, u_x)``, conditioned by ``|cos ShoulderRoll|`` (0 with the arm
   straight sideways, where p is undetermined). It is saturated at the limits on the circle (see
   :func:`saturate`: per run of frames beyond the limits one limit, or one move between the limits
   where the angle matters least; never a wrap from -119.5 to +119.5 deg when the wanted pitch
   crosses the +-180 deg seam of atan2 behind the shoulder), then smoothed where it is
   ill-conditioned (see :func:`_smooth`: frames with conditioning >= 0.6 are kept exactly, the
   others are interpolated from them, weighted by their conditioning).
3. ShoulderRoll: the best for that pitch, ``atan2`` of u seen in the pitched frame, saturated.
4. ElbowYaw: from the forearm seen in NAO's upper-arm frame (the actual one, after 2 and 3),
   conditioned by ``|sin ElbowRoll|`` (0 with a straight elbow), saturated and smoothed like the
   pitch.
5. ElbowRoll: the best bend for that yaw (the forearm projected onto the plane the elbow bends in),
   signed as NAO's range requires (left arm negative, right arm positive), saturated.
6. WristYaw turns the hand about the forearm axis; the wrist and hand points lie on that axis, so
   three or four points per arm do not observe it. It is held at 0.

The other solution of the same arm, ``(p + pi, pi - r, y - pi, e)``, and the other bend
``(y + pi, -e)`` lie outside NAO's roll and elbow ranges, so within the limits the solution is
unique where it is determined; continuity is then a matter of the undetermined angles (held and
interpolated, not following noise), of the seam (unwrapped by the run-wise saturation) and of
saturating instead of clipping a flipped value.

Errors (:func:`arm_errors`): ``elbow`` is the angle at the shoulder between the person's and NAO's
elbow (the upper-arm direction error), ``hand`` the angle at the elbow between their hands (the
forearm direction error), ``hand_position`` the distance between the hands with both arms drawn at
NAO's segment lengths, as a fraction of that arm length. :meth:`RetargetResult.report` gives
their RMS and maximum over frames, with the share of frames each joint spends at a limit.

Why this method (measured by ``benchmarks/bench_retarget.py`` on the 38 recordings in
../shared/demos, without rhythm trimming, and on generated sweeps through the singular poses with
1 cm of noise; results in ``benchmarks/results/bench_retarget.json``): the former per-frame
formulas (``method="per-frame"``) reproduce the arm exactly wherever NAO can, but flip branches:
ShoulderPitch jumps by up to 226-239 deg and ElbowYaw by 239 deg between two frames of the MSR
Kinect clips while the person's arm turns slowly, and by 188-239 deg on every sweep (arm
sideways, straight elbow, arm across the seam). Bound a joint's step between two frames by twice
the person's own upper-arm or forearm rotation plus one frame of NAO's fastest joint (8.27 rad/s),
leaving out the steps where the skeleton itself turns faster than 720 deg/s (a tracking glitch):
the per-frame method breaks it on 30 of the 4,052 such steps of the shared recordings, by up to
199 deg; the continuous method on none (its largest step there is 76 deg, a fast MSR wave at
15 fps, against 239 before), and the sweeps stay within 24-32 deg a frame. It costs accuracy where an angle is ill-conditioned and
interpolated: the upper-arm error, 0 where NAO can reach before, is 0.4 deg RMS on the median
recording and rises by at most 1.8 deg RMS on any recording but one whose skeleton flips for two
frames (+7.5); the forearm error is 5.8 instead of 4.2 deg RMS on the median recording (by up to
5.6 deg more on the hammer clips, whose elbow is nearly straight; 4 deg less on the running
clips). Across the seam with the arm straight behind, resting at one limit costs 60 instead of
47 deg RMS of upper-arm error: the per-frame clipping was nearer on average by jumping.

A damped least-squares IK warm-started from the previous frame is not used: inside the limits
the solution is unique where it is determined, so the analytic angles are what such an IK would
converge to there; the IK alone would neither interpolate an undetermined angle nor choose the
limit to rest at, and it loops over frames in Python, where the continuous method retargets
100,000 frames in under a second (O(T): one banded solve per smoothed angle).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from scipy.linalg import solveh_banded

from . import nao
from .cleaning import limits_text

__all__ = [
    "POINT_NAMES",
    "RetargetResult",
    "parse_up_axis",
    "torso_frames",
    "arm_angles",
    "retarget_arms",
    "clip_to_limits",
    "mirror_angles",
    "arm_forward_kinematics",
    "arm_joint_names",
    "continuous_arm_angles",
    "saturate",
    "arm_errors",
    "error_summary",
    "retargeting_line",
]

POINT_NAMES = (
    "LShoulder", "LElbow", "LWrist", "LHand", "LClavicle",
    "RShoulder", "RElbow", "RWrist", "RHand", "RClavicle",
    "Neck", "Spine", "Hips", "Head", "LHip", "RHip",
)  # fmt: skip

_EPS = 1e-9


def parse_up_axis(up_axis) -> np.ndarray:
    """Unit vector of an up-axis given as ``"y"``, ``"+z"``, ``"-y"`` or a 3-vector."""
    if isinstance(up_axis, str):
        s = up_axis.strip().lower()
        sign = -1.0 if s.startswith("-") else 1.0
        s = s.lstrip("+-")
        if s not in ("x", "y", "z"):
            raise ValueError(f"up_axis must be one of x, y, z, +x, ..., -z or a 3-vector, got {up_axis!r}")
        v = np.zeros(3)
        v["xyz".index(s)] = sign
        return v
    v = np.asarray(up_axis, dtype=float).reshape(-1)
    if v.size != 3 or not np.all(np.isfinite(v)) or np.linalg.norm(v) < _EPS:
        raise ValueError(f"up_axis must be a non-zero 3-vector, got {up_axis!r}")
    return v / np.linalg.norm(v)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, _EPS)


def torso_frames(points: Mapping[str, np.ndarray], up_axis=None) -> tuple[np.ndarray, str]:
    """Torso frames, shape (T, 3, 3): columns are the torso x (forward), y (left), z (up) axes.

    Also returns which points gave the up direction (``"Hips"``, ``"Spine"`` or ``"up_axis"``).
    """
    ls = np.asarray(points["LShoulder"], dtype=float)
    rs = np.asarray(points["RShoulder"], dtype=float)
    y = _unit(ls - rs)
    top = 0.5 * (ls + rs)
    for name in ("Hips", "Spine"):
        if name in points and points[name] is not None:
            up = np.asarray(points[name], dtype=float)
            up = top - up
            used = name
            break
    else:
        if up_axis is None:
            raise ValueError("the torso needs Hips or Spine points, or a declared up_axis")
        up = np.broadcast_to(parse_up_axis(up_axis), ls.shape)
        used = "up_axis"
    z = up - np.sum(up * y, axis=-1, keepdims=True) * y
    z = _unit(z)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1), used


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    o, i = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, o, s], -1), np.stack([o, i, o], -1), np.stack([-s, o, c], -1)], -2)


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    o, i = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, o], -1), np.stack([s, c, o], -1), np.stack([o, o, i], -1)], -2)


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    o, i = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([i, o, o], -1), np.stack([o, c, -s], -1), np.stack([o, s, c], -1)], -2)


def arm_angles(upper: np.ndarray, fore: np.ndarray, side: str, *, yaw_min_sin: float = 0.1, pitch_min_cos: float = 0.1):
    """NAO angles of one arm from the upper-arm and forearm directions in the torso frame.

    Parameters
    ----------
    upper, fore : ndarray, shape (T, 3)
        Shoulder-to-elbow and elbow-to-wrist vectors in the torso frame (any length).
    side : {"L", "R"}
        Which NAO arm (sets the sign of ElbowRoll).
    yaw_min_sin : float
        ElbowYaw is taken as undefined where ``|sin ElbowRoll|`` is below this.
    pitch_min_cos : float
        ShoulderPitch is taken as undefined where ``|cos ShoulderRoll|`` is below this (upper arm
        straight sideways).

    Returns
    -------
    angles : ndarray, shape (T, 4)
        ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll (rad), not clipped.
    held : ndarray of bool, shape (T,)
        Samples whose ElbowYaw was interpolated from well-defined neighbours.
    pitch_held : ndarray of bool, shape (T,)
        Samples whose ShoulderPitch was interpolated from well-defined neighbours.
    """
    u = _unit(np.asarray(upper, dtype=float))
    f = _unit(np.asarray(fore, dtype=float))
    roll = np.arcsin(np.clip(u[:, 1], -1.0, 1.0))
    pitch = np.arctan2(-u[:, 2], u[:, 0])
    pitch_held = np.abs(np.cos(roll)) < pitch_min_cos
    pitch = _hold(pitch, pitch_held)
    shoulder = _rot_y(pitch) @ _rot_z(roll)  # (T,3,3)
    g = np.einsum("tji,tj->ti", shoulder, f)  # shoulder^T f
    e = np.arccos(np.clip(g[:, 0], -1.0, 1.0))
    sgn = -1.0 if side == "L" else 1.0
    eroll = sgn * e
    yaw = np.arctan2(sgn * g[:, 2], sgn * g[:, 1])
    held = np.abs(np.sin(e)) < yaw_min_sin
    yaw = _hold(yaw, held)
    return np.stack([pitch, roll, yaw, eroll], axis=-1), held, pitch_held


def _hold(angle: np.ndarray, held: np.ndarray) -> np.ndarray:
    """Replace ``angle`` where ``held`` by interpolation from the other samples (0 if none)."""
    if not held.any():
        return angle
    ok = ~held
    if not ok.any():
        return np.zeros_like(angle)
    idx = np.arange(angle.size)
    # interpolate on the unit circle so a hold across +-pi does not sweep through 0
    c = np.interp(idx, idx[ok], np.cos(angle[ok]))
    s = np.interp(idx, idx[ok], np.sin(angle[ok]))
    return np.where(held, np.arctan2(s, c), angle)


# Continuous retargeting (see the module docstring)
_WELL_DEFINED = 0.6  # conditioning (|cos ShoulderRoll|, |sin ElbowRoll|) from which an angle is exact
_PIN = 1e6  # smoother weight of a well-defined sample: kept as computed
_SMOOTH = 4.0  # smoother weight of a squared step between frames at _SMOOTH_RATE (units of a well-defined sample)
# frame rate (Hz) at which _SMOOTH and a jump weight of 1 apply, other rates scaled to it: the 15 fps
# depth-camera clips, whose tracking glitches the smoother must bridge (at a quarter of the step
# weight, a11_s08_e02's ElbowYaw steps 95 deg where the forearm turned 18 deg)
_SMOOTH_RATE = 15.0
_ARM = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")


def _wrap(a):
    """Angles wrapped into [-pi, pi)."""
    return np.remainder(np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) - np.pi


def saturate(angle: np.ndarray, lower: float, upper: float, cond: np.ndarray | None = None, *, jump_weight: float = 1.0):
    """Saturate a time series of angles (rad, any branch) at the limits ``[lower, upper]``.

    An angle is a point on the circle: inside the range it is kept (wrapped into it); outside,
    the joint rests at a limit. Which limit is chosen per run of consecutive samples beyond the
    range, not per sample (per sample, the nearer limit flips where the wanted angle crosses the
    point opposite the range, the +-pi seam of atan2 for ShoulderPitch and ElbowYaw): the run rests
    at one limit, or moves once from one limit to the other, whichever costs least, with

    ``cost = sum_t (cond_t d_t)^2 + jump_weight sum_jumps (cond_jump step)^2``

    ``d_t`` the distance from the wanted angle to the limit used, ``step`` every jump between
    neighbouring samples (into the run, inside it, out of it) and ``cond_jump`` the smaller
    conditioning of the two samples (1 when ``cond`` is None): a joint pushed past a limit stays
    there, and where it has to change sides it does so where the angle matters least.

    Returns ``(saturated, excess)``, both shape (T,): ``excess`` (rad, >= 0) is how far the wanted
    angle lay beyond the limit used.
    """
    a = _wrap(angle)
    T = a.size
    c = np.ones(T) if cond is None else np.clip(np.asarray(cond, dtype=float), 0.0, 1.0)
    inside = (a >= lower) & (a <= upper)
    d_lo = np.abs(_wrap(a - lower))
    d_hi = np.abs(_wrap(a - upper))
    at_hi = d_hi < d_lo  # the nearer limit, sample by sample
    edges = np.diff(np.concatenate([[0], (~inside).astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    if starts.size == 0:
        return a, np.zeros(T)
    # a run whose samples and inside neighbours all are nearer the same limit rests there: every
    # term of the cost is then at its minimum (the common case; only the others need the search)
    near_hi = np.abs(a - upper) < np.abs(a - lower)  # of the inside samples next to a run
    before, after = np.maximum(starts - 1, 0), np.minimum(stops, T - 1)
    first, last = starts == 0, stops == T  # no neighbour there
    hi_count = np.add.reduceat((at_hi & ~inside).astype(np.int64), starts)  # per run
    uniform_hi = (hi_count == stops - starts) & (first | near_hi[before]) & (last | near_hi[after])
    uniform_lo = (hi_count == 0) & (first | ~near_hi[before]) & (last | ~near_hi[after])
    hard = ~(uniform_hi | uniform_lo)
    width = upper - lower
    for s0, s1 in zip(starts[hard], stops[hard]):
        n = s1 - s0
        cs = c[s0:s1]
        L = np.concatenate([[0.0], np.cumsum((cs * d_lo[s0:s1]) ** 2)])
        H = np.concatenate([[0.0], np.cumsum((cs * d_hi[s0:s1]) ** 2)])
        k = np.arange(n + 1)  # the run moves to the second limit at sample s0 + k
        inner = np.zeros(n + 1)
        inner[1:n] = jump_weight * (np.minimum(cs[:-1], cs[1:]) * width) ** 2
        costs = []
        for first, second, F, S in ((lower, upper, L, H), (upper, lower, H, L)):
            cost = F[k] + S[n] - S[k] + inner
            head = np.where(k > 0, first, second)  # limit of the run's first sample
            tail = np.where(k < n, second, first)  # ... and of its last
            if s0 > 0:
                cost = cost + jump_weight * (min(c[s0 - 1], c[s0]) * (a[s0 - 1] - head)) ** 2
            if s1 < T:
                cost = cost + jump_weight * (min(c[s1 - 1], c[s1]) * (a[s1] - tail)) ** 2
            costs.append(cost)
        costs = np.stack(costs)  # (2, n + 1): lower first, upper first
        order, kk = np.unravel_index(int(np.argmin(costs)), costs.shape)
        seg = np.arange(n) >= kk  # samples on the second limit
        at_hi[s0:s1] = seg if order == 0 else ~seg
    sat = np.where(inside, a, np.where(at_hi, upper, lower))
    excess = np.where(inside, 0.0, np.where(at_hi, d_hi, d_lo))
    return sat, excess


def _smooth(x: np.ndarray, cond: np.ndarray, lam: float = _SMOOTH, well: float = _WELL_DEFINED) -> np.ndarray:
    """Weighted smoothing of ``x`` (T,) where its conditioning ``cond`` is below ``well``.

    Minimises ``sum w_t (z_t - x_t)^2 + lam sum (z_t - z_{t-1})^2`` with ``w_t`` pinning the
    well-defined samples (``cond >= well``) and ``w_t = (cond_t / well)^2`` below: the inverse
    variance of an angle whose sensitivity to the measured direction is ``cond``. An undetermined
    angle is thus interpolated from its determined neighbours, continuously, instead of following
    noise. One banded solve: O(T).

    ``lam`` is per frame. The sums sample ``int w (z - x)^2 dt + c int z'^2 dt`` once per frame, so
    the same smoothing in time at another frame rate is ``lam (rate / _SMOOTH_RATE)^2``
    (:func:`smoothing_weights`).
    """
    poor = cond < well
    if x.size < 3 or not poor.any():
        return x
    q = (np.clip(cond, 0.0, well) / well) ** 2
    w = np.where(poor, q / np.maximum(1.0 - q, 1.0 / _PIN) + 1e-9, _PIN)
    ab = np.empty((2, x.size))
    ab[1] = w + 2.0 * lam
    ab[1, 0] -= lam
    ab[1, -1] -= lam
    ab[0] = -lam
    return solveh_banded(ab, w * x, check_finite=False)


def smoothing_weights(frame_rate: float | None) -> tuple[float, float]:
    """``(lam, jump_weight)`` of :func:`_smooth` and :func:`saturate` for a recording at ``frame_rate``.

    Both act in time, not in frames: the smoother's step weight grows with the square of the
    rate, and a jump, charged once, weighs as many frames more as a second holds (each frame's
    distance from the limit is charged once per frame). At ``_SMOOTH_RATE`` (and for None) they are
    ``_SMOOTH`` and 1, so a take resampled to another rate is retargeted to the same angles.
    """
    if frame_rate is None:
        return _SMOOTH, 1.0
    if not (np.isfinite(frame_rate) and frame_rate > 0):
        raise ValueError(f"frame_rate must be a positive number of frames per second, got {frame_rate!r}")
    k = float(frame_rate) / _SMOOTH_RATE
    return _SMOOTH * k * k, k


def continuous_arm_angles(
    upper: np.ndarray, fore: np.ndarray, side: str, *, min_cond: float = 0.1, frame_rate: float | None = None
) -> dict:
    """NAO angles of one arm, continuous over time and within the limits.

    Parameters
    ----------
    upper, fore : ndarray, shape (T, 3)
        Shoulder-to-elbow and elbow-to-wrist vectors in the torso frame (any length), frame by
        frame of a recording.
    side : {"L", "R"}
        The NAO arm whose limits apply.
    min_cond : float
        An angle counts as undetermined (``held``; its excess is not reported) where its
        conditioning (``|cos ShoulderRoll|`` for ShoulderPitch, ``|sin ElbowRoll|`` for ElbowYaw)
        is below this.
    frame_rate : float, optional
        Frames per second of the recording: the smoothing of the undetermined angles and the cost
        of a jump between limits are set in time (:func:`smoothing_weights`); None is 15 fps.

    Returns
    -------
    dict
        ``angles`` (T, 4) ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll (rad, within the
        limits); ``wanted`` (T, 4) the angles needed (the limit plus the excess where saturated);
        ``pitch_held``, ``yaw_held`` (T,) bool.
    """
    names = [side + j for j in _ARM]
    lo, hi = nao.position_limits(names)
    lam, jump = smoothing_weights(frame_rate)
    u = _unit(np.asarray(upper, dtype=float))
    f = _unit(np.asarray(fore, dtype=float))
    # 1. ShoulderPitch: the direction of u around the torso y axis; exact where the arm is not
    #    sideways, saturated with hysteresis, interpolated where it is sideways
    cond_p = np.hypot(u[:, 0], u[:, 2])
    p_sat, p_exc = saturate(np.arctan2(-u[:, 2], u[:, 0]), lo[0], hi[0], cond_p, jump_weight=jump)
    p = np.clip(_smooth(p_sat, cond_p, lam), lo[0], hi[0])
    # 2. ShoulderRoll: the best for that pitch (u seen in the pitched frame), saturated
    cp, sp = np.cos(p), np.sin(p)
    r, r_exc = saturate(np.arctan2(u[:, 1], cp * u[:, 0] - sp * u[:, 2]), lo[1], hi[1], jump_weight=jump)
    # 3. ElbowYaw: the forearm in NAO's upper-arm frame, exact where the elbow is bent
    g = np.einsum("tji,tj->ti", _rot_y(p) @ _rot_z(r), f)
    sgn = -1.0 if side == "L" else 1.0
    cond_y = np.hypot(g[:, 1], g[:, 2])
    y_sat, y_exc = saturate(np.arctan2(sgn * g[:, 2], sgn * g[:, 1]), lo[2], hi[2], cond_y, jump_weight=jump)
    y = np.clip(_smooth(y_sat, cond_y, lam), lo[2], hi[2])
    # 4. ElbowRoll: the best for that yaw, signed, saturated
    cy, sy = np.cos(y), np.sin(y)
    e, e_exc = saturate(np.arctan2(g[:, 1] * cy + g[:, 2] * sy, g[:, 0]), lo[3], hi[3], jump_weight=jump)
    pitch_held = cond_p < min_cond
    yaw_held = cond_y < min_cond
    p_exc = np.where(pitch_held, 0.0, p_exc)
    y_exc = np.where(yaw_held, 0.0, y_exc)
    angles = np.column_stack([p, r, y, e])
    sat = np.column_stack([p_sat, r, y_sat, e])
    exc = np.column_stack([p_exc, r_exc, y_exc, e_exc])
    direction = np.where(np.isclose(sat, hi), 1.0, -1.0)
    wanted = np.where(exc > 0, sat + direction * exc, angles)
    return {"angles": angles, "wanted": wanted, "pitch_held": pitch_held, "yaw_held": yaw_held}


def _angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def arm_errors(angles: np.ndarray, upper: np.ndarray, fore: np.ndarray) -> dict[str, np.ndarray]:
    """Cartesian error of NAO-convention arm angles against the human arm, per frame.

    ``angles`` (T, 4 or 5) of one arm in its own side's convention, ``upper``/``fore`` (T, 3) the
    human shoulder-to-elbow and elbow-to-wrist vectors in the torso frame. Both arms are drawn
    with :func:`arm_forward_kinematics` from the shoulder:

    ``elbow``
        angle (rad) at the shoulder between the human and the NAO elbow: the upper-arm direction
        error (the elbow position error is ``2 sin(elbow / 2)`` upper-arm lengths);
    ``hand``
        angle (rad) at the elbow between the human and the NAO hand: the forearm direction error;
    ``hand_position``
        distance between the hands when both arms have NAO's segment lengths (upper arm, forearm
        and hand: 0.219 m), as a fraction of that length.
    """
    a = np.atleast_2d(np.asarray(angles, dtype=float))
    u = _unit(np.asarray(upper, dtype=float))
    f = _unit(np.asarray(fore, dtype=float))
    unit = arm_forward_kinematics(a, "L", upper_length=1.0, fore_length=1.0, hand_length=0.0)
    nu, nf = unit["Elbow"], unit["Wrist"] - unit["Elbow"]
    L1, L2 = nao.UPPER_ARM_LENGTH, nao.LOWER_ARM_LENGTH + nao.HAND_OFFSET_X
    human_hand = L1 * u + L2 * f
    robot_hand = arm_forward_kinematics(a, "L", upper_length=L1, fore_length=nao.LOWER_ARM_LENGTH,
                                        hand_length=nao.HAND_OFFSET_X)["Hand"]  # fmt: skip
    return {
        "elbow": _angle_between(u, nu),
        "hand": _angle_between(f, nf),
        "hand_position": np.linalg.norm(human_hand - robot_hand, axis=-1) / (L1 + L2),
    }


def arm_joint_names(arms: str = "both", wrist: bool = True) -> tuple[str, ...]:
    """NAO joint names for ``arms`` in {"left", "right", "both"}."""
    if arms not in ("left", "right", "both"):
        raise ValueError(f"arms must be 'left', 'right' or 'both', got {arms!r}")
    names = []
    for side in ("L", "R"):
        if arms == "both" or arms[0].upper() == side:
            names += [f"{side}ShoulderPitch", f"{side}ShoulderRoll", f"{side}ElbowYaw", f"{side}ElbowRoll"]
            if wrist:
                names.append(f"{side}WristYaw")
    return tuple(names)


_MIRROR_SIGN = {"ShoulderPitch": 1.0, "ShoulderRoll": -1.0, "ElbowYaw": -1.0, "ElbowRoll": -1.0, "WristYaw": -1.0}


def mirror_angles(angles: np.ndarray, names) -> tuple[np.ndarray, tuple[str, ...]]:
    """Mirror arm angles through the sagittal plane: left joints become right joints and back.

    Returns the mirrored angles and their new names (``LShoulderRoll`` -> ``RShoulderRoll`` with the
    sign flipped, ShoulderPitch unchanged).
    """
    angles = np.asarray(angles, dtype=float)
    out = np.empty_like(angles)
    new = []
    for i, n in enumerate(names):
        side, base = n[0], n[1:]
        out[:, i] = _MIRROR_SIGN[base] * angles[:, i]
        new.append(("R" if side == "L" else "L") + base)
    return out, tuple(new)


def clip_to_limits(angles: np.ndarray, names) -> tuple[np.ndarray, dict, dict]:
    """Clip ``angles`` (T, J) to NAO's limits; return clipped angles, counts and worst excess (rad)."""
    lo, hi = nao.position_limits(names)
    lo, hi = np.asarray(lo), np.asarray(hi)
    a = np.asarray(angles, dtype=float)
    out = np.clip(a, lo, hi)
    excess = np.maximum(a - hi, lo - a)
    counts = {n: int(np.count_nonzero(excess[:, i] > 0)) for i, n in enumerate(names)}
    worst = {n: float(max(0.0, excess[:, i].max())) if a.shape[0] else 0.0 for i, n in enumerate(names)}
    return out, counts, worst


@dataclass
class RetargetResult:
    """Output of :func:`retarget_arms`.

    Attributes
    ----------
    angles : ndarray, shape (T, J)
        NAO joint angles (rad), within the limits.
    joint_names : tuple of str
    clipped : dict
        Samples per joint where the joint was saturated at a limit (the angle it needed lay beyond).
    max_excess : dict
        Largest amount (rad) by which the angle a joint needed lay beyond its limit.
    held : dict
        Samples per ElbowYaw joint where the elbow was too straight to define it, and per
        ShoulderPitch joint where the upper arm pointed straight sideways (interpolated there).
    sides_swapped : bool
        True when the point labels were found mirrored and swapped (``sides="camera"``).
    torso_up_from : str
        ``"Hips"``, ``"Spine"`` or ``"up_axis"``.
    unclipped : ndarray, shape (T, J)
        The angles the joints needed: equal to ``angles`` where the joint is not saturated, the
        limit plus the excess where it is (so ``clip_to_limits(unclipped)`` gives ``clipped`` and
        ``max_excess``). Where an angle is undetermined (``held``) it is not counted as beyond.
    errors : dict
        Per robot arm (``"L"``, ``"R"``): arrays of shape (T,) of the Cartesian error left after
        retargeting, see :func:`arm_errors`: ``"elbow"`` and ``"hand"`` (rad), ``"hand_position"``
        (fraction of NAO's arm length).
    segments : dict
        Per robot arm: the person's upper-arm and forearm unit directions in the torso frame,
        arrays of shape (T, 3) (of the mirrored arm with ``mirror=True``).
    method : str
        ``"continuous"`` or ``"per-frame"``.
    """

    angles: np.ndarray
    joint_names: tuple[str, ...]
    clipped: dict = field(default_factory=dict)
    max_excess: dict = field(default_factory=dict)
    held: dict = field(default_factory=dict)
    sides_swapped: bool = False
    torso_up_from: str = ""
    unclipped: np.ndarray | None = None
    errors: dict = field(default_factory=dict)
    segments: dict = field(default_factory=dict)
    method: str = "continuous"

    def report(self, start: int = 0, stop: int | None = None) -> dict:
        """Figures of frames ``start:stop`` (what :attr:`Demonstration.cleaning` records).

        Returns a dict with ``clipped`` (frames saturated per joint), ``at_limit`` (their share of
        the frames), ``max_excess_deg`` (largest excess beyond the limit per joint, deg) and
        ``retarget_error`` (see :func:`error_summary`).
        """
        sl = slice(start, stop)
        wanted = self.unclipped if self.unclipped is not None else self.angles
        _, counts, worst = clip_to_limits(wanted[sl], self.joint_names)
        n = max(1, wanted[sl].shape[0])
        return {
            "clipped": counts,
            "at_limit": {k: c / n for k, c in counts.items()},
            "max_excess_deg": {k: float(np.degrees(v)) for k, v in worst.items()},
            "retarget_error": error_summary({s: {k: v[sl] for k, v in e.items()} for s, e in self.errors.items()}, self.method),
        }


def _stats(x: np.ndarray, scale: float = 1.0) -> dict:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {"rms": 0.0, "max": 0.0}
    return {"rms": float(np.sqrt(np.mean(x**2)) * scale), "max": float(np.max(x) * scale)}


def error_summary(errors: Mapping[str, Mapping[str, np.ndarray]], method: str = "continuous") -> dict:
    """RMS and maximum over frames of the per-frame errors of :func:`arm_errors`.

    Returns ``{"method", "elbow_deg", "hand_deg", "hand_position", "arms"}``: the first three pool
    the arms (``{"rms", "max"}``; degrees, degrees, fraction of NAO's arm length), ``"arms"`` holds
    the same three per robot arm.
    """
    keys = (("elbow", "elbow_deg", float(np.degrees(1.0))), ("hand", "hand_deg", float(np.degrees(1.0))),
            ("hand_position", "hand_position", 1.0))  # fmt: skip
    out = {"method": method}
    for k, name, scale in keys:
        allv = [np.asarray(e[k]) for e in errors.values()]
        out[name] = _stats(np.concatenate(allv) if allv else np.zeros(0), scale)
    out["arms"] = {s: {name: _stats(e[k], scale) for k, name, scale in keys} for s, e in errors.items()}
    return out


def retargeting_line(cleaning: Mapping, joint_names=None) -> str | None:
    """One line on the retargeting of a Demonstration, from its ``cleaning`` record; None if the
    demonstration was not retargeted (an angle table).

    ``retargeting: elbow error 3.1° RMS (max 9.8°), hand 4.0° RMS (max 12.0°); at a limit:
    LShoulderRoll 12 % of frames (max 18° past), RElbowRoll 3 % (max 5° past)``
    """
    err = cleaning.get("retarget_error") or {}
    if "elbow_deg" not in err:
        return None
    e, h = err["elbow_deg"], err["hand_deg"]
    text = (f"retargeting: elbow error {e['rms']:.1f}\u00b0 RMS (max {e['max']:.1f}\u00b0), "
            f"hand {h['rms']:.1f}\u00b0 RMS (max {h['max']:.1f}\u00b0); at a limit: ")
    return text + limits_text(cleaning, joint_names)


def _swap_sides(points):
    out = {}
    for k, v in points.items():
        if k[0] in "LR" and k[1:2].isupper():
            out[("R" if k[0] == "L" else "L") + k[1:]] = v
        else:
            out[k] = v
    return out


def labels_mirrored(points: Mapping[str, np.ndarray], up_axis=None) -> bool:
    """Whether the left/right labels contradict a subject facing a camera at the origin.

    The torso's forward axis (from the labels) is compared with the horizontal direction from the
    body to the origin; the majority of frames decides.
    """
    frames, _ = torso_frames(points, up_axis)
    x = frames[:, :, 0]
    z = frames[:, :, 2]
    centre = points.get("Hips")
    if centre is None:
        centre = 0.5 * (np.asarray(points["LShoulder"]) + np.asarray(points["RShoulder"]))
    to_cam = -np.asarray(centre, dtype=float)
    to_cam = to_cam - np.sum(to_cam * z, axis=-1, keepdims=True) * z
    return bool(np.median(np.sum(x * to_cam, axis=-1)) < 0)


def retarget_arms(
    points: Mapping[str, np.ndarray],
    *,
    arms: str = "both",
    mirror: bool = False,
    up_axis=None,
    sides: str = "labels",
    wrist: bool = True,
    yaw_min_sin: float = 0.1,
    method: str = "continuous",
    frame_rate: float | None = None,
) -> RetargetResult:
    """NAO arm angles from human arm positions.

    Parameters
    ----------
    points : mapping of str to ndarray, shape (T, 3)
        Positions keyed by :data:`POINT_NAMES`, frame by frame of a recording; needs ``LShoulder``
        and ``RShoulder`` and the elbow and wrist of every arm used. Any unit (angles are
        scale-free).
    arms : {"both", "left", "right"}
        NAO arms to produce.
    mirror : bool
        Mirror the person: the robot's left arm copies the person's right arm (a mirror image, as
        when facing the person) and vice versa.
    up_axis : str or 3-vector, optional
        Vertical axis of the recording; used only when neither ``Hips`` nor ``Spine`` is given.
    sides : {"labels", "camera"}
        ``"labels"`` trusts the left/right labels; ``"camera"`` assumes the person faces a camera at
        the origin and swaps the labels when they contradict that (see :func:`labels_mirrored`).
    wrist : bool
        Include the WristYaw columns (held at 0: not observable from the points).
    yaw_min_sin : float
        ElbowYaw (ShoulderPitch) counts as undetermined, ``held``, where ``|sin ElbowRoll|``
        (``|cos ShoulderRoll|``) is below this; its excess beyond a limit is not reported there.
    method : {"continuous", "per-frame"}
        ``"continuous"`` (see the module docstring); ``"per-frame"`` is the former method (the
        formulas of :func:`arm_angles` frame by frame, then clipping), kept to measure against:
        it flips branches and jumps.
    frame_rate : float, optional
        Frames per second of ``points``. The continuous method smooths and saturates in time, so
        the same motion gives the same angles at any frame rate; None is taken as 15 fps.
    """
    if method not in ("continuous", "per-frame"):
        raise ValueError(f"method must be 'continuous' or 'per-frame', got {method!r}")
    names = arm_joint_names(arms, wrist)
    for req in ("LShoulder", "RShoulder"):
        if req not in points:
            raise ValueError(f"retargeting needs {req} positions")
    pts = {k: np.asarray(v, dtype=float) for k, v in points.items() if v is not None}
    swapped = False
    if sides == "camera":
        swapped = labels_mirrored(pts, up_axis)
        if swapped:
            pts = _swap_sides(pts)
    elif sides != "labels":
        raise ValueError(f"sides must be 'labels' or 'camera', got {sides!r}")
    frames, used = torso_frames(pts, up_axis)
    T = frames.shape[0]
    robot_sides = [s for s in ("L", "R") if arms == "both" or arms[0].upper() == s]
    cols, wanted_cols = {}, {}
    held_counts, errors, segments = {}, {}, {}
    for rside in robot_sides:
        hside = ("R" if rside == "L" else "L") if mirror else rside
        for req in ("Shoulder", "Elbow", "Wrist"):
            if hside + req not in pts:
                raise ValueError(f"retargeting the {'left' if hside == 'L' else 'right'} arm needs {hside + req} positions")
        upper = pts[hside + "Elbow"] - pts[hside + "Shoulder"]
        fore = pts[hside + "Wrist"] - pts[hside + "Elbow"]
        upper_t = np.einsum("tji,tj->ti", frames, upper)
        fore_t = np.einsum("tji,tj->ti", frames, fore)
        if method == "continuous":
            sol = continuous_arm_angles(upper_t, fore_t, hside, min_cond=yaw_min_sin, frame_rate=frame_rate)
            ang, want, held, pheld = sol["angles"], sol["wanted"], sol["yaw_held"], sol["pitch_held"]
        else:
            want, held, pheld = arm_angles(upper_t, fore_t, hside, yaw_min_sin=yaw_min_sin)
            ang, _, _ = clip_to_limits(want, [hside + j for j in _ARM])
        errors[rside] = arm_errors(ang, upper_t, fore_t)
        segments[rside] = (_unit(upper_t), _unit(fore_t))
        bnames = [hside + b for b in _ARM + ("WristYaw",)]
        block = np.column_stack([ang, np.zeros(T)])
        wblock = np.column_stack([want, np.zeros(T)])
        if mirror:
            block, mnames = mirror_angles(block, bnames)
            wblock, _ = mirror_angles(wblock, bnames)
            bnames = mnames
        for n, c, w in zip(bnames, block.T, wblock.T):
            cols[n], wanted_cols[n] = c, w
        held_counts[rside + "ElbowYaw"] = int(held.sum())
        held_counts[rside + "ShoulderPitch"] = int(pheld.sum())
    angles = np.column_stack([cols[n] for n in names]) if names else np.zeros((T, 0))
    wanted = np.column_stack([wanted_cols[n] for n in names]) if names else np.zeros((T, 0))
    angles, _, _ = clip_to_limits(angles, names)  # already within; guards the last ulp
    _, counts, worst = clip_to_limits(wanted, names)
    return RetargetResult(
        angles=angles,
        joint_names=names,
        clipped=counts,
        max_excess=worst,
        held=held_counts,
        sides_swapped=swapped,
        torso_up_from=used,
        unclipped=wanted,
        errors=errors,
        segments=segments,
        method=method,
    )


def arm_forward_kinematics(
    angles: np.ndarray,
    side: str,
    *,
    shoulder: np.ndarray = (0.0, 0.0, 0.0),
    upper_length: float = 0.30,
    fore_length: float = 0.26,
    hand_length: float = 0.08,
) -> dict[str, np.ndarray]:
    """Positions of elbow, wrist and hand in the torso frame for NAO-convention arm angles.

    ``angles`` has shape (T, 4) or (T, 5): ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll
    [, WristYaw] in rad. The arm is a chain of straight segments (human proportions by default,
    metres); WristYaw does not move the hand point. Returns ``{"Shoulder", "Elbow", "Wrist",
    "Hand"}`` arrays of shape (T, 3).
    """
    a = np.atleast_2d(np.asarray(angles, dtype=float))
    del side  # the chain has the same axes on both sides; the side only sets the limits
    p, r, y, e = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    rs = _rot_y(p) @ _rot_z(r)
    re = rs @ _rot_x(y) @ _rot_z(e)
    ex = np.array([1.0, 0.0, 0.0])
    s = np.broadcast_to(np.asarray(shoulder, dtype=float), (a.shape[0], 3))
    elbow = s + upper_length * (rs @ ex)
    wrist = elbow + fore_length * (re @ ex)
    hand = wrist + hand_length * (re @ ex)
    return {"Shoulder": np.array(s), "Elbow": elbow, "Wrist": wrist, "Hand": hand}
