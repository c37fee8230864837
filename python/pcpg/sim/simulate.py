"""Play a learned Pattern on the simulated NAO arms and measure how well the robot did it.

Control loop (one iteration per ``dt``, 1 kHz by default)::

    generator.step()                          -> q_des, qd_des, qdd_des   (pattern joints)
    servo: tau = sat(M (qdd + Kp e + Kd ed) + C)                          (all 10 arm joints)
    DART world step                           -> q, qd; stick/pad contacts -> hits

Joints the pattern does not drive hold :data:`pcpg.sim.model.DEFAULT_POSE`.
"""

from __future__ import annotations

import json
import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import nao
from ..errors import SimulationError
from . import metrics as _m
from .model import DEFAULT_POSE, STICK_TIP_RADIUS
from .servo import ComputedTorqueServo

__all__ = ["Impulse", "DrumPad", "SimulationResult", "simulate", "hold_pose", "place_pad", "make_arms"]

JOINTS = nao.JOINT_NAMES


@dataclass(frozen=True)
class Impulse:
    """An external push: ``force`` (N, world frame) on ``body`` at ``point`` (m, body frame;
    ``None`` = the body's centre of mass), from ``start`` (s, playback time) for ``duration``
    (s). The impulse is ``force * duration`` (N s)."""

    body: str = "LForeArm"
    force: tuple[float, float, float] = (0.0, 0.0, 20.0)
    start: float = 1.0
    duration: float = 0.02
    point: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class DrumPad:
    """A static box pad: centre and size (m, world = torso frame), and the phases (rad) of the
    pattern at which each stick's commanded tip path descends through the pad's top
    (``hit_phase = (left phases, right phases)``; usually one phase per stick and cycle)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    hit_phase: tuple[tuple[float, ...], tuple[float, ...]]
    strike_depth: float
    roll: float = 0.0  # rad about the world x axis: the surface rises toward +y if > 0

    @property
    def top(self) -> float:
        """Height (m) of the top surface above the pad's centre line."""
        return self.center[2] + 0.5 * self.size[2] / math.cos(self.roll)

    def surface_height(self, y):
        """Height (m) of the top surface at lateral position ``y`` (m)."""
        return self.top + math.tan(self.roll) * (np.asarray(y, float) - self.center[1])

    def corners(self):
        """(8, 3) world corners of the pad (for pictures)."""
        sx, sy, sz = 0.5 * np.asarray(self.size)
        local = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
        c, s = math.cos(self.roll), math.sin(self.roll)
        R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        return local @ R.T + np.asarray(self.center)


def make_arms(dt=0.001, drumsticks=False):
    """The DART NAO arms (adapter object); raises SimulationError without dartpy."""
    from ._dart import DartArms

    return DartArms(dt=dt, drumsticks=drumsticks, joint_names=JOINTS)


def _held_pose(hold=None):
    pose = dict(DEFAULT_POSE)
    if hold:
        pose.update(hold)
    return pose


def _full_path(pattern, phases, amplitude, index, hold=None):
    """Pattern path expanded to all 10 joints (held joints at DEFAULT_POSE or ``hold``)."""
    q_p, dq_p, ddq_p = _m.pattern_path(pattern, phases, amplitude)
    n = phases.size
    held = _held_pose(hold)
    q = np.tile([held[j] for j in JOINTS], (n, 1))
    dq = np.zeros((n, len(JOINTS)))
    ddq = np.zeros((n, len(JOINTS)))
    q[:, index] = q_p
    dq[:, index] = dq_p
    ddq[:, index] = ddq_p
    return q, dq, ddq


