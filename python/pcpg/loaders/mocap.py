"""Optical motion capture exports: TRC (OpenSim, Motion Analysis, Vicon, Qualisys) and Qualisys
Track Manager's TSV.

Both are tab-separated tables of marker trajectories below a header that gives the frame rate and
the marker names; a marker that the cameras lost in a frame is an empty field (or ``NaN``, or
``NULL``, or 0 0 0 in older exports) and counts as not tracked there. Marker names go through the
name table (Plug-in Gait, ISB, or joint names; ``joint_map=`` for others).
"""

from __future__ import annotations

import re

import numpy as np

from ..errors import DemonstrationError
from ._common import MIN_FRAMES, PointRecording, parse_floats, timestamps_to_seconds
from .names import combine_points, resolve_names

__all__ = ["parse_trc", "parse_qualisys_tsv", "is_trc", "is_qualisys_tsv"]

_MISSING = {"", "nan", "-nan", "null", "na"}
_UNIT_NAMES = {"mm": "mm", "millimeters": "mm", "millimetres": "mm", "cm": "cm", "m": "m", "meters": "m", "metres": "m"}


def _lines(text: str):
    """(line number, line without its end-of-line) of every line, blank ones included."""
    for i, raw in enumerate(text.splitlines(), start=1):
        yield i, raw.rstrip("\r\n")


def _fields(line: str) -> list[str]:
    """Tab-separated fields (kept empty, a lost marker); lines without a tab split at whitespace."""
    s = line.rstrip()
    if "\t" in s:
        return [f.strip() for f in s.split("\t")]
    return s.split()


def is_trc(first_line: str) -> bool:
    return first_line.strip().lower().startswith("pathfiletype")


def is_qualisys_tsv(first_line: str) -> bool:
    return first_line.strip().upper().startswith("NO_OF_FRAMES")


def _values(fields, path, line):
    """Marker coordinates of a data row; NaN where a field is empty or marks a lost marker (the
    others are read as every text format reads its numbers)."""
    lost = np.array([f.lower() in _MISSING for f in fields], dtype=bool)
    out = np.asarray(parse_floats(["0" if gone else f for f, gone in zip(fields, lost)], path, line), dtype=float)
    out[lost] = np.nan
    return out


def _markers(names, data, path, joint_map, header_line):
    """Points and their tracking from (T, 3M) marker data with NaN where a marker is lost."""
    seen = set()
    for n in names:
        if n in seen:
            raise DemonstrationError(f"marker {n!r} appears twice", path=path, line=header_line)
        seen.add(n)
    mapping = resolve_names(names, joint_map)
    index = {n: k for k, n in enumerate(names)}

    def positions(name):
        """A marker's (T, 3) positions, 0 0 0 where any of its coordinates is lost."""
        xyz = data[:, 3 * index[name]: 3 * index[name] + 3].copy()
        xyz[~np.all(np.isfinite(xyz), axis=1)] = 0.0
        return xyz

    def tracked(xyz):
        return ~np.all(xyz == 0, axis=1)

    points, ok = combine_points(mapping, positions, tracked)
    return points, {p: np.where(v, 1.0, 0.0) for p, v in ok.items()}, mapping


def _units(value, path, line):
    u = _UNIT_NAMES.get(str(value).strip().lower())
    if u is None:
        raise DemonstrationError(f"unknown unit {value!r} (known: mm, cm, m)", path=path, line=line)
    return u


def _positive(value, what, path, line):
    try:
        v = float(value)
    except ValueError:
        raise DemonstrationError(f"{what} {value!r} is not a number", path=path, line=line) from None
    if not (np.isfinite(v) and v > 0):
        raise DemonstrationError(f"{what} {value!r} must be a positive number", path=path, line=line)
    return v


def _frames(lines, width, path):
    """The data rows padded to ``width`` fields (exports drop trailing lost markers), (T, width),
    and their line numbers."""
    rows, numbers = [], []
    for ln, s in lines:
        if not s.strip():
            continue
        f = _fields(s)
        if len(f) > width:
            extra = f[width:]
            if any(x != "" for x in extra):
                raise DemonstrationError(f"expected at most {width} columns as in the header, found {len(f)}",
                                         path=path, line=ln)
            f = f[:width]
        rows.append(_values(f + [""] * (width - len(f)), path, ln))
        numbers.append(ln)
    if len(rows) < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({len(rows)}); need at least {MIN_FRAMES}", path=path)
    return np.vstack(rows), numbers


