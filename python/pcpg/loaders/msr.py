"""MSR Action3D "Real3D" skeleton text: one ``x y z c`` line per joint, 20 lines per frame.

Positions in metres in the camera frame (y up, depth along z), ``c`` a tracking confidence in
[0, 1]. There are no timestamps: the frame rate is declared (``frame_rate``) or 15 fps.

Joint order (0-based), with the labels pcpg gives them: 0 LShoulder, 1 RShoulder, 2 Neck,
3 Spine, 4 LHip, 5 RHip, 6 Hips (hip centre), 7 LElbow, 8 RElbow, 9 LWrist, 10 RWrist, 11 LHand,
12 RHand, 13-18 legs (not used), 19 Head. The labels of such recordings may be mirrored, so the
loader marks the sides as ``"camera"``: the retargeting decides left and right geometrically,
from the torso's facing direction (the subject faces the sensor).
"""

from __future__ import annotations

import numpy as np

from ..errors import DemonstrationError
from ._common import MAX_ABS_VALUE, MIN_FRAMES, PointRecording, data_lines, parse_floats, read_text, split_fields

__all__ = ["read_msr3d", "parse_msr3d", "MSR_JOINTS", "DEFAULT_FRAME_RATE"]

DEFAULT_FRAME_RATE = 15.0
N_JOINTS = 20

MSR_JOINTS = (
    "LShoulder", "RShoulder", "Neck", "Spine", "LHip", "RHip", "Hips", "LElbow", "RElbow",
    "LWrist", "RWrist", "LHand", "RHand", "LKnee", "RKnee", "LAnkle", "RAnkle", "LFoot", "RFoot", "Head",
)  # fmt: skip

_USED = ("LShoulder", "RShoulder", "Neck", "Spine", "Hips", "LElbow", "RElbow", "LWrist", "RWrist", "LHand", "RHand", "Head", "LHip", "RHip")


def _fast_rows(text: str) -> np.ndarray | None:
    """All values of a plain file (numbers separated by white space, four a line, no comments, no
    underscores) as an (n, 4) array, parsed in one pass: a line-by-line parse holds every value
    as a Python float and took 1.8 GB for a 138 MB file. None when the file is not that plain;
    the careful parse then says which line is wrong."""
    if "#" in text or "_" in text or "," in text or ";" in text:
        return None
    lines = text.count("\n") + (0 if text.endswith("\n") else 1)
    try:
        values = np.fromstring(text, dtype=float, sep=" ")
    except ValueError:
        return None
    if values.size != 4 * lines or not np.all(np.isfinite(values)) or np.any(np.abs(values) > MAX_ABS_VALUE):
        return None
    return values.reshape(-1, 4)


def parse_msr3d(text: str, path=None, *, frame_rate: float | None = None) -> PointRecording:
    a = _fast_rows(text)
    lines = None
    if a is None:
        rows, lines = [], []
        for ln, s in data_lines(text):
            f = split_fields(s)
            if len(f) != 4:
                raise DemonstrationError(f"expected 4 columns 'x y z c', found {len(f)}", path=path, line=ln)
            rows.append(parse_floats(f, path, ln))
            lines.append(ln)
        a = np.asarray(rows, dtype=float).reshape(-1, 4)
        del rows
    n = a.shape[0]
    if n == 0:
        raise DemonstrationError("no data lines", path=path)
    if n % N_JOINTS:
        raise DemonstrationError(
            f"{n} joint lines is not a whole number of {N_JOINTS}-joint frames (last frame incomplete)", path=path
        )
    a = a.reshape(-1, N_JOINTS, 4)
    T = a.shape[0]
    if T < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({T}); need at least {MIN_FRAMES}", path=path)
    conf = a[:, :, 3]
    bad = np.flatnonzero((conf < 0) | (conf > 1))
    if bad.size:
        k = int(bad[0])
        raise DemonstrationError(f"confidence {conf.flat[k]:g} outside [0, 1]", path=path,
                                 line=lines[k] if lines is not None else k + 1)
    rate = DEFAULT_FRAME_RATE if frame_rate is None else float(frame_rate)
    time = np.arange(T) / rate
    points, confidence = {}, {}
    untracked = np.all(a[:, :, :3] == 0, axis=2)
    for j, name in enumerate(MSR_JOINTS):
        if name in _USED:
            points[name] = a[:, j, :3].copy()
            confidence[name] = np.where(untracked[:, j], 0.0, conf[:, j])
    return PointRecording(
        time=time,
        points=points,
        confidence=confidence,
        units="m",
        up_axis="+y",
        sides="camera",
        source={"format": "msr3d", "frame_rate": rate, "frame_rate_declared": frame_rate is not None, "input_frames": T},
    )


def read_msr3d(path, *, frame_rate: float | None = None) -> PointRecording:
    return parse_msr3d(read_text(path), path, frame_rate=frame_rate)
