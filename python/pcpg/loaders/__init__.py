"""Loading recordings into :class:`~pcpg.demonstration.Demonstration` objects.

Formats (``format=`` names; see docs/formats.md for examples):

``"msr3d"``      MSR Action3D "Real3D" skeleton text (``x y z c`` lines, 20 per frame)
``"kinect"``     Kinect SDK v1 table (timestamp + 20 joints x (x, y, z, w))
``"positions"``  3D joint position table with a ``time, JOINT.x, JOINT.y, JOINT.z, ...`` header
``"bvh"``        BVH motion capture
``"trc"``        TRC marker file of optical motion capture (OpenSim, Motion Analysis, Vicon exports)
``"qualisys"``   Qualisys Track Manager 3D TSV export
``"c3d"``        C3D, the binary file of optical motion capture (Vicon, Qualisys, OptiTrack, ...)
``"angles"``     NAO joint-angle table with a ``time, LShoulderPitch, ...`` header

Position formats go through cleaning (:mod:`pcpg.cleaning`) and retargeting
(:mod:`pcpg.retarget`); angle tables through cleaning only.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping

import numpy as np

from .. import nao
from ..cleaning import (MAX_RATE, MIN_RATE, CleaningReport, bridge_from_partner, detect_rhythmic_segment, fill_gaps,
                        longest_run, lowpass, repetition_peaks, uniform_grid)
from ..demonstration import Demonstration
from ..errors import DemonstrationError
from ..formats import FORMAT_ALIASES, FORMATS
from ..retarget import clip_to_limits, labels_mirrored, mirror_angles, retarget_arms, _swap_sides
from ._common import (DETECT_BYTES, MAX_HEADER_CHARS, MIN_FRAMES, PointRecording, check_line_lengths, decode_head,
                      decode_text, is_number, read_bytes, split_fields)
from .bvh import read_bvh
from .kinect import N_COLUMNS, parse_kinect_v1
from .c3d import is_c3d, parse_c3d
from .mocap import is_qualisys_tsv, is_trc, parse_qualisys_tsv, parse_trc
from .msr import parse_msr3d
from .names import CANONICAL_POINTS, resolve_names
from .tables import TIME_NAMES, parse_angles, parse_positions, played_columns

__all__ = ["load_demonstration", "load_points", "detect_format", "points_to_demonstration", "FORMATS", "FORMAT_ALIASES",
           "PointRecording", "resolve_names"]

_COORD = re.compile(r"^.+[._ ][xyzXYZ]$")
_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def detect_format(path, text: str | None = None) -> str:
    """Format name of ``path`` from its extension (``.bvh``, ``.c3d``), its first bytes (C3D) or
    its first lines.

    Only the beginning of the file is read (:data:`~pcpg.loaders._common.DETECT_BYTES`, or that
    much of ``text``), and only a first data line of at most
    :data:`~pcpg.loaders._common.MAX_HEADER_CHARS` characters is looked at: a file of one huge
    line is refused in a moment, not after reading and splitting all of it."""
    p = os.fspath(path)
    if p.lower().endswith(".bvh"):
        return "bvh"
    if text is None:
        raw = read_bytes(p, DETECT_BYTES + 1)
        if _c3d_file(p, raw):
            return "c3d"
        complete = len(raw) <= DETECT_BYTES
        text = decode_head(raw[:DETECT_BYTES], p, complete)
    else:
        complete = len(text) <= DETECT_BYTES
        text = text[:DETECT_BYTES]
    if text.lstrip().startswith("{") and complete:  # a pattern file, or inspect --json, given as a recording
        from .._files import loads_json
        from ..pattern import _json_kind

        try:
            kind = _json_kind(loads_json(text))
        except ValueError:
            kind = None
        if kind == "pattern":
            raise DemonstrationError("this is a pattern file, not a recording (pcpg inspect, play and simulate "
                                     "read patterns; pcpg learn reads recordings)", path=p)
        if kind == "inspect":
            raise DemonstrationError("this is the output of pcpg inspect --json (a description of a pattern), "
                                     "not a recording", path=p)
    first = _first_line(text, complete, p)
    if first is None:
        raise DemonstrationError("no data lines", path=p)
    ln, s = first
    if s.upper().startswith("HIERARCHY"):
        return "bvh"
    if is_trc(s):
        return "trc"
    if is_qualisys_tsv(s):
        return "qualisys"
    f = split_fields(s)
    numeric = [is_number(x) for x in f]
    if all(numeric):
        if len(f) == 4:
            return "msr3d"
        if len(f) == N_COLUMNS:
            return "kinect"
        raise DemonstrationError(
            f"cannot tell the format from a first row of {len(f)} numbers (4: msr3d, {N_COLUMNS}: kinect); pass format=",
            path=p,
            line=ln,
        )
    names = f[1:] if f and f[0].strip().lower() in TIME_NAMES else f
    if names and (all(n.strip() in nao.JOINT_NAMES for n in names) or played_columns(names) is not None):
        return "angles"  # a joint-angle table, or pcpg play's CSV
    if len(f) == N_COLUMNS:  # 80 value columns cannot be x, y, z triples
        return "kinect"
    if names and any(_COORD.match(n.strip()) for n in names):
        return "positions"
    raise DemonstrationError(
        f"cannot tell the format from the header {s[:60]!r}; pass format= (one of {', '.join(FORMATS)})", path=p, line=ln
    )


def _first_line(text: str, complete: bool, path):
    """(line number, stripped line) of the first data line of ``text`` (the beginning of a file,
    the whole of it when ``complete``), or None when there is none; DemonstrationError when that
    line is longer than :data:`MAX_HEADER_CHARS` or does not end within the beginning read."""
    lines = text.splitlines(keepends=True)
    for number, raw in enumerate(lines, start=1):
        unended = number == len(lines) and not complete and raw == raw.rstrip("\r\n\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")
        if len(raw) > MAX_HEADER_CHARS or unended:
            where = f"longer than {MAX_HEADER_CHARS // 1024} KiB" if len(raw) > MAX_HEADER_CHARS else \
                f"not ended within the first {DETECT_BYTES // 2**20} MiB"
            raise DemonstrationError(
                f"cannot tell the format: this line is {where}, as no header or row of a recording pcpg "
                f"reads is; pass format= (one of {', '.join(FORMATS)})", path=path, line=number)
        s = raw.strip()
        if s and not s.startswith("#"):
            return number, s
    return None


def _c3d_file(path: str, raw: bytes) -> bool:
    """A C3D file: by its extension or its first bytes."""
    return path.lower().endswith(".c3d") or is_c3d(raw)


def _format_name(format, path):
    """The format ``format=`` names (aliases resolved), or None to detect it."""
    if format is None:
        return None
    f = str(format).lower()
    f = FORMAT_ALIASES.get(f, f)
    if f is not None and f not in FORMATS:
        raise DemonstrationError(f"unknown format {format!r}; known: {', '.join(FORMATS)}", path=path)
    return f


def _read(path, format):
    """``(format, text, raw)`` of a recording: its text for the text formats, its bytes for C3D,
    neither for BVH (read by its own reader). C3D is told by its extension or first bytes. The
    format is detected from the file's beginning before the whole file is read."""
    f = _format_name(format, path)
    if f == "bvh":
        return "bvh", None, None
    detected = f is None
    if detected:
        f = detect_format(path)
        if f == "bvh":
            return "bvh", None, None
    raw = read_bytes(path)
    if f == "c3d":
        return "c3d", None, raw
    if not detected and is_c3d(raw) and b"\x00" in raw[:512]:
        raise DemonstrationError(f"this is a C3D file (binary), not {f} text; format='c3d' (--format c3d) reads it",
                                 path=path)
    check_line_lengths(raw, path)  # before the text is split into lines and fields
    text = decode_text(raw, path)
    return f, text, None