def _times(frames, times, rate, path, numbers):
    """Seconds from the first frame. The export's times are its frame numbers over its rate rounded
    to a few decimals (at 480 Hz, 3 decimals make every interval 2 or 3 ms); where they agree with
    the frame numbers over the rate to half a frame, those are the times, else the times as written
    (timestamps_to_seconds checks that they increase)."""
    if times is not None:
        if not np.all(np.isfinite(times)):
            first_bad = int(np.flatnonzero(~np.isfinite(times))[0])
            raise DemonstrationError("empty Time field", path=path, line=numbers[first_bad])
        t, _ = timestamps_to_seconds(times, path, "s", numbers)
    else:
        t = None
    if rate is None:
        return t, True
    if frames is not None and np.all(np.isfinite(frames)) and np.all(np.diff(frames) > 0):
        by_frame = (frames - frames[0]) / rate
    else:
        by_frame = np.arange(len(numbers)) / rate
    if t is None or np.max(np.abs(t - by_frame)) <= 0.5 / rate:
        return by_frame, False
    return t, True


def parse_trc(text: str, path=None, *, joint_map=None, frame_rate=None, units=None, up_axis=None) -> PointRecording:
    """Read a TRC marker file (the OpenSim layout).

    Line 1 ``PathFileType 4 (X/Y/Z) name``; lines 2 and 3 the keys and values ``DataRate``,
    ``NumFrames``, ``NumMarkers``, ``Units``...; line 4 ``Frame# Time`` and the marker names, each
    above its three columns; line 5 ``X1 Y1 Z1 X2 ...``; then one row per frame. Frames are their
    ``Frame#`` over ``DataRate`` apart unless the ``Time`` column (seconds) says otherwise by more
    than half a frame; ``frame_rate=`` replaces both with frames at that rate.
    """
    lines = list(_lines(text))
    nonblank = [(ln, s) for ln, s in lines if s.strip()]
    if len(nonblank) < 5 or not is_trc(nonblank[0][1]):
        raise DemonstrationError("not a TRC file: it needs the PathFileType line, the two lines of keys and "
                                 "values, the marker names and the X1 Y1 Z1 line before the data", path=path)
    (kl, ks), (vl, vs), (nl, ns), (xl, _) = nonblank[1:5]
    keys, vals = _fields(ks), _fields(vs)
    if len(vals) < len(keys):
        raise DemonstrationError(f"{len(keys)} header keys on line {kl} but {len(vals)} values", path=path, line=vl)
    info = {k.strip().lower(): v for k, v in zip(keys, vals)}
    if "datarate" not in info:
        raise DemonstrationError("no DataRate in the header", path=path, line=kl)
    rate = _positive(info["datarate"], "DataRate", path, vl)
    unit = units or (_units(info["units"], path, vl) if info.get("units") else None)
    head = _fields(ns)
    if len(head) < 3 or head[0].lower().rstrip("#") != "frame" or head[1].lower() != "time":
        raise DemonstrationError("the marker-name line must start with Frame# and Time", path=path, line=nl)
    names = [h for h in head[2:] if h != ""]
    if not names:
        raise DemonstrationError("no marker names", path=path, line=nl)
    if "nummarkers" in info:
        declared = _positive(info["nummarkers"], "NumMarkers", path, vl)
        if int(declared) != len(names):
            raise DemonstrationError(f"NumMarkers is {int(declared)} but {len(names)} marker names follow",
                                     path=path, line=nl)
    width = 2 + 3 * len(names)
    body = [(ln, s) for ln, s in lines if ln > xl]
    data, numbers = _frames(body, width, path)
    if frame_rate is not None:
        t, timing = np.arange(len(data)) / float(frame_rate), {"frame_rate": float(frame_rate)}
    else:
        t, own = _times(data[:, 0], data[:, 1], rate, path, numbers)
        timing = {"frame_rate": rate, "times": "the Time column" if own else "Frame# / DataRate"}
    points, confidence, mapping = _markers(names, data[:, 2:], path, joint_map, nl)
    return PointRecording(
        time=t, points=points, confidence=confidence, units=unit, up_axis=up_axis, sides="labels",
        source={"format": "trc", "joints": names, "joint_map": dict(mapping), "input_frames": len(data),
                "declared_rate": rate, **timing},
    )


