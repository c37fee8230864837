"""The :class:`Demonstration`: joint-angle trajectories of NAO's arms taken from a recording.

A Demonstration is what every loader returns and what the learner consumes: a time axis (s), one
column of joint angles (rad) per NAO arm joint, the names of those joints, where the data came
from (``source``) and what the cleaning did to it (``cleaning``).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

import numpy as np

from . import nao
from .errors import DemonstrationError

__all__ = ["Demonstration"]

_ARM_ALIASES = {"left": nao.LEFT_ARM, "right": nao.RIGHT_ARM, "both": nao.JOINT_NAMES}


@dataclass(eq=False)
class Demonstration:
    """Joint-angle trajectories of NAO's arms.

    Attributes
    ----------
    time : ndarray, shape (T,)
        Sample times in s, strictly increasing (uniform after cleaning).
    angles : ndarray, shape (T, J)
        Joint angles in rad, one column per entry of ``joint_names``.
    joint_names : tuple of str, length J
        NAO joint names (see :data:`pcpg.nao.JOINT_NAMES`).
    source : dict
        Provenance: ``path``, ``format``, ``units``, ``up_axis``, ``frame_rate`` and whatever the
        loader knows about the recording.
    cleaning : dict
        Report of the cleaning steps (see :class:`pcpg.cleaning.CleaningReport.as_dict`); empty
        when the data was not cleaned.
    """

    time: np.ndarray
    angles: np.ndarray
    joint_names: tuple[str, ...]
    source: dict = field(default_factory=dict)
    cleaning: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        path = self.source.get("path") if isinstance(self.source, Mapping) else None
        time = np.asarray(self.time, dtype=float)
        angles = np.asarray(self.angles, dtype=float)
        names = tuple(str(n) for n in self.joint_names)
        if time.ndim != 1:
            raise DemonstrationError(f"time must have shape (T,), got {time.shape}", path=path)
        if angles.ndim == 1 and len(names) == 1:
            angles = angles[:, None]
        if angles.ndim != 2 or angles.shape != (time.size, len(names)):
            raise DemonstrationError(
                f"angles must have shape (T, J) = ({time.size}, {len(names)}), got {angles.shape}", path=path
            )
        if len(set(names)) != len(names):
            raise DemonstrationError(f"joint names repeat: {names}", path=path)
        for n in names:
            if n not in nao.JOINT_NAMES:
                raise DemonstrationError(
                    f"unknown NAO joint {n!r}; known: {', '.join(nao.JOINT_NAMES)}", path=path
                )
        if time.size < 2:
            raise DemonstrationError(f"too few frames ({time.size}); need at least 2", path=path)
        if not (np.all(np.isfinite(time)) and np.all(np.isfinite(angles))):
            raise DemonstrationError("time and angles must be finite (found NaN or inf)", path=path)
        if np.any(np.diff(time) <= 0):
            raise DemonstrationError("time must be strictly increasing", path=path)
        time.setflags(write=False)
        angles.setflags(write=False)
        self.time = time
        self.angles = angles
        self.joint_names = names
        self.source = dict(self.source)
        self.cleaning = dict(self.cleaning)

    # -- basic properties -------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.time[-1] - self.time[0])

    @property
    def sample_rate(self) -> float:
        """Mean sampling rate (Hz): (T - 1) / duration."""
        return (self.time.size - 1) / self.duration

    @property
    def n_frames(self) -> int:
        """Number of samples T."""
        return int(self.time.size)

    def __len__(self) -> int:
        return self.n_frames

    def column(self, name: str) -> np.ndarray:
        """Angles of joint ``name`` (rad), shape (T,)."""
        try:
            return self.angles[:, self.joint_names.index(name)]
        except ValueError:
            raise KeyError(f"joint {name!r} is not in this demonstration ({', '.join(self.joint_names)})") from None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.column(name)

    def select(self, joints: str | Iterable[str]) -> "Demonstration":
        """Return a Demonstration with only ``joints``, in that order.

        ``joints`` is a list of NAO joint names or one of ``"left"``, ``"right"``, ``"both"``
        (the joints of that arm present in this demonstration). The hands' figures of the cleaning
        (``cleaning["hands"]``) keep the hands that the kept arms follow.
        """
        if isinstance(joints, str):
            if joints in _ARM_ALIASES:
                wanted = [n for n in _ARM_ALIASES[joints] if n in self.joint_names]
            else:
                wanted = [joints]
        else:
            wanted = list(joints)
        missing = [n for n in wanted if n not in self.joint_names]
        if missing or not wanted:
            raise KeyError(f"joints {missing or wanted} not in this demonstration ({', '.join(self.joint_names)})")
        idx = [self.joint_names.index(n) for n in wanted]
        cleaning = dict(self.cleaning)
        hands = cleaning.get("hands")
        if isinstance(hands, Mapping) and hands.get("peaks"):  # the hands the kept arms follow
            sides = {n[0] for n in wanted}
            if self.source.get("mirror"):
                sides = {"R" if s == "L" else "L" for s in sides}
            cleaning["hands"] = {**hands, "peaks": {k: v for k, v in hands["peaks"].items() if k[:1] in sides}}
        return Demonstration(self.time.copy(), self.angles[:, idx].copy(), tuple(wanted), dict(self.source), cleaning)

    def save_csv(self, path: str | os.PathLike) -> None:
        """Write ``time,<joint>,...`` with angles in rad; :func:`pcpg.load_demonstration` reads it back.
        The file appears complete or not at all (an error names it: :class:`pcpg.OutputFileError`)."""
        import io

        from ._files import write_text

        buf = io.StringIO(newline="")
        w = csv.writer(buf)
        w.writerow(["time", *self.joint_names])
        for t, row in zip(self.time, self.angles):
            w.writerow([repr(float(t)), *(repr(float(v)) for v in row)])
        write_text(path, buf.getvalue())

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python view (lists), e.g. for JSON provenance."""
        return {
            "time": self.time.tolist(),
            "angles": self.angles.tolist(),
            "joint_names": list(self.joint_names),
            "source": dict(self.source),
            "cleaning": dict(self.cleaning),
        }

    def __repr__(self) -> str:
        src = self.source.get("path", "?")
        fmt = self.source.get("format", "?")
        ranges = ", ".join(
            f"{n} [{np.degrees(self.angles[:, i].min()):.0f}, {np.degrees(self.angles[:, i].max()):.0f}] deg"
            for i, n in enumerate(self.joint_names)
        )
        return (
            f"Demonstration({self.n_frames} frames, {self.duration:.2f} s at {self.sample_rate:.1f} Hz, "
            f"{len(self.joint_names)} joints; source={os.path.basename(str(src))!r} ({fmt}); {ranges})"
        )