def load_points(path, format=None, *, frame_rate=None, joint_map=None, time_units=None, units=None, up_axis=None) -> PointRecording:
    """Read a position recording (any format but ``"angles"``) without cleaning or retargeting."""
    from .._files import input_path

    p = input_path(path, "load_points")
    _check_joint_map(joint_map, p)
    fmt, text, raw = _read(p, format)
    if fmt == "bvh":
        rec = read_bvh(p, joint_map=joint_map, frame_rate=frame_rate, units=units, up_axis=up_axis)
    elif fmt == "msr3d":
        rec = parse_msr3d(text, p, frame_rate=frame_rate)
    elif fmt == "kinect":
        rec = parse_kinect_v1(text, p, time_units=time_units)
    elif fmt == "positions":
        rec = parse_positions(text, p, joint_map=joint_map, frame_rate=frame_rate, time_units=time_units, units=units, up_axis=up_axis)
    elif fmt == "trc":
        rec = parse_trc(text, p, joint_map=joint_map, frame_rate=frame_rate, units=units, up_axis=up_axis)
    elif fmt == "qualisys":
        rec = parse_qualisys_tsv(text, p, joint_map=joint_map, frame_rate=frame_rate, units=units, up_axis=up_axis)
    elif fmt == "c3d":
        rec = parse_c3d(raw, p, joint_map=joint_map, frame_rate=frame_rate, units=units, up_axis=up_axis)
    else:
        raise DemonstrationError("an angle table holds no positions; use load_demonstration", path=p)
    if joint_map and fmt in ("msr3d", "kinect"):
        rec.source["joint_map_ignored"] = True
    rec.source["path"] = p
    return rec


