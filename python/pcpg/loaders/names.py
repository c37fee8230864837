"""The name table: joint names of common skeletons mapped to pcpg's canonical points.

Canonical points (see :data:`pcpg.retarget.POINT_NAMES`): ``LShoulder``, ``LElbow``, ``LWrist``,
``LHand``, ``LClavicle``, ``LHip`` and the ``R`` side, plus ``Neck``, ``Spine``, ``Hips``, ``Head``.

A name is first stripped of a namespace (``mixamorig:``, anything before the last ``:``) and of a
``Bip01`` prefix, then split into a side and a part. The side is a ``Left``/``Right`` prefix or
suffix, or an ``L``/``R`` prefix or suffix set off by an underscore, dot, dash, space or a capital
letter (``LShoulder``, ``L_Elbow``, ``UpperArm_L``, ``hand.R``). Parts (case and separators ignored):

=================================  ==========================================================
part                               canonical point
=================================  ==========================================================
Arm, UpperArm                      Shoulder (the joint at the top of the upper arm)
Shoulder                           Clavicle if the skeleton also has Arm/UpperArm, else Shoulder
Clavicle, Collar                   Clavicle
ForeArm, LowerArm, Elbow           Elbow
Wrist                              Wrist
Hand                               Hand if the skeleton also has Wrist, else Wrist (Mixamo, CMU)
HandTip, HandEnd, HandMiddle1,     Hand
HandIndex1, FingerBase, Fingers
Hip, UpLeg, UpperLeg, Thigh        Hip
=================================  ==========================================================

Unsided names: ``Hips``, ``HipCenter``, ``Pelvis``, ``SpineBase``, ``Root`` -> Hips; ``Spine``,
``SpineMid``, ``Spine01`` -> Spine (the first one listed wins); ``Neck``, ``ShoulderCenter``,
``SpineShoulder``, ``Neck01`` -> Neck; ``Head`` -> Head. The Kinect SDK names ``ShoulderLeft``,
``ElbowLeft``, ``WristLeft``, ``HandLeft``, ``HipLeft`` follow from the rules.

Optical motion capture tables name skin markers, not joints. The Plug-in Gait marker set (Vicon,
and most C3D exports) is read as: ``LSHO`` (acromion) -> LShoulder, ``LELB`` (lateral epicondyle)
-> LElbow, ``LWRA`` and ``LWRB`` (the two sides of the wrist) -> LWrist, their midpoint when both
are present, ``LFIN`` -> LHand; the pelvis markers ``LASI``, ``RASI``, ``LPSI``, ``RPSI`` -> Hips,
their mean; ``C7`` or ``CLAV`` -> Neck; ``STRN`` or ``T10`` -> Spine. The ISB-style names of
Qualisys and biomechanics labs likewise: ``L_SAE`` -> LShoulder, ``L_HLE`` and ``L_HME`` (the
epicondyles) -> LElbow, ``L_USP`` and ``L_RSP`` (the styloids) -> LWrist, ``L_HM2`` -> LHand,
``L_IAS``, ``L_IPS`` -> Hips, ``CV7``/``SJN`` -> Neck, ``TV10``/``SXS`` -> Spine. A marker sits a
few centimetres off the joint centre, which turns a 30 cm upper arm by a few degrees.

A user ``joint_map`` (file name -> canonical point) overrides the table; several file names mapped
to one point are averaged (as the marker pairs above).
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["resolve_names", "combine_points", "CANONICAL_POINTS"]

CANONICAL_POINTS = (
    "LShoulder", "LElbow", "LWrist", "LHand", "LClavicle", "LHip",
    "RShoulder", "RElbow", "RWrist", "RHand", "RClavicle", "RHip",
    "Neck", "Spine", "Hips", "Head",
)  # fmt: skip

_CENTRE = {
    "hips": "Hips", "hipcenter": "Hips", "hipcentre": "Hips", "pelvis": "Hips", "spinebase": "Hips", "root": "Hips",
    "spine": "Spine", "spinemid": "Spine", "spine01": "Spine", "spine0": "Spine",
    "neck": "Neck", "shouldercenter": "Neck", "shouldercentre": "Neck", "spineshoulder": "Neck", "neck01": "Neck",
    "neck1": "Neck", "head": "Head",
}  # fmt: skip

# Plug-in Gait skin markers: sided parts and the unsided torso markers; the wrist pair and the
# pelvis markers are averaged into their point
# (and the ISB-style names of Qualisys and biomechanics labs: SAE, HLE/HME, USP/RSP, HM2, IAS/IPS,
# CV7, SJN, TV10, SXS)
_MARKER_PART = {"sho": "Shoulder", "elb": "Elbow", "wra": "Wrist", "wrb": "Wrist", "fin": "Hand",
                "sae": "Shoulder", "hle": "Elbow", "hme": "Elbow", "usp": "Wrist", "rsp": "Wrist", "hm2": "Hand"}
_PELVIS_MARKERS = {"asi", "psi", "ias", "ips"}
_PAIRED_MARKERS = {"wra", "wrb", "usp", "rsp", "hle", "hme"}  # either side of a joint: averaged
_MARKER_CENTRE = {"c7": "Neck", "clav": "Neck", "strn": "Spine", "t10": "Spine",
                  "cv7": "Neck", "sjn": "Neck", "tv10": "Spine", "sxs": "Spine"}

_HAND_END = {"handtip", "handend", "handmiddle1", "handindex1", "fingerbase", "fingers", "handsite", "handthumb1"}
_ELBOW = {"forearm", "lowerarm", "elbow"}
_HIP = {"hip", "upleg", "upperleg", "thigh"}

_PREFIX = re.compile(r"^([LR])(?=[A-Z_.\- ])|^([lr])(?=[_.\- ])")
_PREFIX_WORD = re.compile(r"^(left|right)", re.IGNORECASE)
_SUFFIX = re.compile(r"(left|right)$|[_.\- ](l|r)$", re.IGNORECASE)


def _strip(name: str) -> str:
    n = name.strip()
    if ":" in n:
        n = n.rsplit(":", 1)[1]
    n = re.sub(r"^(bip0?1|mixamorig)[_ ]?", "", n, flags=re.IGNORECASE)
    n = re.sub(r"^j_", "", n, flags=re.IGNORECASE)
    return n


def _norm(s: str) -> str:
    return re.sub(r"[^a-z0-9]", "", s.lower())


def split_side(name: str) -> tuple[str | None, str]:
    """``(side, part)`` with side ``"L"``, ``"R"`` or None and the normalised part."""
    n = _strip(name)
    m = _PREFIX_WORD.match(n)
    if m is None or len(n) == len(m.group(0)):
        m = _PREFIX.match(n)
    if m is not None:
        word = m.group(0)
        return word[0].upper(), _norm(n[len(word):])
    m = _SUFFIX.search(n)
    if m is not None and m.start() > 0:
        word = m.group(0)
        return word.strip("_.- ")[0].upper(), _norm(n[: m.start()])
    return None, _norm(n)


def resolve_names(names, joint_map=None) -> dict[str, str]:
    """Map file joint names to canonical points; names that map to nothing are left out.

    ``joint_map`` (file name -> canonical point) takes precedence; the names it maps to one point
    all map there (their positions are averaged, :func:`combine_points`). Of the names the table
    maps to one point the first one wins, except the marker pairs of the module docstring
    (``LWRA``/``LWRB`` -> LWrist, the pelvis markers -> Hips), which are averaged.
    """
    joint_map = dict(joint_map or {})
    out: dict[str, str] = {}
    taken: set[str] = set()

    def put(name, point, averaged=False):
        # averaged: a marker of a pair; it joins the point when only such markers hold it so far
        if point not in taken or (averaged and _averaged_by_table(out, point)):
            out[name] = point
            taken.add(point)

    for n, p in joint_map.items():
        if n in names:
            out[n] = p
    taken.update(out.values())
    split = {n: split_side(n) for n in names if n not in out}
    parts = {"L": set(), "R": set()}
    for side, part in split.values():
        if side is not None:
            parts[side].add(part)
    for n, (side, part) in split.items():
        if side is None:
            if part in _CENTRE:
                put(n, _CENTRE[part])
            elif part in _MARKER_CENTRE:
                put(n, _MARKER_CENTRE[part])
            continue
        if part in _PELVIS_MARKERS:
            put(n, "Hips", averaged=True)
            continue
        have = parts[side]
        has_upper = bool(have & {"arm", "upperarm"})
        point = None
        if part in ("arm", "upperarm"):
            point = "Shoulder"
        elif part == "shoulder":
            point = "Clavicle" if has_upper else "Shoulder"
        elif part in ("clavicle", "collar"):
            point = "Clavicle"
        elif part in _ELBOW:
            point = "Elbow"
        elif part == "wrist":
            point = "Wrist"
        elif part == "hand":
            point = "Hand" if "wrist" in have else "Wrist"
        elif part in _HAND_END:
            point = "Hand"
        elif part in _HIP:
            point = "Hip"
        elif part in _MARKER_PART:
            point = _MARKER_PART[part]
        if point is not None:
            put(n, side + point, averaged=part in _PAIRED_MARKERS)
    return out


def _averaged_by_table(mapping: dict[str, str], point: str) -> bool:
    """Whether every name already mapped to ``point`` is one of the table's averaged markers."""
    names = [n for n, p in mapping.items() if p == point]
    if not names:
        return False
    for n in names:
        side, part = split_side(n)
        if part not in _PELVIS_MARKERS | _PAIRED_MARKERS:
            return False
    return True


def combine_points(mapping: dict[str, str], positions, tracked=None):
    """Positions per canonical point from the file's names: ``positions(name)`` (T, 3), and
    ``tracked(xyz)`` (T,) bool for one name's positions (default: every sample). A point several
    names map to is their mean where all of them are tracked and missing elsewhere (a marker pair
    that loses one marker would jump by half their distance). Returns ``(points, tracked)`` dicts
    keyed by point."""
    by_point: dict[str, list[str]] = {}
    for name, point in mapping.items():
        by_point.setdefault(point, []).append(name)
    points, ok = {}, {}
    for point, names in by_point.items():
        xyz = [positions(n) for n in names]
        points[point] = sum(xyz) / len(xyz)
        ok[point] = np.logical_and.reduce([np.ones(len(p), bool) if tracked is None else tracked(p) for p in xyz])
    return points, ok
