"""Shared pieces of the loaders: the point recording they produce and careful text parsing."""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass, field

import numpy as np

from ..errors import DemonstrationError

__all__ = ["PointRecording", "read_text", "read_bytes", "decode_text", "decode_head", "parse_floats", "split_fields",
           "MIN_FRAMES", "MAX_ABS_VALUE", "DETECT_BYTES", "MAX_HEADER_CHARS", "MAX_LINE_BYTES", "check_line_lengths"]

MIN_FRAMES = 10
"""Fewest frames a recording must hold (before and after cleaning)."""

MAX_ABS_VALUE = 1e7
"""Largest magnitude accepted for a position or angle value (anything larger is corrupt)."""


@dataclass
class PointRecording:
    """3D positions of skeleton points as read from a file, before cleaning.

    Attributes
    ----------
    time : ndarray, shape (T,)
        Sample times (s), strictly increasing, possibly irregular.
    points : dict of str to ndarray, shape (T, 3)
        Positions keyed by the canonical point names of :data:`pcpg.retarget.POINT_NAMES`, in the
        file's unit and axes.
    confidence : dict of str to ndarray, shape (T,)
        Tracking confidence in [0, 1] per point (0: not tracked).
    units : str or None
        ``"m"``, ``"cm"``, ``"mm"`` or None when the file does not say.
    up_axis : str or None
        Vertical axis of the file's frame when known (``"+y"``...).
    sides : str
        ``"labels"`` (trust the left/right labels) or ``"camera"`` (subject faces the sensor at the
        origin; decide the sides geometrically).
    source : dict
        What the loader knows (path, format, frame rate, joint names, ...).
    """

    time: np.ndarray
    points: dict
    confidence: dict
    units: str | None = None
    up_axis: str | None = None
    sides: str = "labels"
    source: dict = field(default_factory=dict)


def read_text(path) -> str:
    """Text of ``path``; DemonstrationError for a missing, unreadable, binary or empty file."""
    p = os.fspath(path)
    raw = read_bytes(p)
    check_line_lengths(raw, p)
    return decode_text(raw, p)


#: Bytes of a recording's beginning that format detection reads (1 MiB): the format shows in the
#: first bytes (C3D), in a JSON document's opening, or in the first data line.
DETECT_BYTES = 1024 * 1024

#: Longest first data line format detection looks at (characters): a header of a format pcpg
#: reads (80 Kinect columns, a marker table of a thousand names) is well within 64 KiB.
MAX_HEADER_CHARS = 64 * 1024


def read_bytes(path, limit: int | None = None) -> bytes:
    """Bytes of ``path`` (the first ``limit`` of them when given); DemonstrationError for a
    missing, unreadable or too large file, or one that is not a regular file."""
    from .._files import MAX_INPUT_BYTES, file_kind

    p = os.fspath(path)
    if not os.path.lexists(p):
        raise DemonstrationError("file not found", path=p)
    if not os.path.exists(p):
        raise DemonstrationError(f"is a symbolic link to a missing file ({os.readlink(p)})", path=p)
    if os.path.isdir(p):
        raise DemonstrationError("is a directory, not a recording", path=p)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise DemonstrationError(f"cannot read file ({exc.strerror})", path=p) from None
    if not stat.S_ISREG(st.st_mode):  # a FIFO blocks, /dev/zero reads until memory runs out
        raise DemonstrationError(f"is {file_kind(st.st_mode)}, not a regular file; give a recording file",
                                 path=p)
    if st.st_size > MAX_INPUT_BYTES:
        raise DemonstrationError(f"{st.st_size / 2**20:.0f} MiB is larger than the {MAX_INPUT_BYTES // 2**20} MiB "
                                 "a recording may have", path=p)
    want = MAX_INPUT_BYTES + 1 if limit is None else min(int(limit), MAX_INPUT_BYTES + 1)
    try:
        with open(p, "rb") as fh:
            # the size first: read(n) sets n bytes aside before it reads, 512 MiB for any recording
            raw = fh.read(min(want, st.st_size + 1))
            if len(raw) == st.st_size + 1 < want:  # it grew since: read on, within the bound
                raw += fh.read(want - len(raw))
    except OSError as exc:
        raise DemonstrationError(f"cannot read file ({exc.strerror})", path=p) from None
    if len(raw) > MAX_INPUT_BYTES:
        raise DemonstrationError(f"larger than the {MAX_INPUT_BYTES // 2**20} MiB a recording may have", path=p)
    return raw


#: Longest line of a text recording (bytes): a row of a thousand markers is some 30 kB. Checked
#: on the bytes before the text is split into lines and fields (a 256 MB line split into fields
#: took gigabytes).
MAX_LINE_BYTES = 1024 * 1024