def _check_joint_map(joint_map, path) -> None:
    """A joint_map maps file names (str) to canonical points; anything else is an error now, not
    a point that silently never arrives."""
    if joint_map is None:
        return
    if not isinstance(joint_map, Mapping):
        raise DemonstrationError(f"joint_map must map file joint names to points, got {type(joint_map).__name__}", path=path)
    for name, point in joint_map.items():
        if not isinstance(name, str) or point not in CANONICAL_POINTS:
            raise DemonstrationError(f"joint_map must map {name!r} to one of pcpg's points ({', '.join(CANONICAL_POINTS)}), "
                                     f"not {point!r}", path=path)


def _unrecognised(rec) -> str:
    """``; not recognised in the file: A, B, ...``: the file's names nothing mapped, for the message
    about a missing point (empty when the format has fixed names or every name was mapped)."""
    joints = rec.source.get("joints")
    if not joints:
        return ""
    mapped = rec.source.get("joint_map", {})
    left = [n for n in joints if n not in mapped]
    if not left:
        return ""
    shown = ", ".join(left[:12]) + (f" and {len(left) - 12} more" if len(left) > 12 else "")
    return f"; not recognised in the file: {shown}"


def _located(path, func, *args):
    """``func(*args)``; a DemonstrationError it raises without a file gets ``path``."""
    try:
        return func(*args)
    except DemonstrationError as exc:
        if exc.path is not None:
            raise
        raise DemonstrationError(str(exc), path=path) from None