def place_pad(pattern, arms, amplitude=1.0, strike_depth=0.01, samples=720, index=None, hold=None,
              min_travel=0.02):
    """Place the drum pad from the pattern's own stick-tip path.

    Sticks whose tip travels up and down by at least ``min_travel`` (m) over a cycle drum; the
    pad's top is ``strike_depth`` (m) above the higher of their lowest tip points (so each of
    them reaches it and strikes ``strike_depth`` deep into its commanded path); the pad is
    centred between their lowest points and is wide enough for them (10 cm more). Joints outside
    the pattern are at DEFAULT_POSE, updated by ``hold``. Raises SimulationError if no stick
    drums.
    """
    if index is None:
        index = _channel_index(pattern)
    phases = np.linspace(0.0, 2 * math.pi, samples, endpoint=False)
    q, _, _ = _full_path(pattern, phases, amplitude, index, hold)
    tips = np.empty((samples, 2, 3))
    for i in range(samples):
        arms.set_state(q[i])
        tips[i] = arms.stick_tips()
    bottom = tips[:, :, 2] - STICK_TIP_RADIUS  # (samples, 2)
    low = np.argmin(bottom, axis=0)
    # sticks that drum: their tips travel up and down; a held stick does not place the pad
    travel = np.ptp(bottom, axis=0)
    drums = [k for k in range(2) if travel[k] >= min_travel]
    if not drums:
        raise SimulationError(
            f"drum scene: no stick tip moves up and down by {100 * min_travel:.0f} cm or more over "
            f"a cycle of this pattern (travel left {100 * travel[0]:.1f} cm, right "
            f"{100 * travel[1]:.1f} cm); nothing would strike a pad")
    lows = np.array([tips[low[k], k] for k in drums])
    depth_lows = np.array([bottom[low[k], k] for k in drums])
    thickness = 0.03
    cy = float(np.mean(lows[:, 1]))
    cx = float(np.mean(lows[:, 0]))
    roll = 0.0
    if len(drums) == 2 and abs(lows[0, 1] - lows[1, 1]) > 1e-3:
        # the surface passes strike_depth above both sticks' lowest points: a slightly turned
        # pad, so that an asymmetric pattern does not drive one stick deep into it
        roll = math.atan((depth_lows[0] - depth_lows[1]) / (lows[0, 1] - lows[1, 1]))
    top = float(np.mean(depth_lows)) + strike_depth  # surface height at y = cy
    c, sn = math.cos(roll), math.sin(roll)
    width = float(np.ptp(lows[:, 1]) / max(c, 1e-6) + 0.10)
    size = (float(np.ptp(lows[:, 0]) + 0.10), width, thickness)
    # centre half a thickness below the surface point above (cx, cy), along the surface normal
    center = (cx, cy + 0.5 * thickness * sn, top - 0.5 * thickness * c)
    pad0 = DrumPad(center, size, ((), ()), float(strike_depth), float(roll))
    # phases at which each commanded tip path descends through the pad's surface (a pattern may
    # strike more than once per cycle)
    hit_phase = []
    step = 2 * math.pi / samples
    for k in range(2):
        if k not in drums:
            hit_phase.append(())
            continue
        gap = bottom[:, k] - pad0.surface_height(tips[:, k, 1])
        above = gap > 0
        starts = np.nonzero(~above & np.roll(above, 1))[0]  # above at i-1, at/below at i
        phs = []
        for i in starts:
            g0, g1 = gap[i - 1], gap[i]
            frac = g0 / (g0 - g1) if g0 != g1 else 1.0
            phs.append(float((phases[i - 1] + frac * step) % (2 * math.pi)))
        hit_phase.append(tuple(sorted(phs)))
    return DrumPad(center, size, (hit_phase[0], hit_phase[1]), float(strike_depth), float(roll))



def _advance(gen, n):
    """Run the generator ``n`` steps on its own (its commands settle)."""
    if n <= 0:
        return
    if hasattr(gen, "run"):
        gen.run(n)
    else:
        for _ in range(n):
            gen.step()


#: Most positions :func:`_clear_of_pad` tries over one period (a slow pattern is searched with
#: coarser steps instead of period / dt kinematics evaluations).
_CLEAR_SAMPLES = 2000


def _clear_of_pad(gen, arms, index, hold, pad, period, dt, margin=0.005):
    """Advance the generator until its command holds both stick tips above the pad, so that
    playback does not start with a stick inside the pad (at most one period, looked at in at
    most :data:`_CLEAR_SAMPLES` places: a slow pattern's phase is moved along the cycle with
    ``perturb`` instead of being stepped through period / dt steps)."""
    held = _held_pose(hold)
    q = np.array([held[j] for j in JOINTS], float)
    steps = period / dt if math.isfinite(period / dt) else float("inf")
    if steps > _CLEAR_SAMPLES and hasattr(gen, "perturb"):
        looks = _CLEAR_SAMPLES

        def advance():
            gen.perturb(2 * math.pi / _CLEAR_SAMPLES)
    else:
        looks = int(min(steps, _CLEAR_SAMPLES))

        def advance():
            _advance(gen, 1)
    for k in range(looks + 1):
        q[index] = gen.position
        arms.set_state(q)
        tips = arms.stick_tips()
        over = np.all(np.abs(tips[:, :2] - np.asarray(pad.center[:2])) <= 0.5 * np.asarray(pad.size[:2]) + 0.02,
                      axis=1)  # tips above the pad's footprint
        if np.all((tips[:, 2] - STICK_TIP_RADIUS > pad.surface_height(tips[:, 1]) + margin) | ~over):
            return
        if k < looks:
            advance()


#: Bounds of :func:`simulate`'s arguments (documented in docs/simulation.md).
MIN_DT, MAX_DT = 1e-4, 0.01
#: Most control steps of one simulation (10 minutes at 1 kHz; about 300 MB of recorded arrays).
MAX_STEPS = 600_000
#: Fewest control steps of one simulation.
MIN_STEPS = 10
MAX_SPEED = 100.0
MAX_AMPLITUDE = 100.0
MAX_STRIKE_DEPTH = 0.1
MAX_WARMUP = 60.0
#: Largest external force (N) and push duration (s) of a perturbation.
MAX_FORCE, MAX_PUSH = 1000.0, 10.0
#: Longest period (s) of the played cycle (the pattern's period / speed). The checks around a
#: simulation (the pre-flight sweep, placing the pad, the metrics per cycle) look at a whole
#: cycle, sampled by time; a slower pattern (the learner's band ends at 6.7 s) is refused before
#: anything is sized by its period.
MAX_PERIOD = 60.0
#: Largest commanded joint angle (rad, absolute) a pattern may reach over its cycle at the
#: requested amplitude; the held joints obey the same bound (``hold``).
MAX_ANGLE = 2 * math.pi
#: A joint angle (rad) or velocity (rad/s) beyond these means the physics diverged.
DIVERGED_ANGLE, DIVERGED_VELOCITY = 4 * math.pi, 1e4


