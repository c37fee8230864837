"""The project's NAO upper-body model: torso fixed to the world and both arms.

The model is written here, as data, and turned into a URDF string by :func:`nao_arms_urdf`.
Numbers (link offsets, masses, centres of mass, inertias, joint limits) are those of the NAO V5
robot description published by the ros-naoqi project (BSD licence); the joint names, limits and
offsets come from :mod:`pcpg.nao`. The geometry is the project's own: simple boxes, cylinders and
spheres roughly the size of NAO's links, used for collisions and pictures.

Frames: the world frame is the torso frame (x forward, y left, z up, origin at NAO's torso
origin, 0.1 m below the shoulder joints). Gravity is -z. Units: m, kg, kg m^2, rad, rad/s, N m.

This module imports nothing from DART.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import nao

__all__ = [
    "Inertial",
    "Shape",
    "Link",
    "LINKS",
    "HAND_LINKS",
    "STICK_LINKS",
    "STICK_LENGTH",
    "STICK_RADIUS",
    "STICK_MASS",
    "STICK_TIP_RADIUS",
    "TORSO_HEIGHT",
    "DEFAULT_POSE",
    "JOINT_PARENT_CHILD",
    "joint_origin",
    "model_links",
    "nao_arms_urdf",
    "write_urdf",
]


@dataclass(frozen=True)
class Inertial:
    """Mass (kg), centre of mass in the link frame (m) and inertia about it (kg m^2)."""

    mass: float
    com: tuple[float, float, float]
    ixx: float
    iyy: float
    izz: float
    ixy: float = 0.0
    ixz: float = 0.0
    iyz: float = 0.0


@dataclass(frozen=True)
class Shape:
    """A simple collision/visual shape in the link frame.

    ``kind`` is ``"box"`` (size = (x, y, z)), ``"cylinder"`` (size = (radius, length), axis along
    the link's ``axis`` given by ``rpy``) or ``"sphere"`` (size = (radius,)).
    """

    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Link:
    name: str
    inertial: Inertial
    shapes: tuple[Shape, ...] = field(default_factory=tuple)


_ALONG_X = (0.0, 1.5707963267948966, 0.0)  # rpy turning a URDF cylinder (z axis) onto x
_ALONG_Y = (1.5707963267948966, 0.0, 0.0)  # rpy turning a URDF cylinder onto y

# Torso: mass, COM and inertia of NAO V5's torso link. The torso stands for the whole robot
# below the shoulders here; it is welded to the world, so its mass only matters for pictures.
_TORSO = Link(
    "torso",
    Inertial(1.04956, (-0.00413, 0.0, 0.04342), 0.00308361, 0.0028835, 0.0015924,
             1.43116e-05, -3.30211e-05, -2.70793e-05),
    (Shape("box", (0.09, 0.13, 0.19), (-0.01, 0.0, 0.035)),),
)


def _arm_links(side: str) -> list[Link]:
    """Arm links of one side, ``side`` = ``"L"`` or ``"R"``; numbers of NAO V5."""
    s = 1.0 if side == "L" else -1.0
    if side == "L":
        shoulder = Inertial(0.09304, (-0.00165, -0.02663, 0.00014), 1.83025e-05, 1.39005e-05,
                            2.01862e-05, 2.06011e-06, 1.88776e-09, -3.66592e-07)
        bicep = Inertial(0.15777, (0.02455, 0.00563, 0.0033), 8.7181e-05, 0.000274712,
                         0.000241812, -2.53381e-05, -1.4213e-05, 4.71439e-07)
        forearm = Inertial(0.07761, (0.02556, 0.00281, 0.00076), 2.46746e-05, 3.83837e-05,
                           3.59708e-05, 3.23152e-06, 1.58221e-06, 1.39194e-07)
        hand = Inertial(0.18533, (0.03434, -0.00088, 0.00308), 6.86477e-05, 0.000135756,
                        0.000133228, 1.15465e-07, -2.87254e-06, 2.67539e-06)
    else:
        shoulder = Inertial(0.09304, (-0.00165, 0.02663, 0.00014), 1.83025e-05, 1.39005e-05,
                            2.01862e-05, -2.06011e-06, 1.88776e-09, 3.66592e-07)
        bicep = Inertial(0.15777, (0.02455, -0.00563, 0.0033), 0.000103401, 0.00027077,
                         0.000254529, 5.48849e-05, -1.32643e-05, 9.16707e-06)
        forearm = Inertial(0.07761, (0.02556, -0.00281, 0.00076), 2.47331e-05, 3.84719e-05,
                           3.59319e-05, -3.2418e-06, 9.06451e-07, -1.38804e-07)
        hand = Inertial(0.18533, (0.03434, 0.00088, 0.00308), 6.86477e-05, 0.000135756,
                        0.000133228, 1.13165e-05, -2.87254e-06, 3.68003e-06)
    elbow = Inertial(0.06483, (-0.02744, 0.0, -0.00014), 5.59588e-06, 2.66179e-05, 2.76294e-05,
                     4.21e-09, 2.92241e-07, -1.84e-09)
    hx, hz = nao.HAND_OFFSET_X, nao.HAND_OFFSET_Z
    return [
        Link(f"{side}Shoulder", shoulder,
             (Shape("cylinder", (0.022, 0.04), (0.0, -s * 0.012, 0.0), _ALONG_Y),)),
        Link(f"{side}Bicep", bicep,
             (Shape("cylinder", (0.026, 0.075), (0.05, s * 0.006, 0.0), _ALONG_X),)),
        Link(f"{side}Elbow", elbow, (Shape("sphere", (0.021,), (-0.005, 0.0, 0.0)),)),
        Link(f"{side}ForeArm", forearm,
             (Shape("cylinder", (0.022, 0.045), (0.03, 0.0, 0.0), _ALONG_X),)),
        Link(f"{side}Hand", hand,
             (Shape("box", (0.075, 0.05, 0.04), (0.045, 0.0, -0.5 * hz)),)),
    ]


# Drumsticks: a light wooden rod held in the hand, pointing along the forearm. Its axis is the
# wrist axis (hand x axis), starting at the hand centre's distance from the wrist: a force at the
# tip then has no lever about the wrist yaw axis (a stick held 12 mm below it, at the hand
# centre, twists NAO's light wrist by tens of degrees on every stroke).
STICK_LENGTH = 0.22  # m, from the hand centre to the tip
STICK_RADIUS = 0.006  # m
STICK_TIP_RADIUS = 0.011  # m, the bead at the tip that strikes the pad
STICK_MASS = 0.02  # kg (22 cm x 12 mm wooden rod)


def _stick_link(side: str) -> Link:
    L, r, m = STICK_LENGTH, STICK_RADIUS, STICK_MASS
    ixx = 0.5 * m * r * r
    iyy = izz = m * (3 * r * r + L * L) / 12.0
    return Link(
        f"{side}Stick",
        Inertial(m, (0.5 * L, 0.0, 0.0), ixx, iyy, izz),
        (
            Shape("cylinder", (r, L - STICK_TIP_RADIUS), (0.5 * (L - STICK_TIP_RADIUS), 0.0, 0.0), _ALONG_X),
            Shape("sphere", (STICK_TIP_RADIUS,), (L - STICK_TIP_RADIUS, 0.0, 0.0)),
        ),
    )


LINKS: tuple[Link, ...] = (_TORSO, *_arm_links("L"), *_arm_links("R"))
HAND_LINKS = ("LHand", "RHand")
STICK_LINKS = ("LStick", "RStick")

# Height of the torso origin above the floor when NAO stands (used for pictures only).
TORSO_HEIGHT = 0.333

# NAO's head as one sphere for the self-collision check (torso frame, m): the neck joint is
# 0.1265 m above the torso origin and the head's centre of mass 0.053 m above it (NAO V5).
# The head is not a link of the model: it is fixed for the check, at HeadYaw = HeadPitch = 0.
HEAD_CENTER = (0.0, 0.0, 0.18)
HEAD_RADIUS = 0.065

# (joint name, parent link, child link) in chain order.
JOINT_PARENT_CHILD: tuple[tuple[str, str, str], ...] = tuple(
    (f"{side}{j}", parent, child)
    for side in ("L", "R")
    for j, parent, child in (
        ("ShoulderPitch", "torso", f"{side}Shoulder"),
        ("ShoulderRoll", f"{side}Shoulder", f"{side}Bicep"),
        ("ElbowYaw", f"{side}Bicep", f"{side}Elbow"),
        ("ElbowRoll", f"{side}Elbow", f"{side}ForeArm"),
        ("WristYaw", f"{side}ForeArm", f"{side}Hand"),
    )
)


def joint_origin(name: str) -> tuple[float, float, float]:
    """Origin (m) of joint ``name`` in its parent link frame, from :mod:`pcpg.nao` offsets."""
    s = 1.0 if name[0] == "L" else -1.0
    base = name[1:]
    if base == "ShoulderPitch":
        x, y, z = nao.SHOULDER_OFFSET
        return (x, s * y, z)
    if base == "ElbowYaw":
        return (nao.UPPER_ARM_LENGTH, s * nao.ELBOW_OFFSET_Y, 0.0)
    if base == "WristYaw":
        return (nao.LOWER_ARM_LENGTH, 0.0, 0.0)
    return (0.0, 0.0, 0.0)


# Pose held by joints that a pattern does not drive: arms slightly bent, hands in front.
DEFAULT_POSE: dict[str, float] = {
    "LShoulderPitch": 1.0, "LShoulderRoll": 0.15, "LElbowYaw": -1.2, "LElbowRoll": -0.9,
    "LWristYaw": 0.0,
    "RShoulderPitch": 1.0, "RShoulderRoll": -0.15, "RElbowYaw": 1.2, "RElbowRoll": 0.9,
    "RWristYaw": 0.0,
}


def _f(v: float) -> str:
    return repr(float(v))


def _v(t) -> str:
    return " ".join(_f(x) for x in t)


def _geometry(shape: Shape) -> str:
    if shape.kind == "box":
        return f'<box size="{_v(shape.size)}"/>'
    if shape.kind == "cylinder":
        return f'<cylinder radius="{_f(shape.size[0])}" length="{_f(shape.size[1])}"/>'
    if shape.kind == "sphere":
        return f'<sphere radius="{_f(shape.size[0])}"/>'
    raise ValueError(f"unknown shape kind {shape.kind!r}")


def _link_xml(link: Link) -> str:
    i = link.inertial
    out = [f'  <link name="{link.name}">',
           "    <inertial>",
           f'      <origin xyz="{_v(i.com)}" rpy="0 0 0"/>',
           f'      <mass value="{_f(i.mass)}"/>',
           f'      <inertia ixx="{_f(i.ixx)}" ixy="{_f(i.ixy)}" ixz="{_f(i.ixz)}" '
           f'iyy="{_f(i.iyy)}" iyz="{_f(i.iyz)}" izz="{_f(i.izz)}"/>',
           "    </inertial>"]
    for tag in ("visual", "collision"):
        for shape in link.shapes:
            out += [f"    <{tag}>",
                    f'      <origin xyz="{_v(shape.xyz)}" rpy="{_v(shape.rpy)}"/>',
                    f"      <geometry>{_geometry(shape)}</geometry>",
                    f"    </{tag}>"]
    out.append("  </link>")
    return "\n".join(out)


def model_links(drumsticks: bool = False) -> tuple[Link, ...]:
    """The links of the model (torso, both arms, and the sticks if ``drumsticks``), with their
    shapes: what the URDF is made of and what the 3D view draws."""
    return LINKS + ((_stick_link("L"), _stick_link("R")) if drumsticks else ())


def nao_arms_urdf(drumsticks: bool = False) -> str:
    """Return the URDF (str) of NAO's torso and arms, optionally with a drumstick in each hand.

    The torso is the root link; load it with a fixed root joint (the adapter does) so it is
    welded to the world. Joint limits (position, velocity, effort) and axes are NAO's, from
    :data:`pcpg.nao.ARM_JOINTS`.
    """
    links = model_links(drumsticks)
    parts = ['<?xml version="1.0"?>', '<robot name="pcpg_nao_arms">']
    parts += [_link_xml(link) for link in links]
    for name, parent, child in JOINT_PARENT_CHILD:
        j = nao.joint(name)
        parts += [f'  <joint name="{name}" type="revolute">',
                  f'    <parent link="{parent}"/>',
                  f'    <child link="{child}"/>',
                  f'    <origin xyz="{_v(joint_origin(name))}" rpy="0 0 0"/>',
                  f'    <axis xyz="{_v(j.axis)}"/>',
                  f'    <limit lower="{_f(j.lower)}" upper="{_f(j.upper)}" '
                  f'velocity="{_f(j.velocity)}" effort="{_f(j.effort)}"/>',
                  "  </joint>"]
    if drumsticks:
        for side in ("L", "R"):
            parts += [f'  <joint name="{side}StickMount" type="fixed">',
                      f'    <parent link="{side}Hand"/>',
                      f'    <child link="{side}Stick"/>',
                      f'    <origin xyz="{_f(nao.HAND_OFFSET_X)} 0 0" rpy="0 0 0"/>',
                      "  </joint>"]
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def write_urdf(path, drumsticks: bool = False):
    """Write :func:`nao_arms_urdf` to ``path`` and return the path."""
    from pathlib import Path

    p = Path(path)
    p.write_text(nao_arms_urdf(drumsticks=drumsticks), encoding="utf-8")
    return p