def load_demonstration(
    path,
    format: str | None = None,
    *,
    arms: str = "both",
    mirror: bool = False,
    units: str | None = None,
    up_axis=None,
    frame_rate: float | None = None,
    joint_map: dict | None = None,
    angle_units: str = "rad",
    time_units: str | None = None,
    clean: bool = True,
    min_confidence: float = 0.5,
    max_gap: float = 0.5,
    lowpass_hz: float | None = 6.0,
    trim: bool = True,
    resample_rate: float | None = None,
    wrist: bool = True,
) -> Demonstration:
    """Load a recording as NAO arm joint angles.

    Parameters
    ----------
    path : str or path-like
    format : str, optional
        One of :data:`FORMATS` (aliases ``"real3d"``, ``"msr"``); detected when None.
    arms : {"both", "left", "right"}
        NAO arms to produce.
    mirror : bool
        The robot mirrors the person (its left arm follows the person's right arm).
    units : {"m", "cm", "mm"}, optional
        Position unit; detected from the shoulder width when None (angles do not depend on it).
    up_axis : str or 3-vector, optional
        Vertical axis (``"y"``, ``"+z"``, ``"-y"``...). Needed only when the file has neither hips
        nor spine; Kinect and MSR files are y up, BVH files are assumed y up.
    frame_rate : float, optional
        Frame rate of files without timestamps (MSR: 15 fps by default; tables without a time
        column), or an override of a BVH file's Frame Time.
    joint_map : dict, optional
        File joint name -> canonical point (``"LShoulder"``...) for position tables and BVH.
    angle_units : {"rad", "deg"}
        Unit of an angle table.
    time_units : {"s", "ms", "us"}, optional
        Unit of the timestamps; detected from the sampling interval when None.
    clean : bool
        Resample, fill or cut gaps, low-pass and trim (see :mod:`pcpg.cleaning`). Without it the
        samples are used as they are (untracked samples included) and only clipped.
    min_confidence : float
        Samples of a point below this confidence count as missing.
    max_gap : float
        Longest gap (s) filled by interpolation; longer gaps are cut.
    lowpass_hz : float or None
        Cut-off of the zero-phase low-pass (None: no filter).
    trim : bool
        Cut the raise into and the lowering out of the rhythm.
    resample_rate : float, optional
        Rate of the uniform grid (Hz); the median sampling rate when None.
    wrist : bool
        Include the WristYaw columns (held at 0, see :mod:`pcpg.retarget`).

    Raises
    ------
    DemonstrationError
        For every problem with the file or the options; the message names the file and, where it
        applies, the line.
    TypeError
        ``path`` is not a file name (None, a number).
    """
    from .._files import input_path

    p = input_path(path, "load_demonstration")
    for name, value, allow_none in (
        ("frame_rate", frame_rate, True),
        ("resample_rate", resample_rate, True),
        ("lowpass_hz", lowpass_hz, True),
        ("max_gap", max_gap, False),
    ):
        if value is None and allow_none:
            continue
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)) \
                or not np.isfinite(value) or value <= 0:
            raise DemonstrationError(f"{name} must be a positive number, got {value!r}", path=p)
        if name in ("frame_rate", "resample_rate") and not MIN_RATE <= value <= MAX_RATE:
            raise DemonstrationError(f"{name} must lie in [{MIN_RATE:g}, {MAX_RATE:g}] Hz, got {value!r}", path=p)
    if isinstance(min_confidence, (bool, np.bool_)) or not isinstance(min_confidence, (int, float, np.number)) \
            or not 0.0 <= min_confidence <= 1.0:
        raise DemonstrationError(f"min_confidence must be a number in [0, 1], got {min_confidence!r}", path=p)
    if arms not in ("both", "left", "right"):
        raise DemonstrationError(f"arms must be 'both', 'left' or 'right', got {arms!r}", path=p)
    if units is not None and units not in _UNITS:
        raise DemonstrationError(f"units must be one of m, cm, mm, got {units!r}", path=p)
    if up_axis is not None:  # checked even when the torso points make it unnecessary
        from ..retarget import parse_up_axis

        try:
            parse_up_axis(up_axis)
        except (ValueError, TypeError) as exc:
            raise DemonstrationError(str(exc), path=p) from None
    fmt, text, _ = _read(p, format)
    opts = dict(clean=clean, max_gap=max_gap, lowpass_hz=lowpass_hz, trim=trim, resample_rate=resample_rate)
    if fmt == "angles":
        t, a, names, info = parse_angles(text, p, angle_units=angle_units, frame_rate=frame_rate, time_units=time_units)
        return _angles_to_demonstration(t, a, names, {**info, "path": p}, arms=arms, mirror=mirror, wrist=wrist, **opts)
    rec = load_points(p, fmt, frame_rate=frame_rate, joint_map=joint_map, time_units=time_units, units=units, up_axis=up_axis)
    return points_to_demonstration(
        rec, arms=arms, mirror=mirror, up_axis=up_axis, units=units, min_confidence=min_confidence, wrist=wrist, **opts
    )


def _detect_units(width: float) -> str:
    # closest (log scale) to a 0.36 m shoulder width
    return min(_UNITS, key=lambda u: abs(np.log(max(width * _UNITS[u], 1e-12) / 0.36)))


def _detect_up(pts) -> str | None:
    lower = pts.get("Hips", pts.get("Spine"))
    if lower is None:
        return None
    v = np.median(0.5 * (pts["LShoulder"] + pts["RShoulder"]) - lower, axis=0)
    k = int(np.argmax(np.abs(v)))
    return ("+" if v[k] > 0 else "-") + "xyz"[k]