def _real(name, value, low, high, unit="", open_low=False) -> float:
    """``value`` as a float in [low, high] (or (low, high]); SimulationError naming it otherwise."""
    try:
        if isinstance(value, (bool, np.bool_)):
            raise TypeError
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise SimulationError(f"{name} must be a number, got {value!r}") from None
    unit = f" {unit}" if unit else ""
    if not math.isfinite(x) or x > high or x < low or (open_low and x == low):
        rng = f"({low:g}, {high:g}]" if open_low else f"[{low:g}, {high:g}]"
        raise SimulationError(f"{name} must be in {rng}{unit}, got {value!r}")
    return x


def _check_impulse(p) -> None:
    try:
        force = np.asarray(p.force, dtype=float)
    except (TypeError, ValueError):
        raise SimulationError(f"perturbation force must be three numbers (N), got {p.force!r}") from None
    if force.shape != (3,) or not np.all(np.isfinite(force)) or np.linalg.norm(force) > MAX_FORCE:
        raise SimulationError(f"perturbation force must be three finite numbers of at most {MAX_FORCE:g} N "
                              f"in all, got {p.force!r}")
    _real("perturbation start", p.start, 0.0, MAX_STEPS * MAX_DT, "s")
    _real("perturbation duration", p.duration, 0.0, MAX_PUSH, "s", open_low=True)
    if p.point is not None:
        point = np.asarray(p.point, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)) or np.max(np.abs(point)) > 1.0:
            raise SimulationError(f"perturbation point must be three finite numbers within 1 m, got {p.point!r}")


def _dataclass_arg(what: str, value, cls, article: str):
    """``value`` as a ``cls`` (a dataclass), from a dict of its fields, or None; SimulationError
    naming a field it does not have or a value of another type."""
    if isinstance(value, dict):
        fields = tuple(cls.__dataclass_fields__)
        unknown = [k for k in value if k not in fields]
        if unknown:
            raise SimulationError(f"{what}: unknown field{'s' if len(unknown) > 1 else ''} "
                                  f"{', '.join(map(repr, unknown))}; {article} has {', '.join(fields)}")
        try:
            value = cls(**value)
        except TypeError as exc:
            raise SimulationError(f"{what}: {exc}") from None
    if value is not None and not isinstance(value, cls):
        raise SimulationError(f"{what} must be {article}, a dict of its fields, or None, got {type(value).__name__}")
    return value


def _impulse(perturbation):
    """``perturbation`` as an :class:`Impulse` (or None)."""
    return _dataclass_arg("perturbation", perturbation, Impulse, "an Impulse")


def _gains(gains):
    """``gains`` as a :class:`ServoGains` (or None for the default)."""
    from .servo import ServoGains

    return _dataclass_arg("gains", gains, ServoGains, "a ServoGains")


def _check_path(pattern, amplitude, speed, index, samples=360):
    """SimulationError unless the pattern's commanded path over a cycle (at ``amplitude``) stays
    finite and within :data:`MAX_ANGLE`, with finite velocities and accelerations at ``speed``:
    a joint commanded to 1e308 rad cannot be tracked, and its errors would not be numbers."""
    phases = np.linspace(0.0, 2 * math.pi, samples, endpoint=False)
    with np.errstate(over="ignore", invalid="ignore"):
        q, dq, ddq = _m.pattern_path(pattern, phases, amplitude)
        w = pattern.fundamental * speed
        finite = np.isfinite(q) & np.isfinite(w * dq) & np.isfinite(w * w * ddq)
    bad = ~finite | (np.abs(np.where(finite, q, 0.0)) > MAX_ANGLE)
    if bad.any():
        c = int(np.flatnonzero(bad.any(axis=0))[0])
        name = pattern.channel_names[c]
        peak = float(np.max(np.abs(q[:, c]))) if np.all(np.isfinite(q[:, c])) else float("inf")
        amp = float(np.broadcast_to(np.asarray(amplitude, float), (pattern.n_channels,))[c])
        what = (f"is commanded to {peak:.4g} rad" if not peak <= MAX_ANGLE else
                f"has a velocity or acceleration that is not finite at speed x{speed:g}")
        raise SimulationError(
            f"the pattern's channel {name} {what} (offset {float(pattern.offsets[c]):.4g} rad, amplitude x{amp:g}): "
            f"the simulator plays joint angles that are finite and within +-{MAX_ANGLE:.4g} rad, with finite "
            "velocities and accelerations")


