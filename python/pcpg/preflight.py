"""Pre-flight check of a pattern before it moves a robot: limits and self-collision.

Shared by ``pcpg simulate`` (reported), ``pcpg learn`` (warned) and ``pcpg run-nao`` (refused
unless forced). What is checked, at the requested speed factor and amplitude scale:

- **position**: the pattern's path over one cycle stays inside every joint's position limits
  (ALMotion would clamp the command and distort the rhythm);
- **velocity** and **effort**: the speed factors at which the pattern reaches NAO's velocity and
  effort (torque) limits, from :func:`pcpg.sim.metrics.speed_limits` (the simulator's own
  computation, with the rigid-body dynamics of the DART model);
- **self-collision**: a kinematic sweep of the DART model (the project's simple shapes, a head
  sphere, and drumsticks when asked) along the path, about 100 times a second over one period,
  at the amplitude ramp's stages (0, half and full: the ramp in and out passes through them);
  colliding body pairs are reported with the times (s into the period) at which they touch.
  Pairs checked: arm-arm (any left arm body or stick against any right one, which includes
  stick-stick) and arm/stick-torso/head; parent and child links are not checked (they touch at
  their joint by construction), nor an arm against itself.

The sweep and the limits use dartpy; without it the check cannot be made and says so
(:class:`pcpg.errors.SimulationError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import nao

__all__ = ["PreflightReport", "check", "self_collisions", "collision_pairs", "sweep_rate"]

#: Samples per second of the kinematic self-collision sweep (and at least this many per period).
SWEEP_RATE_HZ = 100.0
MIN_SWEEP_SAMPLES = 72
#: Amplitude ramp stages checked for self-collision (fractions of the requested amplitude).
RAMP_STAGES = (0.0, 0.5, 1.0)

_ARM = ("Shoulder", "Bicep", "Elbow", "ForeArm", "Hand")


def collision_pairs(drumsticks: bool) -> list[tuple[str, str, str]]:
    """The body pairs the self-collision check looks at: ``(body, body, kind)``.

    ``kind`` is ``"stick-stick"``, ``"arm-arm"``, ``"arm-torso"`` or ``"arm-head"`` (a stick
    counts as part of its arm). The shoulder links touch the torso at their joint and are not
    checked against it.
    """
    side = {s: [f"{s}{b}" for b in _ARM] + ([f"{s}Stick"] if drumsticks else []) for s in "LR"}
    pairs = []
    for a in side["L"]:
        for b in side["R"]:
            kind = "stick-stick" if a.endswith("Stick") and b.endswith("Stick") else "arm-arm"
            pairs.append((a, b, kind))
    for s in "LR":
        for a in side[s]:
            if not a.endswith("Shoulder"):
                pairs.append((a, "torso", "arm-torso"))
            pairs.append((a, "head", "arm-head"))
    return pairs


def sweep_rate(period: float) -> int:
    """Samples of one period in the sweep: ~100 Hz, at least :data:`MIN_SWEEP_SAMPLES`."""
    return max(MIN_SWEEP_SAMPLES, int(math.ceil(period * SWEEP_RATE_HZ))) if math.isfinite(period) else MIN_SWEEP_SAMPLES


def _intervals(times: np.ndarray, hit: np.ndarray) -> list[list[float]]:
    """Contiguous runs of ``hit`` as ``[first, last]`` times (s)."""
    out = []
    idx = np.nonzero(hit)[0]
    if idx.size == 0:
        return out
    start = prev = idx[0]
    for i in idx[1:]:
        if i != prev + 1:
            out.append([float(times[start]), float(times[prev])])
            start = i
        prev = i
    out.append([float(times[start]), float(times[prev])])
    return out


def self_collisions(arms, q, times, drumsticks: bool | None = None) -> dict:
    """Kinematic self-collision sweep: set each row of ``q`` (m, 10; the model's joint order)
    on ``arms`` (a :class:`pcpg.sim._dart.DartArms`) and query DART's collision detector.

    Returns a JSON-friendly dict: ``checked`` (True), ``samples``, ``any`` (a pair collides),
    ``pairs`` (a list, one entry per colliding pair: ``bodies``, ``kind``, ``samples`` in contact,
    ``intervals_s`` (``[first, last]`` times in contact), ``first_s``) and ``checked_pairs``.
    """
    q = np.atleast_2d(np.asarray(q, float))
    times = np.asarray(times, float)
    sticks = arms.drumsticks if drumsticks is None else bool(drumsticks)
    pairs = collision_pairs(sticks)
    hits = arms.self_collisions([(a, b) for a, b, _ in pairs], q)
    found = []
    for (a, b, kind), col in zip(pairs, hits.T):
        if col.any():
            iv = _intervals(times, col)
            found.append({"bodies": [a, b], "kind": kind, "samples": int(col.sum()),
                          "intervals_s": iv, "first_s": iv[0][0]})
    found.sort(key=lambda p: (p["first_s"], p["bodies"]))
    return {"checked": True, "samples": int(q.shape[0]), "drumsticks": sticks, "any": bool(found),
            "pairs": found, "checked_pairs": len(pairs)}


def _pair_text(p: dict) -> str:
    iv = p["intervals_s"]
    spans = ", ".join(f"{a:.2f}-{b:.2f} s" if b > a else f"{a:.2f} s" for a, b in iv[:3])
    more = f" (+{len(iv) - 3} more)" if len(iv) > 3 else ""
    return f"{p['bodies'][0]}-{p['bodies'][1]} ({p['kind']}) at {spans}{more}"


def collision_lines(section: dict, what: str = "into the period") -> list[str]:
    """One line per colliding pair of a :func:`self_collisions` section."""
    return [_pair_text(p) + (f" {what}" if what else "") for p in section.get("pairs", [])]


@dataclass
class PreflightReport:
    """The outcome of :func:`check`. ``ok`` is False when any ``problems`` were found."""

    speed: float
    amplitude: float
    period_s: float
    problems: list[str] = field(default_factory=list)
    position: dict = field(default_factory=dict)
    velocity: dict = field(default_factory=dict)
    effort: dict = field(default_factory=dict)
    self_collision: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict:
        """A JSON-ready copy. Figures that are not finite become None: a speed factor is infinite
        when no speed reaches the limit (a pattern that does not move), the period when the
        pattern does not move at all (fundamental 0)."""
        return _finite({"ok": self.ok, "speed": self.speed, "amplitude": self.amplitude, "period_s": self.period_s,
                        "problems": list(self.problems), "position": self.position, "velocity": self.velocity,
                        "effort": self.effort, "self_collision": self.self_collision})


def _finite(x):
    """``x`` with every float that is not finite replaced by None (JSON has no Infinity or NaN)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def _held(hold) -> dict:
    from .sim.model import DEFAULT_POSE

    pose = dict(DEFAULT_POSE)
    pose.update(hold or {})
    return pose


def check(pattern, speed: float = 1.0, amplitude: float = 1.0, *, drumsticks: bool = True, hold=None,
          arms=None, collisions: bool = True) -> PreflightReport:
    """Check ``pattern`` at ``speed`` (frequency scale) and ``amplitude`` (scale) against NAO.

    Parameters
    ----------
    pattern : pcpg.Pattern
        Channels must be NAO arm joints.
    speed, amplitude : float
        The largest speed factor and amplitude scale the robot will be given.
    drumsticks : bool
        Sticks in the hands for the self-collision sweep (and the effort limits).
    hold : dict, optional
        Angles (rad) of the arm joints the pattern does not drive (default: the simulator's
        :data:`pcpg.sim.model.DEFAULT_POSE`; ``run-nao`` passes the robot's current angles).
    arms : DartArms, optional
        A model to reuse (its state is changed).
    collisions : bool
        Run the self-collision sweep (the limits are always checked).
    """
    from .sim import metrics as _m
    from .sim.simulate import JOINTS, _channel_index, make_arms

    index = _channel_index(pattern)
    speed = float(speed)
    amplitude = float(amplitude)
    w = pattern.fundamental * speed
    period = 2 * math.pi / w if w > 0 else math.inf
    report = PreflightReport(speed=speed, amplitude=amplitude, period_s=float(period))
    held = _held(hold)
    n = sweep_rate(period)
    phases = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    base = np.array([held[j] for j in JOINTS], float)

    def full(amp):
        qp, dqp, ddqp = _m.pattern_path(pattern, phases, amp)
        q = np.tile(base, (n, 1))
        dq = np.zeros_like(q)
        ddq = np.zeros_like(q)
        q[:, index], dq[:, index], ddq[:, index] = qp, dqp, ddqp
        return q, dq, ddq

    q, dq, ddq = full(amplitude)
    # position limits
    lo, hi = nao.position_limits(JOINTS)
    for k, j in enumerate(JOINTS):
        if k not in index:
            continue
        qmin, qmax = float(q[:, k].min()), float(q[:, k].max())
        inside = qmin >= lo[k] - 1e-9 and qmax <= hi[k] + 1e-9
        report.position[j] = {"min": qmin, "max": qmax, "lower": lo[k], "upper": hi[k], "ok": inside}
        if not inside:
            report.problems.append(
                f"position: {j} reaches {math.degrees(qmin):.1f}..{math.degrees(qmax):.1f} deg at amplitude "
                f"x{amplitude:g}; NAO's limits are {math.degrees(lo[k]):.1f}..{math.degrees(hi[k]):.1f} deg")
    if arms is None:
        arms = make_arms(drumsticks=drumsticks)
    limits = arms.limits()
    info = _m.speed_limits(q, dq, ddq, pattern.fundamental, limits, arms, JOINTS)
    vmax = np.asarray(limits["velocity"], float)
    peak = np.max(np.abs(w * dq), axis=0)
    for k in index:
        j = JOINTS[k]
        report.velocity[j] = {"peak_rad_s": float(peak[k]), "limit_rad_s": float(vmax[k]),
                              "ok": bool(peak[k] <= vmax[k])}
    report.velocity["speed_factor"] = info["velocity_speed_factor"]
    report.velocity["limiting_joint"] = info["velocity_limiting_joint"]
    if speed > info["velocity_speed_factor"]:
        j = info["velocity_limiting_joint"]
        k = JOINTS.index(j)
        report.problems.append(
            f"velocity: {j} needs {peak[k]:.2f} rad/s at speed x{speed:g}; NAO's limit is {vmax[k]:.2f} rad/s "
            f"(the pattern reaches it at speed x{info['velocity_speed_factor']:.2f})")
    report.effort = {"speed_factor": info["effort_speed_factor"], "limiting_joint": info["effort_limiting_joint"],
                     "static_effort_ratio": info["static_effort_ratio"],
                     "ok": bool(speed <= info["effort_speed_factor"])}
    if not report.effort["ok"]:
        report.problems.append(
            f"effort: {info['effort_limiting_joint']} needs more torque than NAO has beyond speed "
            f"x{info['effort_speed_factor']:.2f} (asked x{speed:g})")
    if collisions:
        times = phases / w if w > 0 else np.zeros(n)
        stages = {}
        merged: dict[tuple, dict] = {}
        for stage in RAMP_STAGES:
            qs = full(amplitude * stage)[0] if stage != 1.0 else q
            sec = self_collisions(arms, qs, times, drumsticks)
            stages[f"{stage:g}"] = sec["any"]
            for p in sec["pairs"]:
                key = tuple(p["bodies"])
                if key not in merged or stage == 1.0:
                    merged[key] = dict(p, amplitude_stage=stage)
        pairs = sorted(merged.values(), key=lambda p: (p["first_s"], p["bodies"]))
        report.self_collision = {"checked": True, "samples": int(n * len(RAMP_STAGES)), "samples_per_period": n,
                                 "drumsticks": bool(drumsticks), "any": bool(pairs), "pairs": pairs,
                                 "amplitude_stages": stages, "checked_pairs": len(collision_pairs(drumsticks))}
        for p in pairs:
            stage = p["amplitude_stage"]
            at = "" if stage == 1.0 else f" (at x{stage:g} of the amplitude, on the ramp)"
            report.problems.append(f"self-collision: {_pair_text(p)} into the {period:.2f} s period{at}")
    else:
        report.self_collision = {"checked": False}
    return report


def move_collisions(arms, start, target, joints, hold, samples: int = 50, duration: float = 1.0) -> dict:
    """Self-collision sweep of the straight joint-space move from ``start`` to ``target`` (dicts
    joint -> rad over ``joints``; the other arm joints at ``hold``); times in s of ``duration``."""
    from .sim.simulate import JOINTS

    held = _held(hold)
    a = np.array([start.get(j, held[j]) for j in JOINTS], float)
    b = np.array([target.get(j, held[j]) for j in JOINTS], float)
    s = np.linspace(0.0, 1.0, samples)
    q = a[None, :] + s[:, None] * (b - a)[None, :]
    return self_collisions(arms, q, s * duration)


def learned_pattern_sweep(pattern) -> dict | None:
    """The self-collision sweep ``pcpg learn`` runs on a learned pattern (speed and amplitude 1,
    drumsticks in the hands, the other joints at the default pose); None when the pattern's
    channels are not NAO arm joints or dartpy is missing (nothing to check with)."""
    from .errors import SimulationError

    if not pattern.channel_names or any(n not in nao.JOINT_NAMES for n in pattern.channel_names):
        return None
    try:
        return check(pattern, 1.0, 1.0, drumsticks=True).self_collision
    except SimulationError:
        return None


def learned_pattern_warning(section: dict | None) -> list[str]:
    """Warning lines for a learned pattern whose sweep found touching pairs (else [])."""
    if not section or not section.get("any"):
        return []
    lines = [f"warning      the learned pattern self-collides ({len(section['pairs'])} body pairs touch; "
             "pcpg run-nao would refuse it):"]
    lines += [f"               {line}" for line in collision_lines(section)]
    if any(any(b.endswith("Stick") for b in p["bodies"]) for p in section["pairs"]):
        lines.append("               (pairs with a Stick touch only with drumsticks in the hands)")
    return lines