def _without_time_jumps(time, max_gap, report, path) -> slice:
    """Longest stretch of samples without a jump in time longer than ``max_gap`` (and than 10
    sampling intervals): a pause in the recording is a long gap, cut like one."""
    if time.size < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({time.size}); need at least {MIN_FRAMES}", path=path)
    dt = np.diff(time)
    report.recorded_s = float(time[-1] - time[0])
    limit = max(max_gap, 10.0 * float(np.median(dt)))
    jumps = np.flatnonzero(dt > limit)
    if jumps.size == 0:
        return slice(0, time.size)
    bounds = np.concatenate([[0], jumps + 1, [time.size]])
    k = int(np.argmax(np.diff(bounds)))
    start, stop = int(bounds[k]), int(bounds[k + 1])
    if stop - start < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({stop - start}) between pauses of the timestamps", path=path)
    report.dropped_input_frames = int(time.size - (stop - start))
    report.paused_s = float(report.recorded_s - (time[stop - 1] - time[start]))
    report.notes.append(
        f"timestamps pause {jumps.size} time(s) (longest {dt.max():.3g} s); kept input frames {start}..{stop - 1}"
    )
    return slice(start, stop)


def _trim(time, angles, names, rate, report, trim):
    if not trim:
        report.rhythm = {"reason": "not requested"}
        return 0, time.size
    # the yaw joints are ill-conditioned near a straight elbow (noise at rest): leave them out
    use = [i for i, n in enumerate(names) if not n.endswith("Yaw")] or list(range(len(names)))
    seg = detect_rhythmic_segment(angles[:, use], rate)
    start, stop = seg["start"], seg["stop"]
    report.rhythm = {
        "period": seg["period"],
        "strength": float(seg["strength"]),
        "trimmed_start_s": float(start / rate),
        "trimmed_end_s": float((time.size - stop) / rate),
        "reason": seg["reason"],
    }
    return start, stop


#: The hands' figures are kept for lags up to this (s): nine times the default band's longest period
#: (6.67 s); a long take's peaks beyond it would only fill the record (pcpg.learning.hand_repetition
#: does not judge a slower rhythm).
HAND_MAX_LAG_S = 60.0


def _hand_repetition(time, pts, sides, rate) -> dict:
    """The peaks of each hand coordinate's autocorrelation relative to its shoulder over the whole
    cleaned recording (CleaningReport.hands): the hand and the wrist (either may be missing, when
    the cleaning dropped a point tracked in too few frames) of each side of the person that the
    robot's arms follow."""
    peaks = {}
    for s in sides:
        for hand in (s + "Hand", s + "Wrist"):
            if hand not in pts:
                continue
            path = pts[hand] - pts[s + "Shoulder"]
            for k, axis in enumerate("xyz"):
                peaks[f"{hand} {axis}"] = repetition_peaks(path[:, k], rate, max_lag_s=HAND_MAX_LAG_S)
    duration = float(time[-1] - time[0])
    return {"duration_s": duration, "max_lag_s": min(0.75 * duration, HAND_MAX_LAG_S), "peaks": peaks}


