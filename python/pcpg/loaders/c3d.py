"""C3D, the binary file of optical motion capture (Vicon, Qualisys, Motion Analysis, OptiTrack).

A C3D file is made of 512-byte blocks: a header block (the number of markers, the first and last
frame, the scale and the frame rate), the parameter section (groups of named parameters; pcpg reads
``POINT:LABELS``, ``POINT:UNITS``, ``POINT:RATE``, ``POINT:SCALE``, ``POINT:USED`` and
``POINT:FRAMES``) and the frames: per frame X, Y, Z and a residual word per marker, then the analog
samples, which pcpg skips. Values are 16-bit integers times ``POINT:SCALE`` when the scale is
positive, 32-bit floats when it is negative; the processor byte of the parameter section says how
the numbers are stored (Intel: little-endian IEEE; DEC: little-endian words, VAX floats; MIPS:
big-endian IEEE). A negative residual marks a marker the cameras lost in that frame, as does 0 0 0
in older files; both are gaps for the cleaning to fill. Marker names go through the name table
(Plug-in Gait, ISB; a ``Subject:`` prefix is dropped; ``joint_map=`` for others).
"""

from __future__ import annotations

import numpy as np

from ..errors import DemonstrationError
from ._common import MAX_ABS_VALUE, MIN_FRAMES, PointRecording
from .mocap import _markers, _units

__all__ = ["is_c3d", "parse_c3d"]

BLOCK = 512
_KEY = 0x50  # the second byte of every C3D file
_PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}


def is_c3d(raw: bytes) -> bool:
    """Whether ``raw`` starts as a C3D file: the parameter section's block (2 in practice; never a
    printable character or a line end, as a text file would start), then the key byte 0x50."""
    return len(raw) >= 2 and raw[1] == _KEY and 2 <= raw[0] < 32 and raw[0] not in (9, 10, 11, 12, 13)


class _Reader:
    """Numbers of one processor type out of the file's bytes."""

    def __init__(self, raw: bytes, processor: int, path):
        self.raw, self.path = raw, path
        self.dec = processor == 85
        self.end = ">" if processor == 86 else "<"

    def need(self, offset: int, size: int, what: str):
        if offset < 0 or offset + size > len(self.raw):
            raise DemonstrationError(f"the file ends inside the {what} (byte {offset} of {len(self.raw)}): it is cut "
                                     "short", path=self.path)

    def ints(self, offset: int, count: int, what: str, size: int = 2, signed: bool = True) -> np.ndarray:
        self.need(offset, size * count, what)
        kind = {1: "i1", 2: "i2"}[size] if signed else {1: "u1", 2: "u2"}[size]
        return np.frombuffer(self.raw, dtype=self.end + kind, count=count, offset=offset).astype(np.int64)

    def floats(self, offset: int, count: int, what: str) -> np.ndarray:
        self.need(offset, 4 * count, what)
        b = np.frombuffer(self.raw, dtype=np.uint8, count=4 * count, offset=offset)
        with np.errstate(all="ignore"):  # NaN bit patterns are lost markers, not a warning
            if self.dec:  # VAX F-float: its two 16-bit words swapped are an IEEE float four times too large
                b = b.reshape(-1, 2, 2)[:, ::-1, :].reshape(-1)
                return np.frombuffer(b.tobytes(), dtype="<f4").astype(float) / 4.0
            return np.frombuffer(b.tobytes(), dtype=self.end + "f4").astype(float)


def _int8(byte: int) -> int:
    return byte - 256 if byte > 127 else byte


