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
from .errors import one_line

__all__ = ["PreflightReport", "Feasibility", "check", "feasibility", "fit_to_limits", "self_collisions",
           "collision_pairs", "sweep_rate"]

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
    from .errors import SimulationError
    from .sim import metrics as _m
    from .sim.simulate import JOINTS, MAX_PERIOD, _channel_index, make_arms

    index = _channel_index(pattern)
    speed = float(speed)
    amplitude = float(amplitude)
    w = pattern.fundamental * speed
    period = 2 * math.pi / w if w > 0 else math.inf
    if not period <= MAX_PERIOD:  # the sweep is sized by the period: refuse before allocating
        raise SimulationError(f"pre-flight check: the pattern's cycle lasts {period:.3g} s at speed x{speed:g}; "
                              f"at most {MAX_PERIOD:g} s can be checked (and played): raise the speed or give a "
                              f"faster pattern")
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
            below, above = lo[k] - qmin, qmax - hi[k]
            side, past, limit = ("upper", above, hi[k]) if above >= below else ("lower", below, lo[k])
            report.problems.append(
                f"position: {j} passes NAO's {side} limit {math.degrees(limit):.1f} deg by {_angle_text(past)} at "
                f"amplitude x{amplitude:g} (it reaches {math.degrees(qmin):.1f}..{math.degrees(qmax):.1f} deg; "
                f"limits {math.degrees(lo[k]):.1f}..{math.degrees(hi[k]):.1f} deg)")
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


def _angle_text(rad: float) -> str:
    """An angle in degrees with the digits that keep it from reading as 0 (0.04 deg, 0.7 deg, 12 deg)."""
    d = abs(math.degrees(rad))
    return f"{d:.2f} deg" if d < 0.1 else f"{d:.1f} deg" if d < 10 else f"{d:.0f} deg"


#: Largest amplitude and speed factors :func:`feasibility` looks for (beyond: "or more").
MAX_FACTOR = 10.0
#: Bisection steps of the largest amplitude that passes the effort and self-collision checks.
BISECTION_STEPS = 6
#: :func:`fit_to_limits` scales into the limits with this margin (a share of the excursion).
FIT_MARGIN = 0.01


@dataclass
class Feasibility:
    """What :func:`feasibility` found: the pre-flight report at speed and amplitude 1 and the
    largest factors that pass. ``max_amplitude``: the largest amplitude scale that passes at
    speed 1 (0 when none does: the start pose itself is outside a limit or self-collides);
    ``max_speed``: the largest speed factor that passes at amplitude 1 (None when amplitude 1
    fails whatever the speed: a position limit or a self-collision)."""

    report: PreflightReport
    max_amplitude: float
    max_speed: float | None
    amplitude_limited_by: str
    speed_limited_by: str

    @property
    def ok(self) -> bool:
        return self.report.ok

    def to_dict(self) -> dict:
        return _finite({"ok": self.ok, "max_amplitude": self.max_amplitude, "max_speed": self.max_speed,
                        "amplitude_limited_by": self.amplitude_limited_by,
                        "speed_limited_by": self.speed_limited_by, "problems": list(self.report.problems)})

    def lines(self, what: str = "as learned") -> list[str]:
        """:meth:`line` and, when body pairs touch, one line a pair (what ``pcpg learn`` prints)."""
        out = [self.line(what)]
        contact = self.report.self_collision
        if contact.get("any"):
            out += [f"  touching: {line}" for line in collision_lines(contact)]
            if any(any(b.endswith("Stick") for b in p["bodies"]) for p in contact["pairs"]):
                out.append("  (pairs with a Stick touch only with drumsticks in the hands)")
        return out

    def line(self, what: str = "as learned") -> str:
        """One line: whether pcpg run-nao's pre-flight passes, and the factors that would."""
        amp = (f"amplitude x{self.max_amplitude:.2f}" if self.max_amplitude < MAX_FACTOR
               else f"amplitude x{MAX_FACTOR:g} or more")
        speed = ("" if self.max_speed is None else f"speed x{self.max_speed:.2f}" if self.max_speed < MAX_FACTOR
                 else f"speed x{MAX_FACTOR:g} or more")
        if self.ok:
            return (f"robot: passes pcpg run-nao's pre-flight check {what} (limits, velocity, effort, "
                    f"self-collision); it would pass up to {amp} ({self.amplitude_limited_by}) or {speed} "
                    f"({self.speed_limited_by})")
        first = self.report.problems[0]
        more = len(self.report.problems) - 1
        fix = (f"it passes at amplitude x{self.max_amplitude:.2f} or below ({self.amplitude_limited_by}): "
               f"pcpg run-nao --amplitude {math.floor(100 * self.max_amplitude) / 100:.2f}, or learn with "
               f"--fit-limits" if self.max_amplitude > 0 else "no amplitude passes: the start pose itself fails")
        if self.max_speed is not None and self.max_speed < 1:
            fix += f"; at amplitude x1 it passes up to speed x{self.max_speed:.2f} ({self.speed_limited_by})"
        return (f"warning: pcpg run-nao would refuse this pattern: {first}"
                + (f" (+{more} more)" if more else "") + f"; {fix}")


