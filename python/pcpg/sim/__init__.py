"""Simulated NAO arms in DART: execute a Pattern, measure it, draw it.

``import pcpg.sim`` works without dartpy; :func:`simulate` then raises
:class:`pcpg.errors.SimulationError` saying how to install it (``pip install dartpy``).
All dartpy calls live in :mod:`pcpg.sim._dart`.
"""

from __future__ import annotations

from .metrics import HitDetector, pattern_path
from .model import DEFAULT_POSE, nao_arms_urdf, write_urdf
from .servo import ComputedTorqueServo, ServoGains
from .simulate import DrumPad, Impulse, SimulationResult, hold_pose, make_arms, place_pad, simulate
from . import view3d  # noqa: E402 - the 3D view (needs meshcat's viewer only when it writes one)

__all__ = [
    "simulate",
    "hold_pose",
    "SimulationResult",
    "Impulse",
    "DrumPad",
    "ServoGains",
    "ComputedTorqueServo",
    "HitDetector",
    "DEFAULT_POSE",
    "nao_arms_urdf",
    "write_urdf",
    "make_arms",
    "place_pad",
    "pattern_path",
    "view3d",
]
