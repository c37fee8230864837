"""Tables with a header row: 3D joint positions (``time, JOINT.x, JOINT.y, JOINT.z, ...``) and NAO
joint angles (``time, LShoulderPitch, ...``).

Fields are separated by commas or whitespace; ``#`` starts a comment line. The first column is the
time when its header is ``time``, ``t``, ``timestamp``, ``time_s``, ``time_ms`` or ``time_us``
(the unit follows the suffix, else ``time_units``, else it is detected from the median interval);
without it the frame rate must be given.
"""

from __future__ import annotations

import re

import numpy as np

from .. import nao
from ..errors import DemonstrationError
from ._common import MIN_FRAMES, PointRecording, data_lines, parse_floats, read_text, split_fields, timestamps_to_seconds
from .names import combine_points, resolve_names

__all__ = ["parse_positions", "read_positions", "parse_angles", "read_angles", "played_columns", "TIME_NAMES"]

TIME_NAMES = {"time": None, "t": None, "timestamp": None, "time_s": "s", "time_ms": "ms", "time_us": "us", "seconds": "s"}
_COORD = re.compile(r"^(.+?)[._ ]([xyzXYZ])$")


def _table(text, path):
    it = data_lines(text)
    try:
        hline, hs = next(it)
    except StopIteration:
        raise DemonstrationError("no header row", path=path) from None
    header = split_fields(hs)
    if any(h == "" for h in header):
        raise DemonstrationError("empty name in the header row", path=path, line=hline)
    rows, lines = [], []
    for ln, s in it:
        f = split_fields(s)
        if len(f) != len(header):
            raise DemonstrationError(f"expected {len(header)} columns as in the header, found {len(f)}", path=path, line=ln)
        rows.append((ln, f))
        lines.append(ln)
    if not rows:
        raise DemonstrationError("no data rows after the header", path=path, line=hline)
    return hline, header, rows, lines


def _time_axis(header, rows, lines, path, hline, frame_rate, time_units):
    key = header[0].strip().lower()
    if key in TIME_NAMES:
        unit = TIME_NAMES[key] or time_units
        ts = np.asarray([parse_floats(f[:1], path, ln, what="time", limit=None)[0] for ln, f in rows])
        t, unit = timestamps_to_seconds(ts, path, unit, lines)
        return t, 1, {"time_units": unit}
    if frame_rate is None:
        raise DemonstrationError(
            f"no time column (first header {header[0]!r} is not one of {', '.join(TIME_NAMES)}) and no frame_rate= given",
            path=path,
            line=hline,
        )
    return np.arange(len(rows)) / float(frame_rate), 0, {"frame_rate": float(frame_rate)}


def parse_positions(text: str, path=None, *, joint_map=None, frame_rate=None, time_units=None, units=None, up_axis=None) -> PointRecording:
    hline, header, rows, lines = _table(text, path)
    t, first, info = _time_axis(header, rows, lines, path, hline, frame_rate, time_units)
    T = len(rows)
    if T < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({T}); need at least {MIN_FRAMES}", path=path)
    cols: dict[str, dict[str, int]] = {}
    order = []
    for k, h in enumerate(header[first:], start=first):
        m = _COORD.match(h.strip())
        if m is None:
            raise DemonstrationError(f"column {k + 1} header {h!r} is not JOINT.x, JOINT.y or JOINT.z", path=path, line=hline)
        name, c = m.group(1), m.group(2).lower()
        if name not in cols:
            cols[name] = {}
            order.append(name)
        if c in cols[name]:
            raise DemonstrationError(f"column {name}.{c} appears twice", path=path, line=hline)
        cols[name][c] = k
    for name in order:
        if set(cols[name]) != {"x", "y", "z"}:
            raise DemonstrationError(f"joint {name!r} lacks some of its .x .y .z columns", path=path, line=hline)
    data = np.asarray([parse_floats(f[first:], path, ln) for ln, f in rows]).reshape(T, -1)
    data = np.column_stack([np.zeros(T)] * first + [data]) if first else data
    mapping = resolve_names(order, joint_map)
    points, tracked = combine_points(mapping, lambda name: data[:, [cols[name]["x"], cols[name]["y"], cols[name]["z"]]],
                                     lambda xyz: ~np.all(xyz == 0, axis=1))
    confidence = {point: np.where(ok, 1.0, 0.0) for point, ok in tracked.items()}
    return PointRecording(
        time=t,
        points=points,
        confidence=confidence,
        units=units,
        up_axis=up_axis,
        sides="labels",
        source={"format": "positions", "joints": order, "joint_map": {k: v for k, v in mapping.items()}, "input_frames": T, **info},
    )


def read_positions(path, **kw) -> PointRecording:
    return parse_positions(read_text(path), path, **kw)


#: Columns of a ``pcpg play`` CSV beside the joint angles: the phase, and each joint's velocity
#: and acceleration (``LShoulderPitch.velocity``); an angle table may hold them, they are not read.
PLAY_EXTRA_SUFFIXES = (".velocity", ".acceleration")


def played_columns(names) -> list[int] | None:
    """Indices of the joint-angle columns among ``names`` (the header after the time column) when
    they are a ``pcpg play`` CSV's (joints, ``phase``, ``JOINT.velocity``, ``JOINT.acceleration``);
    None for any other header."""
    names = [n.strip() for n in names]
    joints = [i for i, n in enumerate(names) if n in nao.JOINT_NAMES]
    extra = [n for n in names if n not in nao.JOINT_NAMES]
    if not joints or not extra:
        return None
    for n in extra:
        if n != "phase" and not any(n.endswith(sfx) and n[: -len(sfx)] in nao.JOINT_NAMES
                                    for sfx in PLAY_EXTRA_SUFFIXES):
            return None
    return joints


def parse_angles(text: str, path=None, *, angle_units="rad", frame_rate=None, time_units=None):
    """Returns ``(time, angles (T, J), joint_names, info)``; angles converted to rad. A ``pcpg play``
    CSV is read as one (its phase, velocity and acceleration columns are left out)."""
    if angle_units not in ("rad", "deg"):
        raise DemonstrationError(f"angle_units must be 'rad' or 'deg', got {angle_units!r}", path=path)
    hline, header, rows, lines = _table(text, path)
    t, first, info = _time_axis(header, rows, lines, path, hline, frame_rate, time_units)
    played = played_columns(header[first:])
    if played is not None:  # keep the angle columns only
        keep = list(range(first)) + [first + i for i in played]
        header = [header[i] for i in keep]
        rows = [(ln, [f[i] for i in keep]) for ln, f in rows]
        info["played"] = True
    names = [h.strip() for h in header[first:]]
    if not names:
        raise DemonstrationError("no joint columns", path=path, line=hline)
    for k, n in enumerate(names, start=first):
        if n not in nao.JOINT_NAMES:
            raise DemonstrationError(
                f"column {k + 1} header {n!r} is not a NAO arm joint ({', '.join(nao.JOINT_NAMES)})", path=path, line=hline
            )
    if len(set(names)) != len(names):
        raise DemonstrationError("a joint column appears twice", path=path, line=hline)
    T = len(rows)
    if T < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({T}); need at least {MIN_FRAMES}", path=path)
    a = np.asarray([parse_floats(f[first:], path, ln, what="angle", limit=1e5) for ln, f in rows]).reshape(T, -1)
    if angle_units == "deg":
        a = np.radians(a)
    return t, a, tuple(names), {"format": "angles", "angle_units": angle_units, "input_frames": T, **info}


def read_angles(path, **kw):
    return parse_angles(read_text(path), path, **kw)