def _joint_bounds(pattern) -> list[tuple[float, str]]:
    """Per channel of ``pattern``: the largest amplitude scale its position and velocity limits
    allow at speed 1, and which limit (``"upper position limit"``...). Exact: both grow linearly
    with the amplitude about the offset. ``MAX_FACTOR`` when none is reached within it; 0 when the
    offset itself is outside a limit (no scale helps)."""
    from .sim import metrics as _m

    phases = np.linspace(0.0, 2 * math.pi, sweep_rate(pattern.period), endpoint=False)
    q, dq, _ = _m.pattern_path(pattern, phases, 1.0)
    out = []
    for i, name in enumerate(pattern.channel_names):
        j = nao.joint(name)
        off = float(pattern.offsets[i])
        up, down = float(q[:, i].max()) - off, off - float(q[:, i].min())
        vpeak = float(np.max(np.abs(pattern.fundamental * dq[:, i])))
        best, why = MAX_FACTOR, ""
        for room, ex, what in ((j.upper - off, up, "upper position limit"), (off - j.lower, down, "lower position limit"),
                               (j.velocity, vpeak, "velocity limit")):
            if ex > 1e-12 and max(room, 0.0) / ex < best:
                best, why = max(room, 0.0) / ex, what
        out.append((best, why))
    return out


