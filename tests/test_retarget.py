"""Retargeting: arm positions made by an independent NAO-convention FK come back as the angles;
the angles stay continuous through singular poses, across the atan2 seam and at the limits, and
the Cartesian error and the saturation are reported."""

from __future__ import annotations

import numpy as np
import pytest
from demo_helpers import SHARED_DEMOS
from scipy.spatial.transform import Rotation

from pcpg import nao
from pcpg.retarget import (
    arm_forward_kinematics,
    arm_joint_names,
    mirror_angles,
    retarget_arms,
    retargeting_line,
    _wrap,
    saturate,
    smoothing_weights,
)
from pcpg.testing.recordings import body_points, random_arm_angles

UP_AXES = ["+z", "+y", "-y", "+x", "-z"]


def _angles_by_name(res):
    return {n: res.angles[:, i] for i, n in enumerate(res.joint_names)}


def _well_defined(rng, n, side):
    """Random independent frames where every angle is well defined: the retargeting keeps them
    exactly (no smoothing: |cos ShoulderRoll| and |sin ElbowRoll| above 0.6)."""
    return random_arm_angles(rng, n, side, min_elbow=0.7, max_roll=0.9)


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
    from pcpg.testing.recordings import arm_points

    rng = np.random.default_rng(9)
    a = random_arm_angles(rng, 50, "R")
    e, w, h = arm_points(a, [0.0, -0.18, 0.0])
    fk = arm_forward_kinematics(a, "R", shoulder=[0.0, -0.18, 0.0], upper_length=0.30, fore_length=0.26, hand_length=0.08)
    assert np.allclose(fk["Elbow"], e) and np.allclose(fk["Wrist"], w) and np.allclose(fk["Hand"], h)


# -- continuity, saturation and the reported figures ----------------------------------------------
RATE = 30.0
LIMIT_L = dict(zip(nao.LEFT_ARM, zip(*nao.position_limits(nao.LEFT_ARM))))


def _direction(azimuth, elevation):
    """Unit vectors (T, 3) in the torso frame: azimuth from forward towards the left, elevation up."""
    az, el = np.broadcast_arrays(np.asarray(azimuth, dtype=float), np.asarray(elevation, dtype=float))
    return np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


def _left_arm_points(upper, fore, *, noise=0.0, seed=0):
    """Body points whose left upper arm and forearm point along ``upper``, ``fore`` (T, 3); the
    right arm holds a bent pose; ``noise`` (m) of Gaussian noise on the left elbow and wrist."""
    rng = np.random.default_rng(seed)
    n = upper.shape[0]
    P = body_points(np.zeros((n, 4)) + [0.3, 0.2, -0.5, -0.6], np.zeros((n, 4)) + [0.3, -0.2, 0.5, 0.6])
    P["LElbow"] = P["LShoulder"] + 0.30 * upper + noise * rng.standard_normal((n, 3))
    P["LWrist"] = P["LElbow"] + 0.26 * fore + noise * rng.standard_normal((n, 3))
    P["LHand"] = P["LWrist"] + 0.08 * fore
    return P


def _max_step_deg(res, joint):
    return float(np.degrees(np.abs(np.diff(res.angles[:, res.joint_names.index(joint)]))).max())


def _person_steps_deg(res):
    """Per frame step (T-1,): the largest rotation of the person's upper arm or forearm (deg)."""
    out = []
    for upper, fore in res.segments.values():
        for v in (upper, fore):
            out.append(np.degrees(np.arccos(np.clip(np.sum(v[1:] * v[:-1], axis=1), -1.0, 1.0))))
    return np.max(out, axis=0)


def _at(res, joint):
    return res.angles[:, res.joint_names.index(joint)]


