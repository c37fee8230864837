"""``pcpg.testing.recordings``: synthetic human arm poses and small recordings with a known answer.

A body is posed from NAO-convention arm angles (n, 4) per arm: :func:`random_arm_angles` draws
angles inside NAO's limits, :func:`arm_points` and :func:`body_points` give the elbow, wrist and
hand (and the shoulders, hips, spine, neck and head) of a person with upper arm :data:`UPPER`,
forearm :data:`FORE` and hand :data:`HAND` metres long and shoulders :data:`HALF_WIDTH` from the
midline. The writers put such a body in the files the loaders read: :func:`write_kinect` (Kinect
SDK v1 table), :func:`write_msr` (MSR Real3D text), :func:`write_positions` (a position table),
:func:`write_angles` (an angle table) and :func:`write_bvh` (a BVH skeleton posed by rotations); each
writes its file atomically (:mod:`pcpg._files`).

The arm kinematics here are written independently of :mod:`pcpg.retarget` (scipy rotations), so
loading such a recording compares two implementations of NAO's convention: the retargeted angles
must be the ones the body was posed with.
"""

from __future__ import annotations

import contextlib
import io

import numpy as np
from scipy.spatial.transform import Rotation

from .. import nao
from .._files import write_bytes, write_text

__all__ = ["UPPER", "FORE", "HAND", "HALF_WIDTH", "KINECT_V1", "MSR_ORDER", "random_arm_angles", "arm_points",
           "body_points", "up_matrix", "kinect_points", "write_kinect", "write_msr", "write_positions",
           "write_angles", "write_bvh", "write_trc", "write_qualisys_tsv", "write_c3d", "restless_points"]

UPPER, FORE, HAND = 0.30, 0.26, 0.08
HALF_WIDTH = 0.18

KINECT_V1 = (
    "HipCenter", "Spine", "ShoulderCenter", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight",
)  # fmt: skip

_UNIT = {"m": 1.0, "cm": 100.0, "mm": 1000.0}


@contextlib.contextmanager
def _text_file(path):
    """A text buffer written to ``path`` atomically when the block succeeds (nothing on failure)."""
    buf = io.StringIO()
    yield buf
    write_text(path, buf.getvalue())