def _parameters(r: _Reader, start: int) -> dict:
    """``{"GROUP:NAME": (type, dims, values)}`` of the parameter section starting at byte ``start``
    (values: a list of strings for characters, else a flat array; dims as stored, first fastest)."""
    blocks = r.raw[start + 2] if start + 2 < len(r.raw) else 0
    limit = min(len(r.raw), start + max(1, blocks) * BLOCK)
    groups, raw_params = {}, []
    pos = start + 4
    while pos + 2 <= limit:
        length, group = _int8(r.raw[pos]), _int8(r.raw[pos + 1])
        if length == 0:
            break
        length = abs(length)
        r.need(pos + 2, length + 2, "parameter section")
        name = r.raw[pos + 2: pos + 2 + length].decode("ascii", "replace").strip().upper()
        at = pos + 2 + length
        step = int(r.ints(at, 1, "parameter section")[0])
        body = at + 2
        if group < 0:
            groups[-group] = name
        else:
            r.need(body, 2, f"parameter {name}")
            kind, ndims = _int8(r.raw[body]), r.raw[body + 1]
            dims = [int(d) for d in r.raw[body + 2: body + 2 + ndims]]
            data = body + 2 + ndims
            count = int(np.prod(dims)) if dims else 1
            if kind == -1:
                r.need(data, count, f"parameter {name}")
                text = r.raw[data: data + count].decode("latin-1")
                width = dims[0] if dims else count
                values = [text[i: i + width].strip() for i in range(0, max(count, 1), max(width, 1))] if width else []
            elif kind == 1:
                values = r.ints(data, count, f"parameter {name}", size=1, signed=False)
            elif kind == 2:
                values = r.ints(data, count, f"parameter {name}")
            elif kind == 4:
                values = r.floats(data, count, f"parameter {name}")
            else:
                raise DemonstrationError(f"parameter {name} has an unknown data type {kind} (C3D knows -1, 1, 2, 4)",
                                         path=r.path)
            raw_params.append((group, name, kind, dims, values))
        if step <= 0:
            break
        pos = at + step
    return {f"{groups.get(g, str(g))}:{n}": (k, d, v) for g, n, k, d, v in raw_params}


def _strings(params, key) -> list[str]:
    """The strings of a character parameter ([] when it is missing or not characters)."""
    kind, _, v = params.get(key, (None, None, []))
    return list(v) if kind == -1 else []


def _number(params, key):
    if key not in params:
        return None
    kind, _, v = params[key]
    if kind == -1 or len(v) == 0:
        return None
    return float(v[0])