def points_to_demonstration(
    rec: PointRecording,
    *,
    arms="both",
    mirror=False,
    up_axis=None,
    units=None,
    clean=True,
    min_confidence=0.5,
    max_gap=0.5,
    lowpass_hz=6.0,
    trim=True,
    resample_rate=None,
    wrist=True,
) -> Demonstration:
    """Clean and retarget a :class:`PointRecording` (see :func:`load_demonstration`)."""
    path = rec.source.get("path")
    pts = dict(rec.points)
    conf = dict(rec.confidence)
    report = CleaningReport(input_frames=int(rec.time.size))
    for req in ("LShoulder", "RShoulder"):
        if req not in pts:
            raise DemonstrationError(
                f"no {req} positions (points found: {', '.join(sorted(pts)) or 'none'}{_unrecognised(rec)}); "
                "name the joints as in docs/formats.md or pass joint_map=",
                path=path,
            )
    if rec.time.size < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({rec.time.size}); need at least {MIN_FRAMES}", path=path)
    up = up_axis if up_axis is not None else rec.up_axis
    valid = {k: conf[k] >= min_confidence if k in conf else np.ones(rec.time.size, bool) for k in pts}
    valid = {k: v & ~np.all(pts[k] == 0, axis=1) for k, v in valid.items()}

    swapped = False
    if rec.sides == "camera":
        ok = valid["LShoulder"] & valid["RShoulder"]
        if ok.sum() >= 1:
            sub = {k: v[ok] for k, v in pts.items() if k in ("LShoulder", "RShoulder", "Hips", "Spine")}
            try:
                swapped = labels_mirrored(sub, up)
            except ValueError:
                swapped = False
        if swapped:
            pts, conf, valid = _swap_sides(pts), _swap_sides(conf), _swap_sides(valid)
    human = [("R" if s == "L" else "L") if mirror else s for s in ("L", "R") if arms == "both" or arms[0].upper() == s]
    required = ["LShoulder", "RShoulder"] + [h + j for h in human for j in ("Elbow", "Wrist")]
    for r in required:
        if r not in pts:
            raise DemonstrationError(
                f"no {r} positions for the {'mirrored ' if mirror else ''}{arms} arm(s) "
                f"(points found: {', '.join(sorted(pts))}{_unrecognised(rec)}); pass joint_map= or choose arms=",
                path=path,
            )
    report.invalid = {k: int((~v).sum()) for k, v in valid.items()}

    time = np.asarray(rec.time, dtype=float)
    if clean:
        keep = _without_time_jumps(time, max_gap, report, path)
        time = time[keep]
        pts = {k: v[keep] for k, v in pts.items()}
        valid = {k: v[keep] for k, v in valid.items()}
        grid, rate, irregular = _located(path, uniform_grid, time, resample_rate)
        report.irregular = irregular
        if grid.size < MIN_FRAMES:
            raise DemonstrationError(f"too few frames ({grid.size}) after resampling", path=path)
        good_all = np.ones(grid.size, dtype=bool)
        new_pts, filled = {}, {}
        resampled = {k: fill_gaps(time, pts[k], valid[k], grid, max_gap) for k in pts}
        for k, partner in (("LShoulder", "RShoulder"), ("RShoulder", "LShoulder")):
            vals, good, nf = resampled[k]
            # a shoulder hidden longer than max_gap (a hand in front of it), placed from the other
            vals, good, bridged = bridge_from_partner(vals, good, resampled[partner][0], resampled[partner][1])
            resampled[k] = (vals, good, nf + bridged)
            if bridged:
                report.notes.append(f"{k} hidden in {bridged} samples beyond the fill limit: placed from {partner} "
                                    "(the shoulder-to-shoulder vector interpolated across the gap)")
        for k in list(pts):
            vals, good, nf = resampled[k]
            if k in required:
                if good.sum() < MIN_FRAMES:
                    raise DemonstrationError(
                        f"{k} is tracked in too few frames ({int(valid[k].sum())} of {time.size}) "
                        f"at min_confidence={min_confidence:g}",
                        path=path,
                    )
                good_all &= good
                filled[k] = nf
                new_pts[k] = vals
            elif good.mean() >= 0.5:
                filled[k] = nf
                new_pts[k] = vals
            else:
                report.notes.append(f"{k} dropped: tracked in {good.mean():.0%} of the frames")
        start, stop = longest_run(good_all)
        if stop - start < MIN_FRAMES:
            raise DemonstrationError(
                f"too few frames ({stop - start}) in the longest stretch where the arms are tracked", path=path
            )
        report.dropped_gaps = int(grid.size - (stop - start))
        grid = grid[start:stop]
        pts = {}
        for k, v in new_pts.items():
            pts[k], used = _located(path, lowpass, v[start:stop], rate, lowpass_hz)
        report.lowpass_hz = used if new_pts else None
        report.filled = filled
        time = grid
    else:
        rate = (time.size - 1) / (time[-1] - time[0])
        report.recorded_s = float(time[-1] - time[0])
        report.notes.append("not cleaned")
    report.sample_rate = float(rate)

    width = float(np.median(np.linalg.norm(pts["LShoulder"] - pts["RShoulder"], axis=1)))
    if not width > 0:
        raise DemonstrationError("the two shoulders coincide; not a skeleton", path=path)
    unit = units or rec.units or _detect_units(width)
    detected_up = _detect_up(pts)
    try:
        res = retarget_arms(pts, arms=arms, mirror=mirror, up_axis=up, sides="labels", wrist=wrist, frame_rate=rate)
    except ValueError as exc:
        raise DemonstrationError(f"cannot retarget: {exc}; pass up_axis= (the vertical axis of the file)", path=path) from None
    angles = res.angles
    start, stop = (0, time.size)
    if clean:
        report.hands = _hand_repetition(time, pts, human, rate)
        start, stop = _trim(time, angles, res.joint_names, rate, report, trim)
    else:
        report.rhythm = {"reason": "not cleaned"}
    time, angles = time[start:stop], angles[start:stop]
    figures = res.report(start, stop)  # over the kept frames
    report.clipped = figures["clipped"]
    report.at_limit = figures["at_limit"]
    report.max_excess_deg = figures["max_excess_deg"]
    report.retarget_error = figures["retarget_error"]
    report.output_frames = int(time.size)
    report.dropped = int(report.dropped_gaps + start + (res.angles.shape[0] - stop)) if clean else 0
    report.segment = (float(time[0]), float(time[-1]))
    source = dict(rec.source)
    source.update(
        units=unit,
        units_declared=bool(units or rec.units),
        up_axis=up if up is not None else detected_up,
        up_axis_detected=detected_up,
        shoulder_width_m=width * _UNITS[unit],
        sides_swapped=swapped,
        torso_up_from=res.torso_up_from,
        singular_held=res.held,
        arms=arms,
        mirror=bool(mirror),
        frame_rate=source.get("frame_rate", float(1.0 / np.median(np.diff(rec.time)))),
        wrist_yaw="held at 0 (not observable from the points)" if wrist else "omitted",
    )
    return Demonstration(time - time[0], angles, res.joint_names, source, report.as_dict())