def test_smooth_motion_round_trip_recovers_the_observable_angles():
    """Known NAO angles, smooth in time over the whole range -> forward kinematics -> points ->
    retargeting: the angles come back where they are observable, and everywhere the arm does."""
    t = np.arange(int(20 * RATE)) / RATE
    rng = np.random.default_rng(11)
    arms = {}
    for side in "LR":
        lo, hi = (np.asarray(v) for v in nao.position_limits([side + j for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")]))
        lo, hi = lo + 0.05, hi - 0.05
        if side == "L":
            hi[3] = -0.35
        else:
            lo[3] = 0.35
        f = rng.uniform(0.1, 0.4, size=4)
        ph = rng.uniform(0, 2 * np.pi, size=4)
        arms[side] = lo + (hi - lo) * (0.5 + 0.5 * np.sin(2 * np.pi * f * t[:, None] + ph))
    res = retarget_arms(body_points(arms["L"], arms["R"]))
    for side in "LR":
        want = arms[side]
        p, r, y, e = want.T
        sure_pitch = np.abs(np.cos(r)) >= 0.6
        sure_yaw = sure_pitch & (np.abs(np.sin(e)) >= 0.6)
        got = np.column_stack([_at(res, side + j) for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")])
        err = np.degrees(np.abs(got - want))
        assert err[sure_pitch][:, [0, 1]].max() < 1.0, err[sure_pitch].max(axis=0)
        assert err[sure_yaw][:, [2, 3]].max() < 1.0, err[sure_yaw].max(axis=0)
        assert 0.05 < sure_yaw.mean() < 0.95  # both kinds of frames occur
        e_deg = {k: np.degrees(v) for k, v in res.errors[side].items() if k != "hand_position"}
        # where an angle is interpolated the arm is still close: it matters little there
        assert e_deg["elbow"].max() < 3.0 and e_deg["hand"].max() < 5.0, {k: v.max() for k, v in e_deg.items()}
        assert np.all(_at(res, side + "WristYaw") == 0.0)
    # where the pitch is interpolated the forearm may ask for a yaw just beyond the limits
    assert sum(res.clipped.values()) < 0.02 * t.size


def test_continuity_through_a_straight_elbow():
    """The elbow straightens (to 1 deg) and bends again: ElbowYaw, undetermined when straight, is
    interpolated through instead of following the noise."""
    n = int(8 * RATE)
    s = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n * 2)  # 0..1..0 twice
    upper = _direction(np.radians(20), np.radians(-40))
    bend = np.radians(70) * (1 - s) + np.radians(1) * s
    fore = _direction(np.radians(20) - bend, np.radians(-40))  # bends inwards, as NAO's left elbow does
    P = _left_arm_points(np.repeat(upper, n, 0), fore, noise=0.005, seed=1)
    res = retarget_arms(P)
    assert res.held["LElbowYaw"] > 0
    assert _max_step_deg(res, "LElbowYaw") < 15.0
    assert _max_step_deg(res, "LShoulderPitch") < 5.0
    # where the elbow is bent, the yaw is the one of the noise-free arm, before and after the straight pose
    exact = retarget_arms(_left_arm_points(np.repeat(upper, n, 0), fore), method="per-frame")
    bent = np.abs(np.sin(_at(exact, "LElbowRoll"))) > 0.6
    assert bent[0] and bent[-1] and not bent.all()
    yaw_err = np.degrees(np.abs(_at(res, "LElbowYaw") - _at(exact, "LElbowYaw")))[bent]
    assert yaw_err.max() < 8.0
    assert np.all(_at(res, "LWristYaw") == 0.0)
    # the per-frame formulas follow the noise of the undetermined angle
    old = retarget_arms(P, method="per-frame")
    assert _max_step_deg(old, "LElbowYaw") > 30.0


def _straightening_elbow_take(rate, seconds=6.0):
    """The left elbow straightens to 3 deg every 2 s while the plane it bends in turns +-50 deg:
    ElbowYaw is undetermined near the straight poses and interpolated there."""
    t = np.arange(0.0, seconds, 1.0 / rate)
    s = 0.5 - 0.5 * np.cos(2 * np.pi * 0.5 * t)
    upper = _direction(np.full(t.size, np.radians(20)), np.full(t.size, np.radians(-40)))
    across = np.cross(upper, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across, axis=1)[:, None]
    turn = np.radians(50) * np.sin(2 * np.pi * 0.25 * t)
    plane = np.cos(turn)[:, None] * across + np.sin(turn)[:, None] * np.cross(upper, across)
    bend = np.radians(60) * (1 - s) + np.radians(3) * s
    fore = np.cos(bend)[:, None] * upper + np.sin(bend)[:, None] * plane
    return t, _left_arm_points(upper, fore)


def test_the_same_motion_retargets_alike_at_any_frame_rate():
    """The undetermined ElbowYaw is interpolated over the same time at 15 and 120 fps: the
    smoothing and the cost of a jump between limits are set in time, not in frames. Counted per
    frame, the 120 fps take was smoothed over an eighth of the time (5 deg RMS apart)."""
    (t1, P1), (t2, P2) = _straightening_elbow_take(15.0), _straightening_elbow_take(120.0)
    slow, fast = retarget_arms(P1, frame_rate=15.0), retarget_arms(P2, frame_rate=120.0)
    assert slow.held["LElbowYaw"] > 0 and fast.held["LElbowYaw"] > 0
    for joint in nao.LEFT_ARM:
        d = np.degrees(np.abs(np.interp(t1, t2, _at(fast, joint)) - _at(slow, joint)))
        assert d.max() < 0.5, (joint, d.max())
    per_frame = retarget_arms(P2)  # no rate given: weighed as at 15 fps
    d = np.degrees(np.interp(t1, t2, _at(per_frame, "LElbowYaw")) - _at(slow, "LElbowYaw"))
    assert np.sqrt(np.mean(d**2)) > 2.0
    for bad in (0.0, -30.0, float("nan")):
        with pytest.raises(ValueError, match="frame_rate"):
            retarget_arms(P1, frame_rate=bad)


def test_a_stay_beyond_the_far_limit_is_decided_alike_at_any_frame_rate():
    """The wanted angle crosses the point opposite the range and stays 0.5 s nearer the other
    limit: resting at the limit it entered by costs more per second than the two moves between
    the limits cost once. Weighed in time, the choice is the same at 15 and 120 fps (it stays);
    weighed per frame, the 120 fps take would move there and back."""
    lo, hi = nao.position_limits(["LElbowYaw"])
    lo, hi = float(lo[0]), float(hi[0])

    def wanted(rate):
        t = np.arange(0.0, 1.5, 1.0 / rate)
        return np.radians(np.interp(t, [0.0, 0.3, 0.5, 1.0, 1.2, 1.5], [100, 100, 200, 200, 100, 100]))

    for rate in (15.0, 120.0):
        a = wanted(rate)
        sat, _ = saturate(a, lo, hi, jump_weight=smoothing_weights(rate)[1])
        assert np.all(sat[_wrap(a) > hi] == hi) and np.all(sat[_wrap(a) < lo] == hi), rate
    sat, _ = saturate(wanted(120.0), lo, hi, jump_weight=1.0)
    assert np.any(sat == lo)


def test_a_position_table_loads_to_the_same_angles_at_any_frame_rate(tmp_path):
    """Through the loader (resampling, 6 Hz low-pass, retargeting at the table's own rate)."""
    from pcpg.testing.recordings import write_positions

    from pcpg.loaders import load_demonstration

    names = {p: p for p in ("LShoulder", "RShoulder", "LElbow", "RElbow", "LWrist", "RWrist", "Hips")}
    demos = []
    for rate in (15.0, 120.0):
        t, P = _straightening_elbow_take(rate)
        path = tmp_path / f"take{rate:.0f}.csv"
        write_positions(path, t, P, names)
        demos.append(load_demonstration(path, trim=False))
    slow, fast = demos
    assert fast.sample_rate == pytest.approx(120.0) and slow.sample_rate == pytest.approx(15.0)
    j = slow.joint_names.index("LElbowYaw")
    d = np.degrees(np.abs(np.interp(slow.time, fast.time, fast.angles[:, j]) - slow.angles[:, j]))
    assert np.sqrt(np.mean(d**2)) < 0.5 and d.max() < 2.0, (np.sqrt(np.mean(d**2)), d.max())


@pytest.mark.parametrize("azimuth_deg", [80.0, 85.0, 95.0, 100.0])
def test_continuity_through_the_arm_sideways(azimuth_deg):
    """Outstretched arm lifted from hanging to overhead through straight sideways, 5-10 deg in
    front of or behind the shoulder plane: ShoulderPitch sweeps from +90 to -90 deg through the
    front, continuously, and no flip leaks into ElbowYaw; ShoulderRoll saturates at 76 deg."""
    n = int(6 * RATE)
    s = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)  # 0..1..0 over 6 s
    el = np.radians(-85.0 + 170.0 * s)
    az = np.radians(azimuth_deg)
    P = _left_arm_points(_direction(az, el), _direction(az - np.radians(8), el), noise=0.005, seed=2)
    res = retarget_arms(P)
    # the person turns at most ~5 deg a frame here: NAO's joints stay within 2x that plus the
    # distance NAO's fastest joint covers in a frame (8.27 rad/s), except where the pitch sweeps
    # through the singular pose: there, no more than 45 deg a frame (the per-frame formulas flip)
    for j in ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"):
        assert _max_step_deg(res, j) < 45.0, (j, _max_step_deg(res, j))
    pitch = np.degrees(_at(res, "LShoulderPitch"))
    assert pitch[0] > 80 and pitch[n // 2] < -80  # hanging, then overhead
    roll = np.degrees(_at(res, "LShoulderRoll"))
    assert roll.max() == pytest.approx(np.degrees(LIMIT_L["LShoulderRoll"][1]))
    if abs(azimuth_deg - 90.0) < 6.0:
        assert res.held["LShoulderPitch"] > 0
    assert np.all(_at(res, "LWristYaw") == 0.0)
    # the arm is reproduced within the 14 deg NAO's roll limit leaves, on average much better
    err = np.degrees(res.errors["L"]["elbow"])
    assert np.sqrt(np.mean(err**2)) < 8.0 and err.max() < 35.0
    if azimuth_deg > 90.0:  # behind the shoulder plane the per-frame pitch crosses the seam and flips
        old = retarget_arms(P, method="per-frame")
        assert max(_max_step_deg(old, "LShoulderPitch"), _max_step_deg(old, "LElbowYaw")) > 200.0


def test_across_the_atan2_seam_pitch_rests_at_one_limit():
    """The upper arm points straight back and moves up and down across the horizontal: the
    wanted ShoulderPitch crosses +-180 deg (the atan2 seam) every half cycle. NAO, limited to
    +-119.5 deg, rests at one limit instead of wrapping to the other (the per-frame formulas jump
    by 239 deg)."""
    n = int(4 * RATE)
    el = np.radians(15.0) * np.sin(2 * np.pi * 1.0 * np.arange(n) / RATE)
    upper = _direction(np.radians(180.0), el)
    fore = _direction(np.radians(170.0), el - np.radians(30))
    res = retarget_arms(_left_arm_points(upper, fore))
    pitch = _at(res, "LShoulderPitch")
    lo, hi = LIMIT_L["LShoulderPitch"]
    assert np.allclose(pitch, pitch[0]) and (np.isclose(pitch[0], lo) or np.isclose(pitch[0], hi))
    rep = res.report()
    assert rep["at_limit"]["LShoulderPitch"] == 1.0
    assert rep["max_excess_deg"]["LShoulderPitch"] == pytest.approx(180.0 - np.degrees(hi) + 15.0, abs=0.5)
    assert max(_max_step_deg(res, j) for j in res.joint_names) < 10.0
    assert np.all(_at(res, "LWristYaw") == 0.0)
    old = retarget_arms(_left_arm_points(upper, fore), method="per-frame")
    assert _max_step_deg(old, "LShoulderPitch") > 200.0


def test_across_the_atan2_seam_elbow_yaw_rests_at_one_limit():
    """The forearm's yaw about the upper arm swings from 120 to 190 deg and back (beyond NAO's
    119.5 deg, across 180): ElbowYaw stays at +119.5 deg and ElbowRoll, the best bend for that
    yaw, moves smoothly."""
    n = int(4 * RATE)
    yaw = np.radians(155.0 + 35.0 * np.sin(2 * np.pi * 0.5 * np.arange(n) / RATE))
    a = np.column_stack([np.full(n, 0.6), np.full(n, 0.2), yaw, np.full(n, -0.9)])
    P = body_points(a, np.zeros((n, 4)) + [0.3, -0.2, 0.5, 0.6])
    res = retarget_arms(P)
    y = _at(res, "LElbowYaw")
    assert np.allclose(y, LIMIT_L["LElbowYaw"][1])
    assert _max_step_deg(res, "LElbowRoll") < 3.0
    # the bend of the forearm projected onto the plane NAO's elbow bends in at that yaw
    off = yaw - LIMIT_L["LElbowYaw"][1]
    assert np.allclose(_at(res, "LElbowRoll"), -np.arctan2(np.sin(0.9) * np.cos(off), np.cos(0.9)), atol=1e-6)
    assert _max_step_deg(res, "LElbowYaw") < 1e-6
    assert res.report()["max_excess_deg"]["LElbowYaw"] == pytest.approx(190.0 - np.degrees(LIMIT_L["LElbowYaw"][1]), abs=0.5)
    old = retarget_arms(P, method="per-frame")
    assert _max_step_deg(old, "LElbowYaw") > 200.0


def test_at_a_limit_the_joint_saturates_and_the_excess_is_reported():
    """The arm rises in front, over the head and 30 deg further back (pitch -150 deg wanted, NAO
    stops at -119.5): the pitch rests at the limit, never wraps to +119.5, and the report says
    for how many frames and how far beyond."""
    n = int(6 * RATE)
    s = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)
    p_wanted = np.radians(-150.0) * s  # 0 .. -150 .. 0 deg
    a = np.column_stack([p_wanted, np.full(n, 0.1), np.full(n, -0.4), np.full(n, -0.7)])
    P = body_points(a, np.zeros((n, 4)) + [0.3, -0.2, 0.5, 0.6])
    res = retarget_arms(P)
    pitch = _at(res, "LShoulderPitch")
    lo = LIMIT_L["LShoulderPitch"][0]
    beyond = p_wanted < lo
    assert np.allclose(pitch[beyond], lo)
    assert np.allclose(pitch[~beyond], p_wanted[~beyond], atol=1e-6)
    assert pitch.max() < 1e-6  # never wrapped to the upper limit
    assert _max_step_deg(res, "LShoulderPitch") < 3.0  # the wanted pitch moves 2.6 deg a frame at most
    rep = res.report()
    assert rep["clipped"]["LShoulderPitch"] == int(beyond.sum())
    assert rep["at_limit"]["LShoulderPitch"] == pytest.approx(beyond.mean())
    assert rep["max_excess_deg"]["LShoulderPitch"] == pytest.approx(150.0 - np.degrees(-lo), abs=0.2)
    # the elbow is off by exactly the excess where saturated; the forearm follows the person's
    err = res.errors["L"]
    assert np.degrees(err["elbow"]).max() == pytest.approx(150.0 - np.degrees(-lo), abs=0.2)
    assert np.degrees(err["hand"]).max() < 1.0
    assert rep["retarget_error"]["arms"]["R"]["elbow_deg"]["max"] < 1e-6


def test_saturate_chooses_one_limit_per_run_and_moves_where_it_matters_least():
    lo, hi = -2.0, 2.0
    # a short excursion across the point opposite the range (pi) stays at the limit it entered by
    a = np.radians([100, 110, 130, 170, 190, 200, 170, 130, 100])
    sat, exc = saturate(a, lo, hi)
    assert np.all(sat[2:8] == hi) and np.allclose(exc[4], np.radians(190) - hi)
    # a long stay near the other limit moves there once, at the sample where the angle matters least
    a = np.radians([100, 130, 170, 190] + [230] * 20 + [240, 100 - 360])
    cond = np.ones(a.size)
    cond[3] = 0.05
    sat, exc = saturate(a, lo, hi, cond)
    assert np.all(sat[1:3] == hi) and np.all(sat[3:25] == lo)
    assert np.all(exc >= 0) and np.all(exc[[0, 25]] == 0)


def test_report_figures_and_the_summary_line():
    n = int(6 * RATE)
    s = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)
    a = np.column_stack([np.radians(-150.0) * s, np.full(n, 0.1), np.full(n, -0.4), np.full(n, -0.7)])
    res = retarget_arms(body_points(a, np.zeros((n, 4)) + [0.3, -0.2, 0.5, 0.6]))
    rep = res.report()
    assert set(rep) == {"clipped", "at_limit", "max_excess_deg", "retarget_error"}
    err = rep["retarget_error"]
    assert err["method"] == "continuous" and set(err["arms"]) == {"L", "R"}
    for k in ("elbow_deg", "hand_deg", "hand_position"):
        assert set(err[k]) == {"rms", "max"} and 0 <= err[k]["rms"] <= err[k]["max"]
    line = retargeting_line(rep)
    share = 100 * rep["at_limit"]["LShoulderPitch"]
    assert line.startswith(f"retargeting: elbow error {err['elbow_deg']['rms']:.1f}° RMS (max {err['elbow_deg']['max']:.1f}°)")
    assert f"at a limit: LShoulderPitch {share:.0f} % of frames (max {rep['max_excess_deg']['LShoulderPitch']:.0f}° past)" in line
    assert "RShoulderPitch" not in line
    assert retargeting_line({"clipped": {}}) is None  # an angle table: nothing retargeted
    quiet = retargeting_line(retarget_arms(body_points(a * [0, 1, 1, 1], a * [0, -1, -1, -1])).report())
    assert quiet.endswith("at a limit: none")


def test_loaded_demonstration_records_the_retargeting(tmp_path):
    from pcpg.testing.recordings import write_kinect

    from pcpg.loaders import load_demonstration

    n = int(6 * RATE)
    s = 0.5 - 0.5 * np.cos(2 * np.pi * 1.0 * np.arange(n) / RATE)
    a = np.column_stack([np.radians(-150.0) * s, np.full(n, 0.1), np.full(n, -0.4), np.full(n, -0.7)])
    path = tmp_path / "raise.kinect.txt"
    write_kinect(path, np.arange(n) / RATE, body_points(a, np.zeros((n, 4)) + [0.3, -0.2, 0.5, 0.6]))
    d = load_demonstration(path, trim=False)
    c = d.cleaning
    assert c["at_limit"]["LShoulderPitch"] > 0.1 and c["at_limit"]["RShoulderPitch"] == 0.0
    assert c["clipped"]["LShoulderPitch"] == round(c["at_limit"]["LShoulderPitch"] * d.n_frames)
    assert c["max_excess_deg"]["LShoulderPitch"] == pytest.approx(30.5, abs=1.0)
    assert c["retarget_error"]["elbow_deg"]["max"] == pytest.approx(30.5, abs=1.0)
    assert c["retarget_error"]["hand_deg"]["rms"] < 1.0
    assert "LShoulderPitch" in retargeting_line(c, d.joint_names)


# -- the shared recordings --------------------------------------------------------------------------
SHARED_FILES = sorted(p for p in SHARED_DEMOS.glob("*/*") if p.suffix in (".bvh", ".txt")) if SHARED_DEMOS.is_dir() else []
PERSON_MAX_DEG_S = 720.0  # a person's upper arm or forearm turning faster than this is a tracking glitch
NAO_MAX_DEG_S = float(np.degrees(max(j.velocity for j in nao.ARM_JOINTS if not j.name.endswith("WristYaw"))))


def test_shared_recordings_present_or_skip():
    if not SHARED_DEMOS.is_dir():
        pytest.skip(f"{SHARED_DEMOS} is absent")
    assert SHARED_FILES


@pytest.mark.parametrize("path", SHARED_FILES, ids=[p.name for p in SHARED_FILES])
def test_shared_recording_retargets_without_jumps_the_person_did_not_make(path, monkeypatch):
    """Between two frames, no NAO joint turns more than twice as far as the person's upper arm or
    forearm did, plus the distance NAO's fastest arm joint covers in a frame (8.27 rad/s).

    Why twice: an angle is taken exactly only where its conditioning (|cos ShoulderRoll|,
    |sin ElbowRoll|) is at least 0.6, and there it turns at most 1/0.6 times as fast as the
    segment; where the conditioning is lower it is interpolated. Frame steps where the person's
    segment itself turns faster than 720 deg/s (a skeleton flipping for a frame: Kinect) are
    left out, and so are the steps either side of one: a poorly conditioned angle is interpolated
    across the glitch, which shares its jump with the neighbouring frame (a02_s08_e03, frames
    9-11: the forearm turns 95 deg in one step, ElbowYaw 69 deg in the step before it). The
    per-frame formulas break this bound on these recordings by up to 200 deg."""
    import pcpg.loaders as loaders
    from pcpg.loaders import load_demonstration

    captured = []

    def capture(*args, **kwargs):
        captured.append(retarget_arms(*args, **kwargs))
        return captured[-1]

    monkeypatch.setattr(loaders, "retarget_arms", capture)
    d = load_demonstration(path, trim=False)
    res = captured[0]
    dt = 1.0 / d.sample_rate
    person = _person_steps_deg(res)
    smooth = person <= PERSON_MAX_DEG_S * dt
    assert smooth.mean() > 0.6
    glitch = np.convolve(~smooth, np.ones(3), mode="same") > 0  # a glitch step and its neighbours
    steps = np.degrees(np.abs(np.diff(d.angles, axis=0)))
    bound = 2.0 * person + NAO_MAX_DEG_S * dt
    over = (steps > bound[:, None]) & ~glitch[:, None]
    assert not over.any(), {d.joint_names[j]: (int(i), round(float(steps[i, j]), 1), round(float(person[i]), 1)) for i, j in zip(*np.nonzero(over))}
    assert np.all(d.angles[:, [i for i, n in enumerate(d.joint_names) if n.endswith("WristYaw")]] == 0.0)
    # the figures are recorded
    c = d.cleaning
    assert set(c["at_limit"]) == set(d.joint_names) and all(0.0 <= v <= 1.0 for v in c["at_limit"].values())
    assert set(c["max_excess_deg"]) == set(d.joint_names)
    err = c["retarget_error"]
    for k in ("elbow_deg", "hand_deg", "hand_position"):
        assert np.isfinite(err[k]["rms"]) and 0.0 <= err[k]["rms"] <= err[k]["max"]
    assert retargeting_line(c, d.joint_names).startswith("retargeting: elbow error")