def random_arm_angles(rng, n, side, *, min_elbow=0.35, margin=0.05, max_roll=None):
    """Random (n, 4) NAO angles of one arm inside its limits, elbow bent at least ``min_elbow``.

    A straight elbow (ElbowRoll 0) leaves ElbowYaw undefined, so |ElbowRoll| >= min_elbow; an
    upper arm straight sideways leaves ShoulderPitch undefined: ``max_roll`` bounds |ShoulderRoll|.
    """
    names = [side + j for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")]
    lo, hi = nao.position_limits(names)
    lo = np.asarray(lo) + margin
    hi = np.asarray(hi) - margin
    if max_roll is not None:
        lo[1], hi[1] = max(lo[1], -max_roll), min(hi[1], max_roll)
    if side == "L":
        hi[3] = min(hi[3], -min_elbow)
    else:
        lo[3] = max(lo[3], min_elbow)
    return lo + (hi - lo) * rng.random((n, 4))


def arm_points(angles, shoulder):
    """Elbow, wrist, hand (torso frame) of NAO-convention angles (n, 4): R = Ry Rz, then Rx Rz."""
    a = np.asarray(angles, dtype=float)
    rs = Rotation.from_euler("YZ", a[:, :2])  # intrinsic: Ry(pitch) Rz(roll)
    re = rs * Rotation.from_euler("XZ", a[:, 2:4])  # then Rx(yaw) Rz(elbow roll)
    ex = np.array([1.0, 0.0, 0.0])
    s = np.broadcast_to(np.asarray(shoulder, dtype=float), (a.shape[0], 3))
    elbow = s + UPPER * rs.apply(ex)
    wrist = elbow + FORE * re.apply(ex)
    hand = wrist + HAND * re.apply(ex)
    return elbow, wrist, hand


def body_points(left, right, *, torso=None, up_axis="+z", unit="m", origin=(0.0, 0.0, 0.0)):
    """Canonical points of a body with NAO-convention arm angles ``left``, ``right`` (n, 4).

    ``torso``: a scipy Rotation (or None) turning the torso frame before the axes are permuted so
    that the body's up is ``up_axis``; positions in ``unit``.
    """
    n = left.shape[0]
    P = {}
    for side, ang, sy in (("L", left, 1.0), ("R", right, -1.0)):
        sh = np.array([0.0, sy * HALF_WIDTH, 0.0])
        e, w, h = arm_points(ang, sh)
        P[side + "Shoulder"] = np.broadcast_to(sh, (n, 3)).copy()
        P[side + "Elbow"], P[side + "Wrist"], P[side + "Hand"] = e, w, h
        P[side + "Hip"] = np.broadcast_to([0.0, sy * 0.1, -0.5], (n, 3)).copy()
    P["Neck"] = np.zeros((n, 3)) + [0.0, 0.0, 0.02]
    P["Spine"] = np.zeros((n, 3)) + [0.0, 0.0, -0.25]
    P["Hips"] = np.zeros((n, 3)) + [0.0, 0.0, -0.5]
    P["Head"] = np.zeros((n, 3)) + [0.0, 0.0, 0.2]
    R = up_matrix(up_axis)
    out = {}
    for k, v in P.items():
        if torso is not None:
            v = torso.apply(v)
        out[k] = (v @ R.T + np.asarray(origin)) * _UNIT[unit]
    return out


def up_matrix(up_axis):
    """A rotation taking the torso z axis to ``up_axis`` ("+x", "-y", ...)."""
    sign = -1.0 if up_axis.startswith("-") else 1.0
    k = "xyz".index(up_axis[-1])
    target = np.zeros(3)
    target[k] = sign
    r, _ = Rotation.align_vectors([target], [[0.0, 0.0, 1.0]])
    return r.as_matrix()


def kinect_points(P):
    """Map canonical points to Kinect SDK v1 names (legs filled with the hips)."""
    m = {
        "HipCenter": "Hips", "Spine": "Spine", "ShoulderCenter": "Neck", "Head": "Head",
        "ShoulderLeft": "LShoulder", "ElbowLeft": "LElbow", "WristLeft": "LWrist", "HandLeft": "LHand",
        "ShoulderRight": "RShoulder", "ElbowRight": "RElbow", "WristRight": "RWrist", "HandRight": "RHand",
        "HipLeft": "LHip", "HipRight": "RHip",
    }  # fmt: skip
    n = P["Hips"].shape[0]
    out = {}
    for k in KINECT_V1:
        out[k] = P[m[k]] if k in m else P["LHip" if k.endswith("Left") else "RHip"] + [0.0, -0.4, 0.0] * np.ones((n, 1))
    return out


def restless_points(seed, window, duration=20.0, rate=30.0):
    """Times and canonical points (y up, metres, 2.4 m in front of a camera) of a person whose arms
    move without a rhythm: every arm angle a moving average of ``window`` samples of white noise,
    scaled to a few tenths of a radian about a raised pose, and 0.5 cm of sensor noise. Such
    motion can repeat by chance in the joint angles; it is the negative case of the rhythm checks."""
    t = np.arange(0, duration, 1 / rate)
    rng = np.random.default_rng(seed)

    def arm():
        z = np.column_stack([np.convolve(rng.normal(size=t.size + window - 1), np.ones(window) / window, "valid")
                             for _ in range(4)])
        return np.array([0.6, 0.6, -0.8, -0.8]) + 0.5 * np.array([0.6, 0.35, 0.6, 0.45]) * z / z.std(axis=0)

    P = body_points(arm(), arm() * [1, -1, -1, -1], up_axis="+y")
    return t, {k: v + [0.1, 0.9, 2.4] + rng.normal(0, 0.005, v.shape) for k, v in P.items()}


def write_kinect(path, stamps, P, *, sep=" ", untracked=(), w=None, header=False):
    """Kinect SDK v1 table; ``untracked``: (frame, joint name or None for the whole frame) pairs."""
    KP = kinect_points(P)
    n = len(stamps)
    data = np.stack([KP[k] for k in KINECT_V1], axis=1)  # (n, 20, 3)
    ww = np.ones((n, 20, 1)) if w is None else np.asarray(w, dtype=float).reshape(n, 20, 1)
    data = np.concatenate([data, ww], axis=2)
    for f, j in untracked:
        if j is None:
            data[f] = 0.0
        else:
            data[f, KINECT_V1.index(j)] = 0.0
    with _text_file(path) as fh:
        if header:
            fh.write(sep.join(["timestamp"] + [f"{k}_{c}" for k in KINECT_V1 for c in "xyzw"]) + "\n")
        for t, row in zip(stamps, data.reshape(n, -1)):
            fh.write(sep.join([repr(float(t))] + [f"{v:.6f}" for v in row]) + "\n")


MSR_ORDER = (
    "LShoulder", "RShoulder", "Neck", "Spine", "LHip", "RHip", "Hips", "LElbow", "RElbow",
    "LWrist", "RWrist", "LHand", "RHand", "LHip", "RHip", "LHip", "RHip", "LHip", "RHip", "Head",
)  # fmt: skip


def write_msr(path, P, confidence=None):
    """MSR Real3D text: x y z c per joint, 20 per frame; ``confidence`` (n, 20) or 1."""
    n = P["Hips"].shape[0]
    c = np.ones((n, 20)) if confidence is None else confidence
    with _text_file(path) as fh:
        for f in range(n):
            for j, name in enumerate(MSR_ORDER):
                x, y, z = P[name][f]
                fh.write(f"{x:.6f} {y:.6f} {z:.6f} {c[f, j]:.6f}\n")


def write_positions(path, time, P, names, sep=","):
    """Position table; ``names`` maps the column joint name to a canonical point."""
    cols = ["time"] + [f"{n}.{c}" for n in names for c in "xyz"]
    with _text_file(path) as fh:
        fh.write(sep.join(cols) + "\n")
        for i, t in enumerate(time):
            vals = [repr(float(t))] + [f"{v:.7g}" for n in names for v in P[names[n]][i]]
            fh.write(sep.join(vals) + "\n")


def write_trc(path, time, M, *, unit="mm", lost=None, missing="", rate=None, frames=None):
    """A TRC marker file (OpenSim layout, tab-separated) of markers ``M`` (name -> (n, 3), metres)
    in ``unit``; ``lost`` maps a marker to the frames it is lost in, written as ``missing`` in its
    three fields (empty by default, as OpenSim does; a lost last marker's fields are dropped).
    ``rate``: the DataRate written (default: from ``time``); ``frames``: the Frame# column (default
    1, 2, ...)."""
    names = list(M)
    n = len(time)
    rate = (n - 1) / (time[-1] - time[0]) if rate is None else rate
    frames = range(1, n + 1) if frames is None else frames
    lost = {k: set(v) for k, v in (lost or {}).items()}
    k = _UNIT[unit]
    with _text_file(path) as fh:
        fh.write(f"PathFileType\t4\t(X/Y/Z)\t{getattr(path, 'name', path)}\n")
        fh.write("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n")
        fh.write(f"{rate:.2f}\t{rate:.2f}\t{n}\t{len(names)}\t{unit}\t{rate:.2f}\t1\t{n}\n")
        fh.write("Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names).rstrip("\t") + "\n")
        fh.write("\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, len(names) + 1)) + "\n\n")
        for i in range(n):
            fields = [str(frames[i]), f"{time[i]:.6f}"]
            for m in names:
                gone = i in lost.get(m, ())
                fields += [missing] * 3 if gone else [f"{v:.3f}" for v in M[m][i] * k]
            while fields and fields[-1] == "":
                fields.pop()
            fh.write("\t".join(fields) + "\n")


def write_qualisys_tsv(path, rate, M, *, columns=True, lost=None, time_decimals=3):
    """A Qualisys Track Manager 3D TSV export of markers ``M`` (name -> (n, 3), metres) in mm:
    the header lines, with ``columns`` the Frame/Time column row and those columns (as QTM 2019
    and later write), without it the bare X Y Z rows of older exports; ``lost`` maps a marker to
    the frames it is lost in (written as 0.000, as QTM does); times to ``time_decimals``."""
    names = list(M)
    n = len(next(iter(M.values())))
    lost = {k: set(v) for k, v in (lost or {}).items()}
    with _text_file(path) as fh:
        for key, value in (("NO_OF_FRAMES", n), ("NO_OF_CAMERAS", 12), ("NO_OF_MARKERS", len(names)),
                           ("FREQUENCY", f"{rate:g}"), ("NO_OF_ANALOG", 0), ("ANALOG_FREQUENCY", 0),
                           ("DESCRIPTION", "--"), ("TIME_STAMP", "2026-03-02, 10:14:30.123\t1234.5"),
                           ("DATA_INCLUDED", "3D")):
            fh.write(f"{key}\t{value}\n")
        fh.write("MARKER_NAMES\t" + "\t".join(names) + "\n")
        fh.write("TRAJECTORY_TYPES\t" + "\t".join(["Measured"] * len(names)) + "\n")
        if columns:
            fh.write("Frame\tTime\t" + "\t".join(f"{m} {c}" for m in names for c in "XYZ") + "\n")
        for i in range(n):
            fields = [str(i + 1), f"{i / rate:.{time_decimals}f}"] if columns else []
            for m in names:
                fields += ["0.000"] * 3 if i in lost.get(m, ()) else [f"{v * 1000.0:.3f}" for v in M[m][i]]
            fh.write("\t".join(fields) + "\n")


def write_c3d(path, rate, M, *, processor="intel", scale=-0.1, unit="mm", lost=None, analog=0, first_frame=1,
              labels=None, frames_param=True):
    """A C3D file of markers ``M`` (name -> (n, 3), metres) in ``unit`` at ``rate`` Hz, as a capture
    system writes it: the header block, one parameter block (groups POINT and ANALOG) and the
    frames. ``processor``: "intel", "dec" (VAX floats) or "mips" (big-endian); ``scale`` < 0 stores
    floats, > 0 16-bit integers of that many units; ``lost`` maps a marker to the frames it is lost
    in (residual -1, its coordinates left as they were, so that the residual alone marks it);
    ``analog`` channels of one sample per frame follow the markers; ``labels`` replaces the names
    written (``M``'s keys by default)."""
    names = list(M) if labels is None else list(labels)
    n = len(next(iter(M.values())))
    code = {"intel": 84, "dec": 85, "mips": 86}[processor]
    end = ">" if processor == "mips" else "<"
    lost = {k: set(v) for k, v in (lost or {}).items()}

    def f32(values):
        a = np.asarray(values, dtype=end + "f4").reshape(-1)
        if processor != "dec":
            return a.tobytes()
        b = np.frombuffer((a * 4.0).astype("<f4").tobytes(), dtype=np.uint8).reshape(-1, 2, 2)[:, ::-1, :]
        return b.tobytes()

    def i16(values):
        return np.asarray(values, dtype=end + "i2").reshape(-1).tobytes()

    def record(group, name, body):
        text = name.encode("ascii")
        return bytes([len(text), group & 0xFF]) + text + i16([len(body) + 2]) + body

    def parameter(group, name, kind, dims, data):
        return record(group, name, bytes([kind & 0xFF, len(dims)]) + bytes(dims) + data + b"\x00")

    width = max(4, max(len(m) for m in names))
    label_bytes = b"".join(m.encode("ascii").ljust(width) for m in names)
    params = [
        record(-1, "POINT", b"\x00"),
        record(-2, "ANALOG", b"\x00"),
        parameter(1, "USED", 2, [], i16([len(names)])),
        parameter(1, "SCALE", 4, [], f32([scale])),
        parameter(1, "RATE", 4, [], f32([rate])),
        parameter(1, "LABELS", -1, [width, len(names)], label_bytes),
        parameter(1, "UNITS", -1, [len(unit)], unit.encode("ascii")),
        parameter(2, "USED", 2, [], i16([analog])),
    ]
    if frames_param:
        params.insert(3, parameter(1, "FRAMES", 2, [], i16([n if n < 32768 else n - 65536])))
    section = b"".join(params)
    blocks = -(-(4 + len(section)) // 512)
    param_block = bytes([1, 80, blocks, code]) + section
    param_block = param_block.ljust(512 * blocks, b"\x00")
    data_start = 2 + blocks
    header = bytearray(512)
    header[0], header[1] = 2, 0x50
    header[2:12] = i16([len(names), analog, first_frame, first_frame + n - 1, 0])
    header[12:16] = f32([scale])
    header[16:20] = i16([data_start, 1])
    header[20:24] = f32([rate])
    k = _UNIT[unit]
    rows = []
    for i in range(n):
        for m in M:
            xyz = M[m][i] * k if scale < 0 else np.round(M[m][i] * k / scale)
            rows.append([*xyz, -1.0 if i in lost.get(m, ()) else 0.0])  # lost: the residual alone says so
        rows.append([0.5] * analog)
    flat = [v for row in rows for v in row]
    data = f32(flat) if scale < 0 else i16(np.round(flat).astype(int))
    write_bytes(path, bytes(header) + param_block + data)


def write_angles(path, time, angles, names, sep=","):
    """Angle table: a ``time`` column and one column per name in ``names``, rows of ``angles``."""
    with _text_file(path) as fh:
        fh.write(sep.join(["time", *names]) + "\n")
        for t, row in zip(time, angles):
            fh.write(sep.join([repr(float(t))] + [repr(float(v)) for v in row]) + "\n")


# NAO torso axes (x forward, y left, z up) expressed in a Y-up BVH frame (Z forward, X left)
_M = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


def _bvh_euler(R, order):
    """Degrees for BVH rotation channels ``order`` (e.g. "ZXY": R = Rz Rx Ry)."""
    return Rotation.from_matrix(R).as_euler(order.upper(), degrees=True)


def write_bvh(path, left, right, *, frame_time=1 / 30, orders=("ZXY", "XYZ", "YXZ"), scale=100.0, names="mixamo"):
    """A BVH with Hips > Spine > Neck and both arms, posed with NAO-convention angles (n, 4).

    The rest pose has the arms straight forward (NAO's zero pose); each joint's rotation
    channels use the order ``orders[k % len(orders)]``; the hips have 6 channels.
    """
    n = left.shape[0]
    if names == "mixamo":
        arm = {"L": ("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"), "R": ("RightShoulder", "RightArm", "RightForeArm", "RightHand")}
    else:
        arm = {"L": ("Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L"), "R": ("Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R")}
    joints = []  # (name, parent index, offset in bvh frame, order, local rotations (n,3,3) or None, positions)

    def nao_to_bvh(v):
        return _M @ np.asarray(v, dtype=float)

    joints.append(["Hips", -1, [0.0, 100.0, 0.0], None])
    joints.append(["Spine", 0, nao_to_bvh([0, 0, 25.0]) / 100 * scale, None])
    joints.append(["Neck", 1, nao_to_bvh([0, 0, 27.0]) / 100 * scale, None])
    for side, ang, sy in (("L", left, 1.0), ("R", right, -1.0)):
        rs = Rotation.from_euler("YZ", ang[:, :2]).as_matrix()
        re = Rotation.from_euler("XZ", ang[:, 2:4]).as_matrix()
        cl, up, lo, ha = arm[side]
        joints.append([cl, 1, nao_to_bvh([0, sy * 3.0, 22.0]) / 100 * scale, None])
        ci = len(joints) - 1
        joints.append([up, ci, nao_to_bvh([0, sy * (HALF_WIDTH * 100 - 3.0), 3.0]) / 100 * scale, _M @ rs @ _M.T])
        joints.append([lo, ci + 1, nao_to_bvh([UPPER * 100, 0, 0]) / 100 * scale, _M @ re @ _M.T])
        joints.append([ha, ci + 2, nao_to_bvh([FORE * 100, 0, 0]) / 100 * scale, None])
    lines = ["HIERARCHY"]
    motion_cols = []
    children = {i: [j for j, jj in enumerate(joints) if jj[1] == i] for i in range(len(joints))}
    hips_t = np.column_stack([np.zeros(n), np.full(n, 100.0 / 100 * scale), np.zeros(n)])

    def emit(i, depth):
        name, parent, off, rot = joints[i]
        pad = "\t" * depth
        order = orders[i % len(orders)]
        lines.append(f"{pad}{'ROOT' if parent < 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        rch = " ".join(f"{a}rotation" for a in order)
        if parent < 0:
            lines.append(f"{pad}\tCHANNELS 6 Xposition Yposition Zposition {rch}")
            motion_cols.append(hips_t)
        else:
            lines.append(f"{pad}\tCHANNELS 3 {rch}")
        R = np.broadcast_to(np.eye(3), (n, 3, 3)) if rot is None else rot
        motion_cols.append(_bvh_euler(R, order))
        if not children[i]:
            lines.append(f"{pad}\tEnd Site")
            lines.append(pad + "\t{")
            lines.append(f"{pad}\t\tOFFSET 0.0 0.0 {8.0 / 100 * scale:.6f}")
            lines.append(pad + "\t}")
        for c in children[i]:
            emit(c, depth + 1)
        lines.append(pad + "}")

    emit(0, 0)
    lines.append("MOTION")
    lines.append(f"Frames: {n}")
    lines.append(f"Frame Time: {frame_time:.6f}")
    data = np.column_stack(motion_cols)
    for row in data:
        lines.append(" ".join(f"{v:.6f}" for v in row))
    write_text(path, "\n".join(lines) + "\n")