def _check_diverged(q, qd, tau) -> None:
    """SimulationError when the physics blew up (non-finite or absurd joint angles or velocities)."""
    bad_q = ~np.isfinite(q) | (np.abs(q) > DIVERGED_ANGLE)
    bad_v = ~np.isfinite(qd) | (np.abs(qd) > DIVERGED_VELOCITY)
    bad = np.any(bad_q | bad_v, axis=1)
    if np.any(bad) or not np.all(np.isfinite(tau)):
        i = int(np.argmax(bad)) if np.any(bad) else 0
        raise SimulationError(
            f"the simulation diverged (joint angles or velocities beyond {DIVERGED_ANGLE:.3g} rad / "
            f"{DIVERGED_VELOCITY:g} rad/s or not finite from step {i}); a push too strong or a pattern too fast")


def _finite_metrics(x):
    """Metrics with every non-finite number replaced by None (undefined: no hit to time, say)."""
    if isinstance(x, dict):
        return {k: _finite_metrics(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite_metrics(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def _channel_index(pattern):
    names = tuple(pattern.channel_names)
    unknown = [n for n in names if n not in JOINTS]
    if unknown:
        raise SimulationError(
            f"pattern channels {unknown} are not NAO arm joints; the simulator drives {', '.join(JOINTS)}")
    return np.array([JOINTS.index(n) for n in names], dtype=int)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


@dataclass
class SimulationResult:
    """What a simulation produced.

    Attributes
    ----------
    time : (n,) array
        Time (s) of each control step.
    phase : (n,) array
        Generator phase (rad, in [0, 2 pi)).
    joint_names : tuple of str
        The 10 arm joints, column order of the (n, 10) arrays.
    desired, actual : (n, 10) arrays
        Commanded (generator or held pose) and simulated joint angles (rad).
    desired_velocity, velocity : (n, 10) arrays
        Commanded and simulated joint velocities (rad/s).
    torque : (n, 10) array
        Applied joint torques (N m), after saturation.
    saturated : (n, 10) bool array
        The servo clipped the torque of that joint at that step.
    contacts : (n, 3) bool array
        Pad contact of the left stick, right stick and any other robot body found in the world
        step that starts at ``time[i]`` (hits are time-stamped ``time[i] + dt``).
    hits : dict
        ``{"left": array of hit times (s), "right": ...}``.
    frames : (F, 2, P, 3) array
        World points of both arms' chains (shoulder, elbow, wrist, hand, stick tip) at
        ``frame_times`` (F,), for pictures.
    pad : DrumPad or None
    metrics : dict
        See :func:`simulate` and docs/simulation.md.
    config : dict
        The arguments of the run.
    """

    time: np.ndarray
    phase: np.ndarray
    joint_names: tuple
    desired: np.ndarray
    actual: np.ndarray
    desired_velocity: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray
    saturated: np.ndarray
    contacts: np.ndarray
    hits: dict
    frames: np.ndarray
    frame_times: np.ndarray
    frame_contacts: np.ndarray
    pad: DrumPad | None
    metrics: dict
    config: dict = field(default_factory=dict)

    def save(self, directory, gif=True, stills=3, plots=True):
        """Write metrics.json, trajectories.npz, trajectories.csv, tracking.png (desired vs
        actual per joint), torques.png (torques and effort limits), robot.gif (front and side views) and ``stills`` PNG stills to
        ``directory`` (created). Return a dict of the written paths."""
        from . import render

        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        out = {}
        from .. import _files  # every file atomically; a symlink or device in the folder is refused

        p = d / "metrics.json"
        _files.write_text(p, json.dumps(_jsonable({"metrics": self.metrics, "config": self.config}), indent=2))
        out["metrics"] = p
        p = d / "trajectories.npz"
        arrays = dict(
            time=self.time, phase=self.phase, joint_names=np.array(self.joint_names),
            desired=self.desired, actual=self.actual, desired_velocity=self.desired_velocity,
            velocity=self.velocity, torque=self.torque, saturated=self.saturated,
            contacts=self.contacts, hits_left=np.asarray(self.hits["left"]),
            hits_right=np.asarray(self.hits["right"]))
        _files.write_with(p, lambda fh: np.savez_compressed(fh, **arrays))
        out["npz"] = p
        p = d / "trajectories.csv"
        cols = ["time", "phase"]
        cols += [f"{j}_desired" for j in self.joint_names] + [f"{j}_actual" for j in self.joint_names]
        cols += [f"{j}_torque" for j in self.joint_names] + ["contact_left", "contact_right", "contact_other"]
        data = np.column_stack([self.time, self.phase, self.desired, self.actual, self.torque,
                                self.contacts.astype(float)])
        _files.write_with(p, lambda fh: np.savetxt(fh, data, delimiter=",", header=",".join(cols), comments="",
                                                   fmt="%.6g"))
        out["csv"] = p
        if plots:
            out["tracking"] = render.plot_tracking(self, d / "tracking.png")
            out["torques"] = render.plot_torques(self, d / "torques.png")
        if gif:
            out["gif"] = render.animate(self, d / "robot.gif")
        if stills:
            out["stills"] = render.stills(self, d, count=stills)
        return out


def _run(arms, servo, gen, index, held, duration, dt, fps, debounce, perturbation, contacts_on):
    """The control loop; returns the recorded arrays (see SimulationResult)."""
    q_des = np.array([held[j] for j in JOINTS], float)
    qd_des = np.zeros(len(JOINTS))
    qdd_des = np.zeros(len(JOINTS))
    n = int(round(duration / dt))
    J = len(JOINTS)
    T = np.empty(n)
    PH = np.empty(n)
    QD = np.empty((n, J))
    Q = np.empty((n, J))
    VD = np.empty((n, J))
    V = np.empty((n, J))
    TAU = np.empty((n, J))
    RAW = np.empty((n, J))
    CON = np.zeros((n, 3), bool)
    frame_every = max(1, int(round(1.0 / (fps * dt))))
    frames, frame_times, frame_contacts = [], [], []
    detectors = (_m.HitDetector(debounce), _m.HitDetector(debounce))

    index = np.asarray(index, dtype=int)
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        index = slice(int(index[0]), int(index[0]) + index.size)  # contiguous: cheaper to assign

    def command():
        pos = gen.step()  # pcpg.PatternGenerator.step returns the position
        q_des[index] = gen.position if pos is None else pos
        qd_des[index] = gen.velocity
        qdd_des[index] = gen.acceleration

    command()
    q0, qd0, _ = servo.reference(q_des, qd_des, qdd_des)
    arms.set_state(np.clip(q0, servo.lower, servo.upper), qd0)
    t0 = 0.0  # playback time: 0 when the robot joins the generator

    imp_start = imp_end = None
    if perturbation is not None:
        imp_start = perturbation.start
        imp_end = perturbation.start + perturbation.duration
    pushing = False
    effort = servo.effort
    inverse_dynamics, mass_matrix = arms.inverse_dynamics, arms.mass_matrix

    last = (False, False, False)
    cpu0 = _time.process_time()
    wall0 = _time.perf_counter()
    for i in range(n):
        t = t0 + i * dt
        q = arms.positions()
        qd = arms.velocities()
        T[i] = t
        PH[i] = gen.phase
        QD[i] = q_des
        VD[i] = qd_des
        Q[i] = q
        V[i] = qd
        if i % frame_every == 0:
            frames.append(arms.skeleton_points())
            frame_times.append(t)
            frame_contacts.append(CON[i - 1] if i else CON[0])
        q_ref, qd_ref, qdd_ref = servo.reference(q_des, qd_des, qdd_des)
        tau, raw = servo.torque(q, qd, q_ref, qd_ref, qdd_ref, inverse_dynamics, mass_matrix)
        TAU[i] = tau
        RAW[i] = raw
        arms.set_torques(tau)
        if imp_start is not None:
            on = imp_start <= t < imp_end
            if on and not pushing:
                arms.set_external_force(perturbation.body, perturbation.force, perturbation.point)
            elif pushing and not on:
                arms.clear_external_force()
            pushing = on
        arms.step()
        if contacts_on:
            c = arms.contacts()
            if c != last:  # the detectors only act on changes
                CON[i] = c
                # the contact belongs to the state after the step, at time t + dt
                detectors[0].update(t + dt, c[0])
                detectors[1].update(t + dt, c[1])
                last = c
            elif c[0] or c[1] or c[2]:
                CON[i] = c
        command()
    wall = _time.perf_counter() - wall0
    cpu = _time.process_time() - cpu0
    SAT = np.abs(RAW) > effort
    return {"T": T, "PH": PH, "QD": QD, "Q": Q, "VD": VD, "V": V, "TAU": TAU, "SAT": SAT, "CON": CON,
            "n": n, "wall": wall, "cpu": cpu, "detectors": detectors, "frames": frames, "frame_times": frame_times,
            "frame_contacts": frame_contacts, "imp": (imp_start, imp_end)}


class _HoldSource:
    """A command source that holds every joint still (a generator with no motion)."""

    def __init__(self, pose, dt):
        self.position = np.array([pose[j] for j in JOINTS], float)
        self.velocity = np.zeros(len(JOINTS))
        self.acceleration = np.zeros(len(JOINTS))
        self.phase = 0.0
        self.time = 0.0
        self._dt = dt
        self.target = None

    def step(self):
        self.time += self._dt
        if self.target is not None and self.time > 1.5 * self._dt:
            self.position = self.target


def hold_pose(pose, duration, dt=0.001, gains=None, clip_commands=True, drumsticks=False,
              perturbation=None, start=None):
    """Command a fixed ``pose`` (dict joint -> rad; others DEFAULT_POSE) for ``duration`` s.

    The arms start at rest at ``start`` (dict; default: ``pose`` itself, clipped into the
    limits) and are commanded to ``pose`` from the second control step on. Returns a
    :class:`SimulationResult` whose metrics hold the tracking errors, saturation and
    joint-limit contacts.
    """
    perturbation = _impulse(perturbation)
    gains = _gains(gains)
    target = dict(DEFAULT_POSE)
    target.update(pose)
    unknown = [j for j in target if j not in JOINTS]
    if unknown:
        raise SimulationError(f"{unknown} are not NAO arm joints")
    arms = make_arms(dt=dt, drumsticks=drumsticks)
    limits = arms.limits()
    servo = ComputedTorqueServo(limits, gains, clip_commands=clip_commands)
    first = dict(target)
    if start:
        first.update(start)
    source = _HoldSource(first, dt)
    source.target = np.array([target[j] for j in JOINTS], float)
    index = np.arange(len(JOINTS))
    run = _run(arms, servo, source, index, target, duration, dt, 25.0, 0.04, perturbation, False)
    T, QD, Q, V, SAT = run["T"], run["QD"], run["Q"], run["V"], run["SAT"]
    metrics = {"duration_s": float(run["n"] * dt), "wall_time_s": run["wall"],
               "real_time_factor": float(run["n"] * dt / run["wall"]) if run["wall"] > 0 else float("inf")}
    metrics.update(_m.tracking_metrics(T, QD, Q, JOINTS))
    metrics.update(_m.limit_metrics(SAT, Q, V, limits, JOINTS))
    metrics["speed"] = 1.0
    if perturbation is not None:
        metrics["perturbation"] = _m.recovery_metrics(T, QD, Q, run["imp"][0], run["imp"][1], 1.0)
    return SimulationResult(
        time=T, phase=run["PH"], joint_names=JOINTS, desired=QD, actual=Q,
        desired_velocity=run["VD"], velocity=V, torque=run["TAU"], saturated=SAT,
        contacts=run["CON"], hits={"left": np.array([]), "right": np.array([])},
        frames=np.array(run["frames"]), frame_times=np.array(run["frame_times"]),
        frame_contacts=np.array(run["frame_contacts"], bool).reshape(-1, 3), pad=None,
        metrics=metrics, config={"pose": target, "duration": duration, "dt": dt,
                                 "clip_commands": clip_commands})


def simulate(pattern, duration, scene=None, speed=1.0, amplitude=1.0, dt=0.001,
             perturbation=None, gains=None, drumsticks=None, strike_depth=0.01,
             debounce=0.04, fps=25.0, clip_commands=True, generator=None,
             hold=None, settle=0.0, warmup=2.0, pad_friction=0.3):
    """Play ``pattern`` on the simulated NAO arms for ``duration`` seconds.

    Parameters
    ----------
    pattern : pcpg.Pattern
        Channels must be NAO arm joint names (a subset of :data:`pcpg.nao.JOINT_NAMES`).
    duration : float
        Simulated time (s).
    scene : None or "drum"
        ``"drum"`` adds drumsticks and a drum pad placed from the pattern's stick-tip path,
        detects stick/pad contacts and reports hits against the pattern's cycle.
    speed : float
        Frequency scale given to the generator.
    amplitude : float or (C,) array
        Amplitude scale given to the generator.
    dt : float
        Control and physics step (s); 0.001 = 1 kHz.
    perturbation : Impulse, dict or None
        An external push during playback (dict keys as :class:`Impulse`).
    gains : ServoGains or None
        Servo loop (default 6 Hz, critically damped).
    drumsticks : bool or None
        Sticks in the hands (default: only for the drum scene).
    strike_depth : float
        How far (m) the commanded tip path goes below the pad's top.
    debounce : float
        Contact breaks shorter than this (s) do not start a new hit.
    fps : float
        Frame rate of the recorded picture frames.
    clip_commands : bool
        Keep commands within the position and velocity limits (NAO does).
    generator : callable or None
        ``generator(pattern, dt=dt)`` returning a PatternGenerator-like object; default
        ``pcpg.PatternGenerator``.
    hold : dict or None
        Angles (rad) for joints the pattern does not drive (default
        :data:`pcpg.sim.model.DEFAULT_POSE`).
    settle : float
        Seconds at the start left out of the tracking metrics.
    pad_friction : float
        Coulomb friction coefficient between stick and pad (a wooden tip on a drum head).
    warmup : float
        Seconds the generator runs on its own before the robot joins, so that its (filtered)
        speed and amplitude commands have settled; the robot starts on the
        generator's command at that moment (position and velocity), so playback begins on the
        cycle.

    Returns
    -------
    SimulationResult

    Raises
    ------
    pcpg.errors.SimulationError
        dartpy is missing (the message says ``pip install dartpy``), the pattern has channels
        that are not NAO arm joints, or an argument is out of range.
    """
    from ..pattern import Pattern

    if not isinstance(pattern, Pattern):
        raise SimulationError(f"simulate needs a pcpg.Pattern, got {type(pattern).__name__}")
    dt = _real("dt", dt, MIN_DT, MAX_DT, "s")
    duration = _real("duration", duration, 0.0, MAX_STEPS * dt, "s", open_low=True)
    if int(round(duration / dt)) < MIN_STEPS:
        raise SimulationError(f"duration must be at least {MIN_STEPS} steps of dt ({MIN_STEPS * dt:g} s), "
                              f"got {duration!r} s")
    speed = _real("speed", speed, 0.0, MAX_SPEED, "", open_low=True)
    if np.ndim(amplitude) == 0:
        amplitude = _real("amplitude", amplitude, 0.0, MAX_AMPLITUDE, "")
    else:
        try:
            amp = np.asarray(amplitude, dtype=float)
        except (TypeError, ValueError):
            raise SimulationError(f"amplitude must be a number or one per channel, got {amplitude!r}") from None
        if amp.shape != (pattern.n_channels,) or not np.all(np.isfinite(amp)) or np.any(amp < 0) \
                or np.any(amp > MAX_AMPLITUDE):
            raise SimulationError(f"amplitude needs {pattern.n_channels} finite values in [0, {MAX_AMPLITUDE:g}], "
                                  f"got {amplitude!r}")
        amplitude = amp
    strike_depth = _real("strike_depth", strike_depth, 0.0, MAX_STRIKE_DEPTH, "m")
    debounce = _real("debounce", debounce, 0.0, 10.0, "s")
    fps = _real("fps", fps, 0.0, 1.0 / dt, "frames/s", open_low=True)
    settle = _real("settle", settle, 0.0, duration, "s")
    warmup = _real("warmup", warmup, 0.0, MAX_WARMUP, "s")
    pad_friction = _real("pad_friction", pad_friction, 0.0, 10.0, "")
    w_max = pattern.fundamental * max(1, pattern.max_harmonic) * speed
    if w_max * dt > 1.0:
        raise SimulationError(
            f"speed x{speed:g}: the highest harmonic ({w_max:.4g} rad/s) is too fast for dt = {dt:g} s "
            f"(needs w dt <= 1); lower the speed or dt")
    played = pattern.period / speed
    if not played <= MAX_PERIOD:
        raise SimulationError(
            f"the played cycle lasts {played:.4g} s (the pattern's period {pattern.period:.4g} s at speed x{speed:g}); "
            f"the simulator plays cycles of at most {MAX_PERIOD:g} s: raise the speed or give a faster pattern")
    if scene not in (None, "drum"):
        raise SimulationError(f"scene must be None or 'drum', got {scene!r}")
    perturbation = _impulse(perturbation)
    gains = _gains(gains)
    index = _channel_index(pattern)
    _check_path(pattern, amplitude, speed, index)
    if drumsticks is None:
        drumsticks = scene == "drum"
    if scene == "drum" and not drumsticks:
        raise SimulationError("the drum scene needs drumsticks")

    if hold:
        if not isinstance(hold, dict):
            raise SimulationError(f"hold must be a dict of joint angles (rad), got {type(hold).__name__}")
        unknown = [j for j in hold if j not in JOINTS]
        if unknown:
            raise SimulationError(f"hold: {unknown} are not NAO arm joints ({', '.join(JOINTS)})")
        hold = {j: _real(f"hold[{j!r}]", v, -2 * math.pi, 2 * math.pi, "rad") for j, v in hold.items()}
    if perturbation is not None:
        _check_impulse(perturbation)

    arms = make_arms(dt=dt, drumsticks=drumsticks)
    if perturbation is not None and perturbation.body not in arms.body_names():
        raise SimulationError(
            f"perturbation body {perturbation.body!r} is not in the model; bodies: {', '.join(arms.body_names())}")
    limits = arms.limits()
    servo = ComputedTorqueServo(limits, gains, clip_commands=clip_commands)

    pad = None
    if scene == "drum":
        pad = place_pad(pattern, arms, amplitude, strike_depth, index=index, hold=hold)
        arms.add_pad(pad.center, pad.size, friction=pad_friction, roll=pad.roll)

    # the honest limit: where the pattern meets NAO's velocity and effort limits
    phases = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
    qp, dqp, ddqp = _full_path(pattern, phases, amplitude, index, hold)
    limit_info = _m.speed_limits(qp, dqp, ddqp, pattern.fundamental, limits, arms, JOINTS)

    if generator is None:
        try:
            from ..pattern import PatternGenerator as generator  # noqa: N813
        except ImportError as exc:
            raise SimulationError("pcpg.PatternGenerator (the C++ core) is not available; "
                                  "build and install pcpg, or pass generator=") from exc
    gen = generator(pattern, dt=dt)
    gen.set_frequency_scale(float(speed))
    if np.ndim(amplitude) == 0:
        gen.set_amplitude_scale(float(amplitude))
    else:
        gen.set_amplitude_scale(np.asarray(amplitude, float))
    _advance(gen, int(round(max(0.0, warmup) / dt)))
    if pad is not None:
        _clear_of_pad(gen, arms, index, hold, pad, pattern.period / speed, dt)

    held = _held_pose(hold)
    run = _run(arms, servo, gen, index, held, duration, dt, fps, debounce, perturbation,
               contacts_on=scene == "drum")
    T, PH, QD, Q, VD, V, TAU, SAT, CON = (run[k] for k in ("T", "PH", "QD", "Q", "VD", "V", "TAU", "SAT", "CON"))
    _check_diverged(Q, V, TAU)
    n, wall, detectors = run["n"], run["wall"], run["detectors"]
    frames, frame_times, frame_contacts = run["frames"], run["frame_times"], run["frame_contacts"]
    imp_start, imp_end = run["imp"]

    # ---- metrics -----------------------------------------------------------------------
    metrics = {
        "duration_s": float(n * dt),
        "dt_s": float(dt),
        "speed": float(speed),
        "amplitude": _jsonable(amplitude),
        "servo": {"natural_frequency_hz": servo.gains.natural_frequency,
                  "damping": servo.gains.damping, "kp": servo.gains.kp, "kd": servo.gains.kd},
        "wall_time_s": float(wall),
        "real_time_factor": float(n * dt / wall) if wall > 0 else float("inf"),
        "cpu_time_s": float(run["cpu"]),
        "real_time_factor_cpu": float(n * dt / run["cpu"]) if run["cpu"] > 0 else float("inf"),
    }
    metrics.update(_m.tracking_metrics(T, QD, Q, JOINTS, skip=settle))
    metrics.update(_m.limit_metrics(SAT, Q, V, limits, JOINTS))
    metrics.update(limit_info)
    metrics["beyond_max_speed"] = bool(speed > limit_info["max_speed_factor"])
    metrics["pattern_joints"] = list(pattern.channel_names)
    metrics["period_s"] = float(pattern.period)  # the pattern's period; playback: period_s / speed
    metrics["fundamental_rad_s"] = float(pattern.fundamental)
    hits = {"left": np.array(detectors[0].times), "right": np.array(detectors[1].times)}
    if scene == "drum":
        unwrapped = np.unwrap(PH)
        period = pattern.period / speed
        drum = {"pad_center_m": list(pad.center), "pad_size_m": list(pad.size),
                "pad_top_m": pad.top, "pad_roll_deg": math.degrees(pad.roll), "strike_depth_m": pad.strike_depth,
                "other_body_contacts": int(np.sum(CON[:, 2] & ~np.roll(CON[:, 2], 1)))}
        cycles = float((unwrapped[-1] - unwrapped[0]) / (2 * math.pi))
        drum["cycles"] = cycles
        for k, side in enumerate(("left", "right")):
            expected = np.sort(np.concatenate(
                [_m.expected_event_times(T, unwrapped, ph) for ph in pad.hit_phase[k]] or [np.empty(0)]))
            drum[side] = _m.hit_metrics(hits[side], expected, period, cycles)
            drum[side]["expected_hits_per_cycle"] = len(pad.hit_phase[k])
            drum[side]["hit_phases_rad"] = list(pad.hit_phase[k])
            drum[side]["hit_times_s"] = hits[side].tolist()
            drum[side]["expected_times_s"] = expected.tolist()
        for key in ("hits", "expected_hits", "missed", "extra"):
            drum[key] = drum["left"][key] + drum["right"][key]
        drum["hits_per_cycle"] = drum["hits"] / (2 * cycles) if cycles > 0 else float("nan")  # per stick
        jit = [drum[s]["timing_jitter_s"] for s in ("left", "right")]
        drum["timing_jitter_s"] = float(np.nanmax(jit)) if not all(math.isnan(j) for j in jit) else float("nan")
        metrics["drum"] = drum
    if perturbation is not None:
        rec = _m.recovery_metrics(T, QD, Q, imp_start, imp_end, pattern.period / speed)
        rec["body"] = perturbation.body
        rec["force_n"] = list(perturbation.force)
        rec["impulse_ns"] = float(np.linalg.norm(perturbation.force) * perturbation.duration)
        metrics["perturbation"] = rec
        metrics["recovery_time_s"] = rec["recovery_time_s"]

    from ..preflight import self_collisions  # the simulated angles every 10 ms, against the model's shapes

    every = max(1, int(round(0.01 / dt)))
    metrics["self_collision"] = self_collisions(arms, Q[::every], T[::every])
    metrics = _finite_metrics(metrics)
    config = {"duration": duration, "scene": scene, "speed": speed, "amplitude": _jsonable(amplitude),
              "dt": dt, "perturbation": None if perturbation is None else perturbation.__dict__,
              "gains": servo.gains.__dict__, "drumsticks": drumsticks, "strike_depth": strike_depth,
              "pad_friction": pad_friction, "debounce": debounce, "fps": fps, "clip_commands": clip_commands, "warmup": warmup}
    return SimulationResult(
        time=T, phase=PH, joint_names=JOINTS, desired=QD, actual=Q, desired_velocity=VD,
        velocity=V, torque=TAU, saturated=SAT, contacts=CON, hits=hits,
        frames=np.array(frames), frame_times=np.array(frame_times),
        frame_contacts=np.array(frame_contacts, bool).reshape(-1, 3), pad=pad,
        metrics=metrics, config=config)