def _angles_to_demonstration(t, a, names, source, *, arms, mirror, wrist, clean, max_gap, lowpass_hz, trim, resample_rate):
    path = source.get("path")
    report = CleaningReport(input_frames=int(t.size))
    if mirror:
        a, names = mirror_angles(a, names)
    keep = [i for i, n in enumerate(names) if (arms == "both" or n[0] == arms[0].upper()) and (wrist or not n.endswith("WristYaw"))]
    if not keep:
        raise DemonstrationError(f"no joints of the {arms} arm(s) in the table ({', '.join(names)})", path=path)
    a, names = a[:, keep], tuple(names[i] for i in keep)
    if clean:
        keep = _without_time_jumps(t, max_gap, report, path)
        t, a = t[keep], a[keep]
        grid, rate, irregular = _located(path, uniform_grid, t, resample_rate)
        report.irregular = irregular
        if grid.size < MIN_FRAMES:
            raise DemonstrationError(f"too few frames ({grid.size}) after resampling", path=path)
        a = np.column_stack([np.interp(grid, t, a[:, k]) for k in range(a.shape[1])])
        a, report.lowpass_hz = _located(path, lowpass, a, rate, lowpass_hz)
        t = grid
    else:
        rate = (t.size - 1) / (t[-1] - t[0])
        report.recorded_s = float(t[-1] - t[0])
        report.notes.append("not cleaned")
    report.sample_rate = float(rate)
    unclipped = a
    a, _, _ = clip_to_limits(a, names)
    start, stop = _trim(t, a, names, rate, report, trim and clean) if clean else (0, t.size)
    if not clean:
        report.rhythm = {"reason": "not cleaned"}
    report.dropped = int(start + t.size - stop)
    t, a = t[start:stop], a[start:stop]
    _, counts, worst = clip_to_limits(unclipped[start:stop], names)  # over the kept frames
    report.clipped = counts
    report.at_limit = {k: c / max(1, stop - start) for k, c in counts.items()}
    report.max_excess_deg = {k: float(np.degrees(v)) for k, v in worst.items()}
    report.output_frames = int(t.size)
    report.segment = (float(t[0]), float(t[-1]))
    source.update(arms=arms, mirror=bool(mirror))
    return Demonstration(t - t[0], a, names, source, report.as_dict())
