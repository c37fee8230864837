"""Retargeting: arm positions made by an independent NAO-convention FK come back as the angles."""

from __future__ import annotations

import numpy as np
import pytest
from demo_helpers import body_points, random_arm_angles
from scipy.spatial.transform import Rotation

from pcpg import nao
from pcpg.retarget import arm_forward_kinematics, arm_joint_names, mirror_angles, retarget_arms

UP_AXES = ["+z", "+y", "-y", "+x", "-z"]


def _angles_by_name(res):
    return {n: res.angles[:, i] for i, n in enumerate(res.joint_names)}


def _well_defined(rng, n, side):
    """Random independent frames where every angle is well defined: the retargeting keeps them
    exactly (no smoothing: |cos ShoulderRoll| and |sin ElbowRoll| above 0.5)."""
    return random_arm_angles(rng, n, side, min_elbow=0.56, max_roll=1.0)


@pytest.mark.parametrize("up_axis", UP_AXES)
@pytest.mark.parametrize("unit", ["m", "cm", "mm"])
def test_round_trip_recovers_angles_within_one_degree(up_axis, unit):
    rng = np.random.default_rng(hash((up_axis, unit)) % 2**32)
    n = 400
    left = _well_defined(rng, n, "L")
    right = _well_defined(rng, n, "R")
    torso = Rotation.from_euler("zyx", [0.7, 0.2, -0.15])  # turned and leaning body
    P = body_points(left, right, torso=torso, up_axis=up_axis, unit=unit, origin=(0.3, -1.0, 2.0))
    res = retarget_arms(P)
    got = _angles_by_name(res)
    for side, want in (("L", left), ("R", right)):
        for k, j in enumerate(("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")):
            err = np.degrees(np.abs(got[side + j] - want[:, k]))
            assert err.max() < 1.0, (side + j, err.max())
        assert np.all(got[side + "WristYaw"] == 0.0)
    assert sum(res.clipped.values()) == 0


def test_round_trip_without_torso_points_uses_up_axis():
    rng = np.random.default_rng(3)
    left, right = _well_defined(rng, 200, "L"), _well_defined(rng, 200, "R")
    P = body_points(left, right, up_axis="-y", unit="cm")
    arms_only = {k: v for k, v in P.items() if k[0] in "LR" and not k.endswith("Hip")}
    res = retarget_arms(arms_only, up_axis="-y")
    assert res.torso_up_from == "up_axis"
    got = _angles_by_name(res)
    assert np.degrees(np.abs(got["LShoulderPitch"] - left[:, 0])).max() < 1.0
    assert np.degrees(np.abs(got["RElbowRoll"] - right[:, 3])).max() < 1.0
    with pytest.raises(ValueError, match="up_axis"):
        retarget_arms(arms_only)
    # a wrong up-axis gives wrong angles: the up-axis is really used
    wrong = _angles_by_name(retarget_arms(arms_only, up_axis="+x"))
    assert np.degrees(np.abs(wrong["LShoulderPitch"] - left[:, 0])).max() > 10.0


def test_zero_pose_is_arms_straight_forward_and_pitch_down_is_positive():
    n = 3
    P = body_points(np.zeros((n, 4)) + [0, 0, 0, -0.5], np.zeros((n, 4)) + [0, 0, 0, 0.5])
    got = _angles_by_name(retarget_arms(P))
    assert np.allclose(got["LShoulderPitch"], 0.0, atol=1e-9)
    assert np.allclose(got["LShoulderRoll"], 0.0, atol=1e-9)
    # upper arm pointing down along -z (arms hanging): pitch +90 deg
    P["LElbow"] = P["LShoulder"] + [0.0, 0.0, -0.3]
    P["LWrist"] = P["LElbow"] + 0.2 * np.array([np.sin(np.pi / 3), 0.0, -np.cos(np.pi / 3)])
    got = _angles_by_name(retarget_arms(P))
    assert np.allclose(got["LShoulderPitch"], np.pi / 2, atol=1e-9)
    assert np.allclose(got["LElbowRoll"], -np.pi / 3, atol=1e-6)


def test_mirror_swaps_arms_and_signs():
    rng = np.random.default_rng(5)
    left, right = random_arm_angles(rng, 100, "L", margin=0.35), random_arm_angles(rng, 100, "R", margin=0.35)
    P = body_points(left, right)
    plain = _angles_by_name(retarget_arms(P))
    mir = _angles_by_name(retarget_arms(P, mirror=True))
    assert np.allclose(mir["RShoulderPitch"], plain["LShoulderPitch"], atol=1e-9)
    assert np.allclose(mir["RShoulderRoll"], -plain["LShoulderRoll"], atol=1e-9)
    assert np.allclose(mir["LElbowRoll"], -plain["RElbowRoll"], atol=1e-9)
    assert np.allclose(mir["LElbowYaw"], -plain["RElbowYaw"], atol=1e-9)
    a, names = mirror_angles(np.ones((2, 2)), ("LShoulderRoll", "RShoulderPitch"))
    assert names == ("RShoulderRoll", "LShoulderPitch") and np.all(a == [[-1.0, 1.0]] * 2)