def parse_c3d(raw: bytes, path=None, *, joint_map=None, frame_rate=None, units=None, up_axis=None) -> PointRecording:
    """Read the marker trajectories of a C3D file (``raw``: its bytes).

    Frames are 1 / ``POINT:RATE`` apart (the header's rate when the parameter is missing);
    ``frame_rate=`` overrides it. Units are ``POINT:UNITS`` (millimetres when missing) unless
    ``units=`` says otherwise.
    """
    if not is_c3d(raw) or len(raw) < BLOCK:
        raise DemonstrationError("not a C3D file: a C3D file starts with a 512-byte header block whose second byte "
                                 "is 0x50", path=path)
    start = (raw[0] - 1) * BLOCK
    if start + 4 > len(raw):
        raise DemonstrationError(f"the header points to a parameter section at block {raw[0]}, past the end of the "
                                 "file", path=path)
    processor = raw[start + 3]
    if processor not in _PROCESSORS:
        raise DemonstrationError(f"unknown processor type {processor} in the parameter section (C3D knows 84 Intel, "
                                 "85 DEC, 86 MIPS)", path=path)
    r = _Reader(raw, processor, path)
    head = r.ints(2, 9, "header", signed=False)
    points_used, analog_per_frame, first, last = (int(v) for v in head[:4])
    scale = float(r.floats(12, 1, "header")[0])
    data_block = int(r.ints(16, 1, "header", signed=False)[0])
    header_rate = float(r.floats(20, 1, "header")[0])
    params = _parameters(r, start)
    data_start = _number(params, "POINT:DATA_START")  # the header's 16-bit block number stops at 65535
    if data_start is not None and params["POINT:DATA_START"][0] == 2 and int(data_start) % 65536 > 1:
        data_block = int(data_start) % 65536

    used = _number(params, "POINT:USED")
    if used is not None:
        points_used = int(used) % 65536
    labels, more = _strings(params, "POINT:LABELS"), 2  # past 255 markers: LABELS2, LABELS3, ...
    while f"POINT:LABELS{more}" in params:
        labels += _strings(params, f"POINT:LABELS{more}")
        more += 1
    if points_used < 1:
        raise DemonstrationError("the file holds no markers (POINT:USED is 0)", path=path)
    labels = labels[:points_used]
    if len(labels) < points_used:
        raise DemonstrationError(f"POINT:LABELS names {len(labels)} of the {points_used} markers", path=path)
    names, blank = [], 0
    for i, n in enumerate(labels):
        if not n:
            blank += 1
            n = f"marker{i + 1}"
        names.append(n)
    point_scale = _number(params, "POINT:SCALE")
    if point_scale is not None and point_scale != 0.0:
        scale = point_scale
    if not np.isfinite(scale) or scale == 0.0:
        raise DemonstrationError(f"the point scale {scale!r} is neither a float (negative) nor an integer scale "
                                 "(positive)", path=path)
    as_float = scale < 0
    rate = _number(params, "POINT:RATE")
    if rate is None or not (np.isfinite(rate) and rate > 0):
        rate = header_rate
    if frame_rate is None and not (np.isfinite(rate) and rate > 0):
        raise DemonstrationError(f"the frame rate {rate!r} is not a positive number; pass frame_rate=", path=path)
    frames = last - first + 1
    declared = _number(params, "POINT:FRAMES")
    if declared is not None:
        declared = int(declared) % 65536 if params["POINT:FRAMES"][0] == 2 else int(declared)
        frames = max(frames, declared)  # the header's 16-bit frame numbers stop at 65535
    if frames < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({max(frames, 0)}); need at least {MIN_FRAMES}", path=path)
    written = next(iter(_strings(params, "POINT:UNITS")), "")
    unit = units or (_units(written, path, None) if written else "mm")

    size = 4 if as_float else 2
    per_frame = 4 * points_used + analog_per_frame
    offset = (data_block - 1) * BLOCK
    have = (len(raw) - offset) // (size * per_frame) if offset >= 0 else 0
    if data_block < 2 or have < 1:
        raise DemonstrationError(f"no frame data (the header places it at block {data_block}, the file has "
                                 f"{len(raw) // BLOCK} blocks)", path=path)
    if have < frames:
        raise DemonstrationError(f"the file is cut short: the header and POINT:FRAMES promise {frames} frames, the "
                                 f"data holds {have}", path=path)
    count = frames * per_frame
    values = r.floats(offset, count, "frames") if as_float else r.ints(offset, count, "frames").astype(float)
    values = values.reshape(frames, per_frame)[:, :4 * points_used].reshape(frames, points_used, 4)
    with np.errstate(all="ignore"):
        xyz = values[:, :, :3] * (1.0 if as_float else abs(scale))
    residual = values[:, :, 3]
    lost = (residual < 0) | ~np.all(np.isfinite(xyz), axis=2)
    xyz[lost] = np.nan
    wild = np.abs(np.nan_to_num(xyz)) > MAX_ABS_VALUE
    if wild.any():
        f, m, _ = np.argwhere(wild)[0]
        raise DemonstrationError(f"marker {names[m]!r} is at {xyz[f, m].tolist()} in frame {first + f}: out of range",
                                 path=path)
    if frame_rate is not None:
        t, timing = np.arange(frames) / float(frame_rate), {"frame_rate": float(frame_rate)}
    else:
        t, timing = np.arange(frames) / rate, {"frame_rate": float(rate), "times": "frames / POINT:RATE"}
    points, confidence, mapping = _markers(names, xyz.reshape(frames, 3 * points_used), path, joint_map, None)
    source = {"format": "c3d", "joints": names, "joint_map": dict(mapping), "input_frames": frames,
              "declared_rate": float(rate), "processor": _PROCESSORS[processor],
              "storage": "float" if as_float else "integer", "first_frame": first, **timing}
    if blank:
        source["unnamed_markers"] = blank
    return PointRecording(time=t, points=points, confidence=confidence, units=unit, up_axis=up_axis, sides="labels",
                          source=source)