def check_line_lengths(raw: bytes, path, limit: int = MAX_LINE_BYTES, chunk: int = 4 * 1024 * 1024) -> None:
    """DemonstrationError naming the line when a line of ``raw`` (ended by ``\\n`` or ``\\r``) is
    longer than ``limit`` bytes; looked at in chunks, so that it costs no copy of the file."""

    def number(first: int) -> int:  # of the line starting at byte ``first``, counted as str.splitlines does
        ends = 0
        for at in range(0, first, chunk):
            c = np.frombuffer(raw, dtype=np.uint8, count=min(chunk, first - at), offset=at)
            ends += int(np.count_nonzero(c == 10)) + int(np.count_nonzero(c == 13))
        crlf = sum(raw.count(b"\r\n", at, min(at + chunk + 1, first)) for at in range(0, first, chunk))
        return ends - crlf + 1

    def refuse(first: int, length: int | None):
        size = f" ({length:,} bytes)" if length is not None else ""
        raise DemonstrationError(f"a line longer than {limit // 1024} KiB{size}; no row of a recording pcpg reads is",
                                 path=path, line=number(first))

    start = 0  # offset of the current line's first byte
    for offset in range(0, len(raw), chunk):
        stop = min(offset + chunk, len(raw))
        codes = np.frombuffer(raw, dtype=np.uint8, count=stop - offset, offset=offset)
        ends = np.flatnonzero((codes == 10) | (codes == 13)) + offset
        if ends.size:
            firsts = np.concatenate([[start], ends[:-1] + 1])
            lengths = ends - firsts
            long = np.flatnonzero(lengths > limit)
            if long.size:
                refuse(int(firsts[long[0]]), int(lengths[long[0]]))
            start = int(ends[-1]) + 1
        if stop - start > limit:  # the line going on past this chunk, or the last one
            refuse(start, None)


def decode_head(raw: bytes, path, complete: bool) -> str:
    """The text of a recording's first bytes ``raw`` (``complete``: they are the whole file), as
    :func:`decode_text` reads it; a character cut at the end of an incomplete head is left out."""
    if complete:
        return decode_text(raw, path)
    if b"\x00" in raw:
        return decode_text(raw, path)  # the message about binary data
    try:
        raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        if exc.start < len(raw) - 3:  # not just a character cut by the end of the head
            return decode_text(raw, path)
        raw = raw[: exc.start]
    return decode_text(raw, path) if raw.strip() else ""


def decode_text(raw: bytes, path) -> str:
    """``raw`` as the text of a recording; DemonstrationError for binary, non-UTF-8 or empty data."""
    p = os.fspath(path) if path is not None else None
    if b"\x00" in raw:
        raise DemonstrationError("binary data (NUL bytes) in a text recording", path=p)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise DemonstrationError("not UTF-8 text", path=p, line=line) from None
    if not text.strip():
        raise DemonstrationError("empty file", path=p)
    return text


_SPLIT = re.compile(r"[,\s;]+")


def split_fields(line: str) -> list[str]:
    """Fields of a line separated by commas, semicolons, tabs or spaces."""
    s = line.strip()
    if not s:
        return []
    return [f for f in _SPLIT.split(s) if f != ""] if "," not in s else [f.strip() for f in s.split(",")]


def parse_floats(fields, path, line: int, *, what: str = "value", limit: float | None = MAX_ABS_VALUE) -> list[float]:
    """Parse ``fields`` as floats; DemonstrationError naming the line and column otherwise."""
    out = []
    for k, f in enumerate(fields):
        try:
            if "_" in f:  # Python's float() reads "1_0" as 10; no recording format does
                raise ValueError(f)
            v = float(f)
        except ValueError:
            shown = f if len(f) <= 30 else f[:27] + "..."
            raise DemonstrationError(f"text {shown!r} in numeric field (column {k + 1})", path=path, line=line) from None
        if not np.isfinite(v):
            raise DemonstrationError(f"{what} {f!r} is not finite (column {k + 1})", path=path, line=line)
        if limit is not None and abs(v) > limit:
            raise DemonstrationError(f"{what} {f!r} is out of range (column {k + 1})", path=path, line=line)
        out.append(v)
    return out


def data_lines(text: str):
    """(line number, stripped line) of the non-blank lines that are not ``#`` comments."""
    for i, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if s and not s.startswith("#"):
            yield i, s


def is_number(s: str) -> bool:
    if "_" in s:
        return False
    try:
        float(s)
    except ValueError:
        return False
    return True


def timestamps_to_seconds(ts: np.ndarray, path, declared: str | None, lines=None) -> tuple[np.ndarray, str]:
    """Seconds from the first timestamp; units declared (``"s"``, ``"ms"``, ``"us"``) or detected.

    Detection: the median interval is taken to be a frame interval between 1 ms and 1 s.
    """
    ts = np.asarray(ts, dtype=float)
    if ts.size < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({ts.size}); need at least {MIN_FRAMES}", path=path)
    d = np.diff(ts)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        ln = lines[bad[0] + 1] if lines is not None else None
        raise DemonstrationError("timestamps must increase from one frame to the next", path=path, line=ln)
    scale = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
    if declared is not None:
        if declared not in scale:
            raise DemonstrationError(f"time_units must be one of {', '.join(scale)}, got {declared!r}", path=path)
        unit = declared
    else:
        med = float(np.median(d))
        if med <= 1.0:
            unit = "s"
        elif med <= 1e3:
            unit = "ms"
        elif med <= 1e6:
            unit = "us"
        else:
            unit = "ns"
    t = (ts - ts[0]) * scale[unit]
    if np.any(np.diff(t) <= 0):
        raise DemonstrationError("timestamps are too close together to resolve", path=path)
    return t, unit