def test_arm_selection_needs_only_that_arm():
    rng = np.random.default_rng(6)
    left, right = random_arm_angles(rng, 50, "L"), random_arm_angles(rng, 50, "R")
    P = body_points(left, right)
    del P["RElbow"], P["RWrist"]
    res = retarget_arms(P, arms="left")
    assert res.joint_names == arm_joint_names("left") == nao.LEFT_ARM
    with pytest.raises(ValueError, match="RElbow"):
        retarget_arms(P, arms="right")
    assert retarget_arms(P, arms="right", mirror=True).joint_names == nao.RIGHT_ARM
    assert retarget_arms(P, arms="left", wrist=False).joint_names == nao.LEFT_ARM[:4]


def test_clipping_to_nao_limits_is_reported():
    n = 20
    left = np.zeros((n, 4)) + [0.3, 0.2, 0.1, -0.8]
    right = np.zeros((n, 4)) + [0.3, -0.2, 0.1, 0.8]
    P = body_points(left, right)
    # left upper arm crossing the body far to the right: roll beyond -0.31 rad
    P["LElbow"][:5] = P["LShoulder"][:5] + 0.3 * np.array([np.cos(0.8), -np.sin(0.8), 0.0])
    res = retarget_arms(P)
    i = res.joint_names.index("LShoulderRoll")
    lo, hi = nao.position_limits(res.joint_names)
    assert np.all(res.angles >= np.asarray(lo) - 1e-12) and np.all(res.angles <= np.asarray(hi) + 1e-12)
    assert res.clipped["LShoulderRoll"] == 5
    assert res.clipped["RShoulderRoll"] == 0
    assert res.max_excess["LShoulderRoll"] == pytest.approx(0.8 - 0.314159, abs=1e-4)
    assert np.allclose(res.angles[:5, i], nao.joint("LShoulderRoll").lower)
    assert res.unclipped[0, i] == pytest.approx(-0.8, abs=1e-9)


def test_elbow_yaw_is_held_where_the_elbow_is_straight():
    n = 30
    left = np.zeros((n, 4)) + [0.4, 0.3, 0.6, -0.9]
    left[10:15, 3] = -0.02  # nearly straight: yaw ill-defined
    right = np.zeros((n, 4)) + [0.4, -0.3, -0.6, 0.9]
    res = retarget_arms(body_points(left, right))
    got = _angles_by_name(res)
    assert res.held["LElbowYaw"] == 5 and res.held["RElbowYaw"] == 0
    assert np.allclose(got["LElbowYaw"], 0.6, atol=1e-6)


def test_sides_camera_swaps_mirrored_labels():
    rng = np.random.default_rng(8)
    left, right = _well_defined(rng, 60, "L"), _well_defined(rng, 60, "R")
    # subject 2.5 m in front of a camera at the origin, facing it (forward = -z), y up
    P = body_points(left, right, up_axis="+y")  # forward +x, left -z, up +y
    facing = Rotation.from_euler("y", 90, degrees=True)  # forward -> -z, left -> -x
    P = {k: facing.apply(v) + [0.0, 0.0, 2.5] for k, v in P.items()}
    honest = _angles_by_name(retarget_arms(P, sides="camera"))
    swapped = {("R" + k[1:] if k[0] == "L" else "L" + k[1:]) if k[0] in "LR" and k[1].isupper() else k: v for k, v in P.items()}
    res = retarget_arms(swapped, sides="camera")
    assert res.sides_swapped
    again = _angles_by_name(res)
    for n in honest:
        assert np.allclose(honest[n], again[n])
    assert np.degrees(np.abs(honest["LShoulderPitch"] - left[:, 0])).max() < 1.0
    # trusting the swapped labels gives other angles
    trusted = _angles_by_name(retarget_arms(swapped, sides="labels"))
    assert np.degrees(np.abs(trusted["LShoulderPitch"] - left[:, 0])).max() > 5.0


def test_library_fk_matches_the_test_fk():
    from demo_helpers import arm_points

    rng = np.random.default_rng(9)
    a = random_arm_angles(rng, 50, "R")
    e, w, h = arm_points(a, [0.0, -0.18, 0.0])
    fk = arm_forward_kinematics(a, "R", shoulder=[0.0, -0.18, 0.0], upper_length=0.30, fore_length=0.26, hand_length=0.08)
    assert np.allclose(fk["Elbow"], e) and np.allclose(fk["Wrist"], w) and np.allclose(fk["Hand"], h)