def feasibility(pattern, *, drumsticks: bool = True, hold=None) -> Feasibility:
    """The pre-flight check of ``pattern`` at speed and amplitude 1, with the largest amplitude
    scale (at speed 1) and speed factor (at amplitude 1) that pass it.

    The position and velocity bounds of the amplitude are exact (both scale with it); the effort
    limit and the self-collision sweep are then checked at that bound and, if they fail there,
    the largest passing amplitude is found by bisection (:data:`BISECTION_STEPS` checks). The
    speed factor is the lower of the velocity and effort speed factors at amplitude 1, or None
    when amplitude 1 fails at any speed. About 1.5 s; up to 10 s for a pattern that self-collides
    (the sweep is repeated while bisecting).
    """
    from .sim.simulate import make_arms

    arms = make_arms(drumsticks=drumsticks)
    rep = check(pattern, 1.0, 1.0, drumsticks=drumsticks, hold=hold, arms=arms)
    bounds = _joint_bounds(pattern)
    k = int(np.argmin([b for b, _ in bounds])) if bounds else -1
    bound, why = (bounds[k][0], f"{pattern.channel_names[k]} at its {bounds[k][1]}") if k >= 0 and bounds[k][1] \
        else (MAX_FACTOR, "no limit within x10")

    def failing(a: float, collisions: bool) -> list[str]:
        return check(pattern, 1.0, a, drumsticks=drumsticks, hold=hold, arms=arms, collisions=collisions).problems

    def largest(hi_a: float, collisions: bool, steps: int) -> tuple[float, list[str]]:
        """The largest amplitude in [0, hi_a] that passes (bisection), and what fails beyond it."""
        problems = failing(hi_a * (1 - 1e-9), collisions)
        if not problems:
            return hi_a, []
        lo_a = 0.0
        if failing(0.0, collisions):
            return 0.0, problems
        for _ in range(steps):
            mid = 0.5 * (lo_a + hi_a)
            found = failing(mid, collisions)
            if found:
                hi_a, problems = mid, found
            else:
                lo_a = mid
        return lo_a, problems

    # the effort limit first (cheap, no sweep, to 1/4096 of the bound), then the self-collision sweep
    a_max, problems = largest(bound, False, 2 * BISECTION_STEPS)
    a_max, contact = largest(a_max, True, BISECTION_STEPS)
    problems = contact or problems
    if problems:
        why = one_line(problems[0].split(" at ")[0].split(" into ")[0].split(" needs ")[0])
    position_or_contact = any(p.startswith(("position:", "self-collision:")) for p in rep.problems)
    if position_or_contact:
        s_max, s_why = None, "a position limit or a self-collision at amplitude x1"
    else:
        v, e = rep.velocity.get("speed_factor", math.inf), rep.effort.get("speed_factor", math.inf)
        s_max = float(min(v, e, MAX_FACTOR))
        s_why = ("no limit within x10" if s_max >= MAX_FACTOR else
                 f"{rep.velocity.get('limiting_joint')} at its velocity limit" if v <= e else
                 f"{rep.effort.get('limiting_joint')} at its effort limit")
    return Feasibility(rep, float(min(a_max, MAX_FACTOR)), s_max, why, s_why)


def fit_to_limits(pattern, feasible: Feasibility | None = None, *, drumsticks: bool = True, hold=None):
    """``pattern`` scaled into NAO's limits at speed 1: each joint that passes a position or
    velocity limit is scaled about its offset just into it (:data:`FIT_MARGIN`), the others kept
    as learned; if the effort or self-collision check still fails, every joint is scaled by the
    largest amplitude that passes. Returns ``(pattern, record)``: the record (also in the new
    pattern's provenance as ``fit_limits``) gives each joint's scale and why; ``(pattern, None)``
    when it already passes."""
    feasible = feasible or feasibility(pattern, drumsticks=drumsticks, hold=hold)
    if feasible.ok:
        return pattern, None
    scale = np.ones(pattern.n_channels)
    why = {}
    for i, (bound, what) in enumerate(_joint_bounds(pattern)):
        if 0.0 < bound < 1.0:  # past a limit (an offset outside one cannot be scaled in)
            scale[i], why[pattern.channel_names[i]] = (1 - FIT_MARGIN) * bound, what
    fitted = _scaled(pattern, scale)
    rest = feasibility(fitted, drumsticks=drumsticks, hold=hold)
    if not rest.ok:
        scale *= (1 - FIT_MARGIN) * rest.max_amplitude
        for name in pattern.channel_names:
            why.setdefault(name, rest.amplitude_limited_by)
    record = {"scale": {n: float(s) for n, s in zip(pattern.channel_names, scale) if s < 1.0},
              "why": why, "before": list(feasible.report.problems)}
    prov = dict(pattern.provenance) if isinstance(pattern.provenance, dict) else {"description": pattern.provenance}
    prov["fit_limits"] = record
    return _scaled(pattern, scale, prov), record


def _scaled(pattern, scale, provenance=None):
    """``pattern`` with each channel's oscillating part scaled by ``scale`` (C,) about its offset."""
    from .pattern import Pattern

    return Pattern.from_components(pattern.fundamental, {
        n: (float(pattern.offsets[i]), [(k, a * scale[i], ph) for k, a, ph in pattern.components(i)])
        for i, n in enumerate(pattern.channel_names)}, provenance)