_QTM_KEY = re.compile(r"^[A-Z][A-Z0-9_]*$")


def parse_qualisys_tsv(text: str, path=None, *, joint_map=None, frame_rate=None, units=None, up_axis=None) -> PointRecording:
    """Read Qualisys Track Manager's 3D TSV export.

    Header lines ``KEY<tab>value`` (``NO_OF_FRAMES``, ``FREQUENCY``, ``MARKER_NAMES`` and its
    names, ...), then optionally a row of column names (``Frame Time LSHO X LSHO Y ...``), then one
    row per frame: frame number and time (when the column row says so), and X Y Z per marker, in
    millimetres. Frames are 1 / ``FREQUENCY`` apart unless the Time column says otherwise by more
    than half a frame (``frame_rate=`` overrides both).
    """
    lines = list(_lines(text))
    info, names, names_line, body_from = {}, None, None, None
    first_line = None
    for ln, s in lines:
        if not s.strip():
            continue
        f = _fields(s)
        if _QTM_KEY.match(f[0]):
            first_line = first_line or ln
            info[f[0]] = (f[1:], ln)
            if f[0] == "MARKER_NAMES":
                names, names_line = [x for x in f[1:] if x != ""], ln
            continue
        body_from = ln
        break
    if first_line is None or "NO_OF_FRAMES" not in info:
        raise DemonstrationError("not a Qualisys TSV file: no NO_OF_FRAMES header line", path=path)
    if names is None:
        raise DemonstrationError("no MARKER_NAMES header line (export the 3D data with marker names)", path=path)
    if not names:
        raise DemonstrationError("MARKER_NAMES lists no markers", path=path, line=names_line)
    if body_from is None:
        raise DemonstrationError("no data rows after the header", path=path)
    rate = None
    if "FREQUENCY" in info:
        vals, ln = info["FREQUENCY"]
        rate = _positive(vals[0] if vals else "", "FREQUENCY", path, ln)
    unit = units or "mm"
    if "UNITS" in info and info["UNITS"][0]:  # not in every export; QTM writes millimetres
        unit = units or _units(info["UNITS"][0][0], path, info["UNITS"][1])
    head = _fields(next(s for ln, s in lines if ln == body_from))
    with_columns = head and head[0].lower() == "frame"
    first = 0
    if with_columns:
        first = 2 if len(head) > 1 and head[1].lower() == "time" else 1
        body = [(ln, s) for ln, s in lines if ln > body_from]
    else:
        body = [(ln, s) for ln, s in lines if ln >= body_from]
        probe = len(_fields(body[0][1]))
        first = {3 * len(names): 0, 3 * len(names) + 2: 2}.get(probe)  # bare X Y Z, or frame and time too
        if first is None:
            raise DemonstrationError(f"a row of {probe} fields does not hold X Y Z for the {len(names)} markers "
                                     "of MARKER_NAMES", path=path, line=body[0][0])
    width = first + 3 * len(names)
    data, numbers = _frames(body, width, path)
    if frame_rate is not None:
        t, timing = np.arange(len(data)) / float(frame_rate), {"frame_rate": float(frame_rate)}
    else:
        t, own = _times(data[:, 0] if first else None, data[:, 1] if first == 2 else None, rate, path, numbers)
        if t is None:
            raise DemonstrationError("no FREQUENCY header line and no time column; pass frame_rate=", path=path)
        timing = {"frame_rate": rate, "times": "the Time column" if own else "frames / FREQUENCY"}
    points, confidence, mapping = _markers(names, data[:, first:], path, joint_map, names_line)
    return PointRecording(
        time=t, points=points, confidence=confidence, units=unit, up_axis=up_axis, sides="labels",
        source={"format": "qualisys", "joints": names, "joint_map": dict(mapping), "input_frames": len(data), **timing},
    )
