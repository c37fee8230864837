"""BVH (Biovision hierarchy) motion capture, with forward kinematics to joint positions.

The parser reads the HIERARCHY (ROOT/JOINT/End Site blocks, OFFSET, CHANNELS in any order and any
subset of the six channels per joint) and the MOTION section (``Frames:``, ``Frame Time:``, one
line of channel values per frame). Forward kinematics follows the usual BVH convention: a joint's
local translation is its OFFSET, with the components that have position channels replaced by the
channel values; its local rotation is the product of the rotation channels in the order listed on
the CHANNELS line (``Zrotation Xrotation Yrotation`` gives ``Rz Rx Ry``), angles in degrees;
``world = parent_world * local``. End sites are not needed for the arms and are not returned.

Positions keep the file's unit (often cm) and axes (usually Y up); joint names are mapped to
pcpg's points with the name table of :mod:`pcpg.loaders.names`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import DemonstrationError
from ._common import MIN_FRAMES, PointRecording, parse_floats, read_text
from .names import combine_points, resolve_names

__all__ = ["BvhJoint", "BvhData", "parse_bvh", "read_bvh", "bvh_positions"]

_CHANNELS = {"xposition", "yposition", "zposition", "xrotation", "yrotation", "zrotation"}
_MAX_JOINTS = 10000


@dataclass
class BvhJoint:
    name: str
    parent: int  # index of the parent joint, -1 for a root
    offset: np.ndarray  # (3,)
    channels: list = field(default_factory=list)  # e.g. ["Xposition", ..., "Yrotation"]
    first_channel: int = 0  # index of its first channel in a frame line
    line: int = 0


@dataclass
class BvhData:
    joints: list
    frame_time: float
    motion: np.ndarray  # (F, n_channels)


def parse_bvh(text: str, path=None) -> BvhData:
    lines = text.splitlines()
    toks = []
    motion_line = None
    for ln, line in enumerate(lines, start=1):
        s = line.strip()
        if s.upper() == "MOTION":
            motion_line = ln
            break
        for tok in s.split():
            toks.append((tok, ln))
    if not toks or toks[0][0].upper() != "HIERARCHY":
        raise DemonstrationError("a BVH file starts with HIERARCHY", path=path, line=toks[0][1] if toks else 1)
    if motion_line is None:
        raise DemonstrationError("no MOTION section", path=path, line=len(lines))
    joints: list[BvhJoint] = []
    names = set()
    stack: list[int] = []  # open blocks: joint index, or -2 for an End Site
    pending = None  # (kind, name, line) waiting for "{"
    i = 1
    n_channels = 0
    current = None  # block being filled: joint index or -2

    def need(k, what):
        if i + k >= len(toks):
            raise DemonstrationError(f"hierarchy ends inside {what}", path=path, line=toks[-1][1])

    while i < len(toks):
        tok, ln = toks[i]
        up = tok.upper()
        if up in ("ROOT", "JOINT"):
            if up == "ROOT" and stack:
                raise DemonstrationError("ROOT inside another joint", path=path, line=ln)
            if up == "JOINT" and (not stack or stack[-1] == -2):
                raise DemonstrationError("JOINT outside a joint block", path=path, line=ln)
            need(1, up)
            name = toks[i + 1][0]
            if name in names:
                raise DemonstrationError(f"joint name {name!r} used twice", path=path, line=ln)
            pending = ("joint", name, ln)
            i += 2
            continue
        if up == "END":
            need(1, "End Site")
            if toks[i + 1][0].upper() != "SITE":
                raise DemonstrationError(f"expected 'End Site', found 'End {toks[i + 1][0]}'", path=path, line=ln)
            if not stack or stack[-1] == -2:
                raise DemonstrationError("End Site outside a joint block", path=path, line=ln)
            pending = ("end", None, ln)
            i += 2
            continue
        if tok == "{":
            if pending is None:
                raise DemonstrationError("'{' without ROOT, JOINT or End Site before it", path=path, line=ln)
            kind, name, jl = pending
            pending = None
            if kind == "joint":
                if len(joints) >= _MAX_JOINTS:
                    raise DemonstrationError("too many joints", path=path, line=ln)
                parent = stack[-1] if stack else -1
                joints.append(BvhJoint(name=name, parent=parent, offset=None, line=jl))
                names.add(name)
                stack.append(len(joints) - 1)
            else:
                stack.append(-2)
            current = stack[-1]
            i += 1
            continue
        if pending is not None:
            raise DemonstrationError(f"expected '{{' after {pending[0].replace('joint', 'the joint name')}, found {tok!r}", path=path, line=ln)
        if tok == "}":
            if not stack:
                raise DemonstrationError("'}' without an open block", path=path, line=ln)
            top = stack.pop()
            if top >= 0 and joints[top].offset is None:
                raise DemonstrationError(f"joint {joints[top].name!r} has no OFFSET", path=path, line=joints[top].line)
            i += 1
            continue
        if not stack:
            raise DemonstrationError(f"unexpected {tok!r} outside any joint", path=path, line=ln)
        if up == "OFFSET":
            need(3, "OFFSET")
            vals = parse_floats([t for t, _ in toks[i + 1 : i + 4]], path, ln, what="offset")
            if stack[-1] >= 0:
                j = joints[stack[-1]]
                if j.offset is not None:
                    raise DemonstrationError(f"joint {j.name!r} has two OFFSETs", path=path, line=ln)
                j.offset = np.asarray(vals)
            i += 4
            continue
        if up == "CHANNELS":
            if stack[-1] < 0:
                raise DemonstrationError("CHANNELS inside an End Site", path=path, line=ln)
            need(1, "CHANNELS")
            try:
                n = int(toks[i + 1][0])
            except ValueError:
                raise DemonstrationError(f"channel count {toks[i + 1][0]!r} is not an integer", path=path, line=ln) from None
            if not 0 <= n <= 6:
                raise DemonstrationError(f"channel count {n} is not between 0 and 6", path=path, line=ln)
            chans = [t for t, _ in toks[i + 2 : i + 2 + n]]
            if len(chans) < n or any(c.lower() not in _CHANNELS for c in chans):
                raise DemonstrationError(f"CHANNELS {n} needs {n} channel names among X/Y/Z position/rotation", path=path, line=ln)
            if len({c.lower() for c in chans}) != n:
                raise DemonstrationError("a channel appears twice", path=path, line=ln)
            j = joints[stack[-1]]
            if j.channels:
                raise DemonstrationError(f"joint {j.name!r} has two CHANNELS lines", path=path, line=ln)
            j.channels = chans
            j.first_channel = n_channels
            n_channels += n
            i += 2 + n
            continue
        raise DemonstrationError(f"unexpected {tok!r} in the hierarchy", path=path, line=ln)
    if pending is not None or stack:
        raise DemonstrationError("hierarchy not closed before MOTION (missing '}')", path=path, line=motion_line)
    if not joints:
        raise DemonstrationError("hierarchy has no joints", path=path, line=motion_line)

    # MOTION
    rest = [(ln, lines[ln - 1].strip()) for ln in range(motion_line + 1, len(lines) + 1)]
    rest = [(ln, s) for ln, s in rest if s]
    if len(rest) < 2:
        raise DemonstrationError("MOTION needs 'Frames:' and 'Frame Time:' lines", path=path, line=motion_line)
    (l1, s1), (l2, s2) = rest[0], rest[1]
    m1 = re.fullmatch(r"frames\s*:\s*(\S+)", s1, re.IGNORECASE)
    if not m1:
        raise DemonstrationError(f"expected 'Frames: N', found {s1[:40]!r}", path=path, line=l1)
    try:
        n_frames = int(m1.group(1))
    except ValueError:
        raise DemonstrationError(f"frame count {m1.group(1)!r} is not an integer", path=path, line=l1) from None
    m2 = re.fullmatch(r"frame\s*time\s*:\s*(\S+)", s2, re.IGNORECASE)
    if not m2:
        raise DemonstrationError(f"expected 'Frame Time: dt', found {s2[:40]!r}", path=path, line=l2)
    dt = parse_floats([m2.group(1)], path, l2, what="frame time")[0]
    if dt <= 0:
        raise DemonstrationError(f"frame time {dt:g} must be positive", path=path, line=l2)
    frames = rest[2:]
    if n_frames < 0:
        raise DemonstrationError(f"negative frame count {n_frames}", path=path, line=l1)
    if len(frames) != n_frames:
        where = frames[n_frames][0] if len(frames) > n_frames else (frames[-1][0] if frames else l2)
        raise DemonstrationError(f"'Frames: {n_frames}' but {len(frames)} frame lines follow", path=path, line=where)
    if n_frames < MIN_FRAMES:
        raise DemonstrationError(f"too few frames ({n_frames}); need at least {MIN_FRAMES}", path=path, line=l1)
    data = np.empty((n_frames, n_channels))
    for k, (ln, s) in enumerate(frames):
        f = s.split()
        if len(f) != n_channels:
            raise DemonstrationError(f"expected {n_channels} channel values, found {len(f)}", path=path, line=ln)
        data[k] = parse_floats(f, path, ln, what="channel value")
    return BvhData(joints=joints, frame_time=dt, motion=data)


def _axis_rot(axis: str, deg: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    o, i = np.zeros_like(a), np.ones_like(a)
    if axis == "x":
        m = [[i, o, o], [o, c, -s], [o, s, c]]
    elif axis == "y":
        m = [[c, o, s], [o, i, o], [-s, o, c]]
    else:
        m = [[c, -s, o], [s, c, o], [o, o, i]]
    return np.stack([np.stack(r, -1) for r in m], -2)


def bvh_positions(data: BvhData) -> dict[str, np.ndarray]:
    """World positions (F, 3) of every joint by forward kinematics."""
    F = data.motion.shape[0]
    rot, pos, out = [], [], {}
    for j in data.joints:
        t = np.broadcast_to(j.offset, (F, 3)).copy()
        R = np.broadcast_to(np.eye(3), (F, 3, 3)).copy()
        for k, ch in enumerate(j.channels):
            v = data.motion[:, j.first_channel + k]
            axis, kind = ch[0].lower(), ch[1:].lower()
            if kind == "position":
                t[:, "xyz".index(axis)] = v
            else:
                R = R @ _axis_rot(axis, v)
        if j.parent >= 0:
            Rp, pp = rot[j.parent], pos[j.parent]
            Rw = Rp @ R
            pw = pp + np.einsum("fij,fj->fi", Rp, t)
        else:
            Rw, pw = R, t
        rot.append(Rw)
        pos.append(pw)
        out[j.name] = pw
    return out


def read_bvh(path, *, joint_map=None, frame_rate=None, units=None, up_axis=None) -> PointRecording:
    text = read_text(path)
    data = parse_bvh(text, path)
    world = bvh_positions(data)
    mapping = resolve_names([j.name for j in data.joints], joint_map)
    F = data.motion.shape[0]
    rate = 1.0 / data.frame_time if frame_rate is None else float(frame_rate)
    from ..cleaning import MAX_RATE, MIN_RATE

    if frame_rate is None and not MIN_RATE <= rate <= MAX_RATE:
        raise DemonstrationError(f"Frame Time {data.frame_time:g} s is {rate:.3g} frames per second, outside the "
                                 f"{MIN_RATE:g}-{MAX_RATE:g} fps pcpg reads; give frame_rate=", path=path)
    points, tracked = combine_points(mapping, lambda name: world[name])
    return PointRecording(
        time=np.arange(F) / rate,
        points=points,
        confidence={p: ok.astype(float) for p, ok in tracked.items()},
        units=units,
        up_axis=up_axis if up_axis is not None else "+y",
        sides="labels",
        source={
            "format": "bvh",
            "frame_rate": rate,
            "frame_time": data.frame_time,
            "joints": [j.name for j in data.joints],
            "joint_map": dict(mapping),
            "input_frames": F,
        },
    )
