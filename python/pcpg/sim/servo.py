"""NAO-like joint position servo: computed-torque PD at the control rate.

NAO's joints are position controlled: a command (angle) goes to each motor board, which closes a
loop on the joint encoder; the closed-loop bandwidth of NAO's arm joints is a few hertz to about
ten hertz. In simulation an explicit stiff PD on torque diverges at 1 ms on NAO's light links
(the smallest eigenvalue of the arm mass matrix is about 0.01 kg m^2), so the servo decouples the
joints with the rigid-body model (computed torque)::

    tau = M(q) (qdd_ff + Kp e + Kd ed) + C(q, qd),   e = q_ref - q,  ed = qd_ref - qd

evaluated by recursive Newton-Euler inverse dynamics (the same torque without forming M), and
saturates each ``tau_i`` at NAO's effort limit. With an exact model the error obeys
``e'' + Kd e' + Kp e = 0`` while no torque saturates: a second-order loop of natural frequency
``f_n`` and damping ``zeta``, ``Kp = (2 pi f_n)^2``, ``Kd = 2 zeta (2 pi f_n)``. The defaults
(``f_n`` = 6 Hz, ``zeta`` = 1) put the loop in NAO's range; they are not tuned for a score.

Commands are kept inside the robot's envelope like NAO's motion module does: the reference angle
is clipped to the joint's position limits and the reference velocity to its velocity limit (the
physics also enforces both limits). Everything here is numpy; DART is reached through
:mod:`pcpg.sim._dart`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ServoGains", "ComputedTorqueServo"]


#: Bounds of :class:`ServoGains`: natural frequency in (0, 100] Hz (NAO's joints: a few Hz to
#: about 10), damping ratio in (0, 10].
MAX_NATURAL_FREQUENCY, MAX_DAMPING = 100.0, 10.0


@dataclass(frozen=True)
class ServoGains:
    """Closed-loop natural frequency ``natural_frequency`` (Hz, in (0, 100]) and damping ratio
    ``damping`` (in (0, 10]); anything else raises :class:`~pcpg.errors.SimulationError` naming
    the field (a negative frequency would make the loop push the arm away from its command)."""

    natural_frequency: float = 6.0
    damping: float = 1.0

    def __post_init__(self):
        from ..errors import SimulationError

        for name, high in (("natural_frequency", MAX_NATURAL_FREQUENCY), ("damping", MAX_DAMPING)):
            value = getattr(self, name)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise TypeError(f"ServoGains {name} must be a number, got {type(value).__name__}")
            if not (np.isfinite(value) and 0.0 < value <= high):
                raise SimulationError(f"ServoGains {name} must be in (0, {high:g}], got {value!r}")
            object.__setattr__(self, name, float(value))

    @property
    def kp(self) -> float:
        """Position gain (1/s^2)."""
        w = 2.0 * np.pi * self.natural_frequency
        return w * w

    @property
    def kd(self) -> float:
        """Velocity gain (1/s)."""
        return 2.0 * self.damping * 2.0 * np.pi * self.natural_frequency


class ComputedTorqueServo:
    """Computed-torque PD servo for the arm joints, saturated at the effort limits.

    Parameters
    ----------
    limits : dict
        ``lower``, ``upper`` (rad), ``velocity`` (rad/s), ``effort`` (N m); (n,) arrays.
    gains : ServoGains
        Loop natural frequency and damping.
    clip_commands : bool
        Clip the reference to the position and velocity limits (as NAO does). With ``False`` a
        command beyond a limit is passed on and only the physics stops the joint.
    """

    def __init__(self, limits, gains: ServoGains | None = None, clip_commands: bool = True):
        self.gains = gains or ServoGains()
        self.lower = np.asarray(limits["lower"], float)
        self.upper = np.asarray(limits["upper"], float)
        self.vmax = np.asarray(limits["velocity"], float)
        self.effort = np.asarray(limits["effort"], float)
        self.clip_commands = clip_commands
        self._kp = self.gains.kp
        self._kd = self.gains.kd
        self._neg_effort = -self.effort
        self._neg_vmax = -self.vmax
        self._mid = 0.5 * (self.lower + self.upper)
        self._half = 0.5 * (self.upper - self.lower)
        self._half_tol = self._half - 1e-3  # "at a limit" within 1 mrad

    def reference(self, q_des, qd_des, qdd_des):
        """Apply the command envelope; return ``(q_ref, qd_ref, qdd_ref)``."""
        if not self.clip_commands:
            return q_des, qd_des, qdd_des
        qd_ref = np.minimum(np.maximum(qd_des, self._neg_vmax), self.vmax)
        held = np.abs(q_des - self._mid) > self._half
        if not held.any():
            return q_des, qd_ref, qdd_des
        # at a clipped position the reference stands still: no velocity/acceleration feed-forward
        q_ref = np.minimum(np.maximum(q_des, self.lower), self.upper)
        return q_ref, np.where(held, 0.0, qd_ref), np.where(held, 0.0, qdd_des)

    def torque(self, q, qd, q_ref, qd_ref, qdd_ref, inverse_dynamics, mass_matrix):
        """Return ``(tau, tau_unsaturated)``: (n,) joint torques (N m).

        ``inverse_dynamics(a)`` must return ``M(q) a + C(q, qd)`` at the current state and
        ``mass_matrix()`` ``M(q)``; the DART adapter provides both (recursive Newton-Euler, so
        M is only formed when a joint sits at a limit).

        A joint held at a position limit while its loop pushes further cannot accelerate: it is
        left out of the decoupling (its desired acceleration is zero for the other joints) and
        pushes against the stop with its own PD torque only, as an independent joint servo would.
        """
        a = qdd_ref + self._kp * (q_ref - q) + self._kd * (qd_ref - qd)
        d = q - self._mid
        near = np.abs(d) >= self._half_tol
        if near.any():
            blocked = near & (d * a > 0)  # at a limit and pushing outward
            if blocked.any():
                raw = inverse_dynamics(np.where(blocked, 0.0, a))
                raw = np.where(blocked, raw + np.diag(mass_matrix()) * a, raw)
            else:
                raw = inverse_dynamics(a)
        else:
            raw = inverse_dynamics(a)
        return np.minimum(np.maximum(raw, self._neg_effort), self.effort), raw
