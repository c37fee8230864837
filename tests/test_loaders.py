"""Loaders on small files written by the tests, format detection, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pcpg import nao
from pcpg.errors import DemonstrationError
from pcpg.loaders import detect_format, load_demonstration, load_points
from pcpg.loaders.bvh import bvh_positions, parse_bvh
from pcpg.testing.recordings import (
    KINECT_V1,
    body_points,
    write_angles,
    write_bvh,
    write_kinect,
    write_msr,
    write_positions,
)

ARM4 = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")


def smooth_arms(t, seed=0):
    """Slowly varying arm angles (n, 4) per side, inside NAO's limits, elbow bent by 40 deg or
    more and the upper arm 40 deg or more from sideways: every angle is well defined, so the
    retargeting takes it exactly (it interpolates ill-conditioned ones)."""
    rng = np.random.default_rng(seed)
    f = 0.4 + 0.3 * rng.random(4)
    ph = rng.random(4) * 6
    s = np.sin(2 * np.pi * f * t[:, None] + ph)
    left = np.array([0.5, 0.4, -0.3, -1.0]) + s * [0.5, 0.25, 0.5, 0.3]
    right = np.array([0.5, -0.4, 0.3, 1.0]) + s[:, ::-1] * [0.5, -0.25, 0.5, 0.3]
    return left, right


def assert_close_deg(demo, side, want, tol, skip=0):
    for k, j in enumerate(ARM4):
        err = np.degrees(np.abs(demo[side + j][skip : len(want) - skip] - want[skip : len(demo) - skip, k]))
        assert err.max() < tol, (side + j, err.max())


def raw(**kw):
    """Options that keep every sample (no filter, no trimming), so angles can be compared."""
    return dict(lowpass_hz=None, trim=False, **kw)


# ---- Kinect SDK v1 -------------------------------------------------------------------------


def kinect_body(t, seed=0):
    left, right = smooth_arms(t, seed)
    facing = Rotation.from_euler("y", 90, degrees=True)  # torso forward -> -z (towards the sensor)
    P = body_points(left, right, up_axis="+y")
    P = {k: facing.apply(v) + [0.1, 0.9, 2.4] for k, v in P.items()}
    return left, right, P


@pytest.mark.parametrize("sep", [" ", ",", "\t"])
@pytest.mark.parametrize("unit,scale", [("s", 1.0), ("ms", 1e3), ("us", 1e6)])
def test_kinect_irregular_timestamps_in_any_unit(tmp_path, sep, unit, scale):
    rng = np.random.default_rng(1)
    n = 120
    t = np.cumsum(np.r_[0.0, 1 / 30 + rng.uniform(-0.006, 0.006, n - 1)])
    t[60:] += 0.05  # a late frame
    left, right, P = kinect_body(t)
    f = tmp_path / "rec.txt"
    write_kinect(f, 5000 * scale + t * scale, P, sep=sep)
    assert detect_format(f) == "kinect"
    d = load_demonstration(f, **raw())
    assert d.source["time_units"] == unit and d.source["format"] == "kinect"
    assert d.cleaning["irregular"] is True
    assert d.sample_rate == pytest.approx(1 / np.median(np.diff(t)), rel=1e-6)
    assert np.allclose(np.diff(d.time), np.diff(d.time)[0])  # uniform grid
    want_l, want_r = smooth_arms(d.time + d.cleaning["segment"][0])
    assert_close_deg(d, "L", want_l, 1.5)
    assert_close_deg(d, "R", want_r, 1.5)
    assert d.source["sides_swapped"] is False and d.source["units"] == "m"


def test_kinect_untracked_frames_and_joints_are_filled(tmp_path):
    n = 150
    t = np.arange(n) / 30
    left, right, P = kinect_body(t, seed=2)
    untracked = [(f, None) for f in range(40, 44)] + [(f, "WristLeft") for f in range(90, 96)]
    f = tmp_path / "k.csv"
    write_kinect(f, t, P, sep=",", untracked=untracked, header=True)
    d = load_demonstration(f, **raw())
    assert d.n_frames == n  # short gaps are filled, nothing cut
    assert d.cleaning["filled"]["LWrist"] == 4 + 6
    assert d.cleaning["filled"]["RWrist"] == 4
    assert d.cleaning["invalid"]["LWrist"] == 10
    outside = np.ones(n, bool)
    outside[38:46] = outside[88:98] = False
    for k, j in enumerate(ARM4):
        err = np.degrees(np.abs(d["L" + j] - left[:, k]))
        assert err[outside].max() < 1.0 and err.max() < 10.0, j  # interpolated across the gaps


def test_kinect_long_gap_keeps_longest_good_stretch(tmp_path):
    n = 200
    t = np.arange(n) / 30
    _, _, P = kinect_body(t, seed=3)
    untracked = [(f, "ElbowRight") for f in range(50, 80)]  # 1 s > max_gap
    f = tmp_path / "k.txt"
    write_kinect(f, t, P, untracked=untracked)
    d = load_demonstration(f, **raw())
    assert d.n_frames == n - 80  # frames 80..199 are the longest stretch
    assert d.cleaning["dropped_gaps"] == n - d.n_frames
    assert d.cleaning["segment"][0] == pytest.approx(t[80], abs=1e-9)
    # with a long max_gap the gap is bridged instead
    d2 = load_demonstration(f, max_gap=2.0, **raw())
    assert d2.n_frames == n and d2.cleaning["filled"]["RElbow"] == 30


def test_kinect_shoulder_hidden_longer_than_max_gap_is_placed_from_the_other(tmp_path):
    """A hand waving in front of the body hides the shoulder behind it for longer than max_gap
    (MSR a02_s08_e02: 0.7 s twice); the shoulders are rigidly linked, so the hidden one is placed
    from the other instead of cutting the recording down to the stretch after the last gap."""
    n = 200
    t = np.arange(n) / 30
    left, right, P = kinect_body(t, seed=3)
    untracked = [(f, "ShoulderRight") for f in range(50, 80)] + [(f, "ShoulderLeft") for f in range(120, 150)]
    f = tmp_path / "k.txt"
    write_kinect(f, t, P, untracked=untracked)
    d = load_demonstration(f, **raw())
    assert d.n_frames == n and d.cleaning["dropped_gaps"] == 0
    assert d.cleaning["filled"]["RShoulder"] == 30 and d.cleaning["filled"]["LShoulder"] == 30
    assert any("placed from LShoulder" in note for note in d.cleaning["notes"])
    assert_close_deg(d, "L", left, 1.0)
    assert_close_deg(d, "R", right, 1.0)
    # both shoulders hidden at once: nothing to place them from, the gap is cut as before
    both = [(f, j) for f in range(50, 80) for j in ("ShoulderRight", "ShoulderLeft")]
    write_kinect(f, t, P, untracked=both)
    assert load_demonstration(f, **raw()).n_frames == n - 80


def test_kinect_tracking_state_column_gives_confidence(tmp_path):
    n = 60
    t = np.arange(n) / 30
    _, _, P = kinect_body(t)
    w = np.full((n, 20), 2.0)
    w[20:25, KINECT_V1.index("HandRight")] = 1.0  # inferred
    w[30:33, KINECT_V1.index("ElbowLeft")] = 1.0
    f = tmp_path / "k.txt"
    write_kinect(f, t, P, w=w)
    d = load_demonstration(f, **raw())
    assert d.source["w_is_tracking_state"] is True
    assert d.cleaning["invalid"]["LElbow"] == 0  # inferred = 0.5 >= min_confidence
    d = load_demonstration(f, min_confidence=0.9, **raw())
    assert d.cleaning["invalid"]["LElbow"] == 3 and d.cleaning["filled"]["LElbow"] == 3


def test_kinect_declared_time_units_override_detection(tmp_path):
    n = 40
    t = np.arange(n) / 30
    _, _, P = kinect_body(t)
    f = tmp_path / "k.txt"
    write_kinect(f, t * 1000, P)
    d = load_demonstration(f, time_units="us", **raw())
    assert d.source["time_units"] == "us"
    assert d.sample_rate == pytest.approx(30000.0, rel=1e-6)


def test_kinect_pause_in_timestamps_is_cut(tmp_path):
    n = 150
    t = np.arange(n) / 30
    t[100:] += 3600.0  # an hour without frames
    _, _, P = kinect_body(t)
    f = tmp_path / "k.txt"
    write_kinect(f, t * 1000, P)
    d = load_demonstration(f, **raw())
    assert d.n_frames == 100 and d.cleaning["dropped_input_frames"] == 50
    assert any("pause" in note for note in d.cleaning["notes"])


def test_kinect_mirrored_labels_are_detected(tmp_path):
    n = 80
    t = np.arange(n) / 30
    left, right, P = kinect_body(t, seed=4)
    swapped = {("R" + k[1:] if k[0] == "L" else "L" + k[1:]) if k[0] in "LR" and k[1].isupper() else k: v for k, v in P.items()}
    f = tmp_path / "k.txt"
    write_kinect(f, t, swapped)
    d = load_demonstration(f, **raw())
    assert d.source["sides_swapped"] is True
    assert_close_deg(d, "L", left, 1.5)


# ---- MSR Real3D ----------------------------------------------------------------------------


def test_msr_confidence_and_frame_rate(tmp_path):
    n = 45
    t = np.arange(n) / 15
    left, right, P = kinect_body(t, seed=5)
    c = np.ones((n, 20))
    c[10:13, 7] = 0.1  # LElbow low confidence for 3 frames
    c[:, 11] = 0.0  # LHand never confident: dropped, not needed
    f = tmp_path / "a01_skeleton3D.txt"
    write_msr(f, P, c)
    assert detect_format(f) == "msr3d"
    d = load_demonstration(f, **raw())
    assert d.sample_rate == pytest.approx(15.0)
    assert d.cleaning["invalid"]["LElbow"] == 3 and d.cleaning["filled"]["LElbow"] == 3
    assert any("LHand" in note for note in d.cleaning["notes"])
    assert_close_deg(d, "L", left, 3.0)
    assert_close_deg(d, "R", right, 1.5)
    d30 = load_demonstration(f, frame_rate=30.0, **raw())
    assert d30.sample_rate == pytest.approx(30.0) and d30.duration == pytest.approx(d.duration / 2)
    d = load_demonstration(f, min_confidence=0.0, **raw())
    assert d.cleaning["invalid"]["LElbow"] == 0


def test_msr_partial_frame_is_an_error(tmp_path):
    n = 12
    t = np.arange(n) / 15
    _, _, P = kinect_body(t)
    f = tmp_path / "s.txt"
    write_msr(f, P)
    lines = f.read_text().splitlines()
    f.write_text("\n".join(lines[:-3]) + "\n")
    with pytest.raises(DemonstrationError, match="whole number") as e:
        load_demonstration(f)
    assert str(f) in str(e.value)


# ---- position tables -----------------------------------------------------------------------

NAME_SETS = {
    "kinect": {"ShoulderLeft": "LShoulder", "ElbowLeft": "LElbow", "WristLeft": "LWrist", "HandLeft": "LHand",
               "ShoulderRight": "RShoulder", "ElbowRight": "RElbow", "WristRight": "RWrist", "HandRight": "RHand",
               "SpineBase": "Hips", "ShoulderCenter": "Neck"},
    "mixamo": {"mixamorig:LeftArm": "LShoulder", "mixamorig:LeftForeArm": "LElbow", "mixamorig:LeftHand": "LWrist",
               "mixamorig:RightArm": "RShoulder", "mixamorig:RightForeArm": "RElbow", "mixamorig:RightHand": "RWrist",
               "mixamorig:LeftShoulder": "LShoulder", "mixamorig:RightShoulder": "RShoulder",
               "Hips": "Hips", "Spine": "Spine", "Neck": "Neck"},
    "upperarm_l": {"UpperArm_L": "LShoulder", "LowerArm_L": "LElbow", "Hand_L": "LWrist",
                   "UpperArm_R": "RShoulder", "LowerArm_R": "RElbow", "Hand_R": "RWrist", "Hips": "Hips"},
}  # fmt: skip


@pytest.mark.parametrize("names", sorted(NAME_SETS))
@pytest.mark.parametrize("up_axis,unit", [("+z", "mm"), ("+y", "cm"), ("-x", "m")])
def test_position_table_name_table_units_and_up_axes(tmp_path, names, up_axis, unit):
    n = 90
    t = np.arange(n) / 60
    left, right = smooth_arms(t, seed=6)
    P = body_points(left, right, up_axis=up_axis, unit=unit, torso=Rotation.from_euler("z", 2.0))
    cols = NAME_SETS[names]
    if names == "mixamo":  # the clavicle is inside the shoulder: move it off the arm joint
        P = dict(P, LShoulderC=P["LShoulder"] * 0.5, RShoulderC=P["RShoulder"] * 0.5)
        cols = dict(cols, **{"mixamorig:LeftShoulder": "LShoulderC", "mixamorig:RightShoulder": "RShoulderC"})
    f = tmp_path / "pos.csv"
    write_positions(f, t, P, cols)
    assert detect_format(f) == "positions"
    d = load_demonstration(f, **raw())
    assert d.source["units"] == unit
    assert d.source["up_axis_detected"] == up_axis
    assert d.source["shoulder_width_m"] == pytest.approx(0.36, rel=1e-3)
    assert_close_deg(d, "L", left, 1.0)
    assert_close_deg(d, "R", right, 1.0)


def test_position_table_joint_map_and_missing_joints(tmp_path):
    n = 30
    t = np.arange(n) / 30
    left, right = smooth_arms(t)
    P = body_points(left, right)
    cols = {"a": "LShoulder", "b": "LElbow", "c": "LWrist", "d": "RShoulder", "e": "RElbow", "f": "RWrist", "g": "Hips"}
    f = tmp_path / "p.txt"
    write_positions(f, t, P, cols, sep=" ")
    with pytest.raises(DemonstrationError, match="no LShoulder positions") as e:
        load_demonstration(f)
    assert str(f) in str(e.value)
    d = load_demonstration(f, joint_map=cols, **raw())
    assert_close_deg(d, "L", left, 1.0)
    # an arms-only table needs the up-axis
    arms = {k: v for k, v in cols.items() if v != "Hips"}
    write_positions(f, t, P, arms, sep=" ")
    with pytest.raises(DemonstrationError, match="up_axis") as e:
        load_demonstration(f, joint_map=arms)
    assert str(f) in str(e.value)
    d = load_demonstration(f, joint_map=arms, up_axis="z", **raw())
    assert_close_deg(d, "R", right, 1.0)


def _plug_in_gait(P, n, *, lost=()):
    """Plug-in Gait skin markers of the body points P: each wrist as a pair of markers 2.5 cm either
    side of it, the pelvis as four markers around the hips; ``lost`` frames lose LWRB (zeros)."""
    M = {}
    for s in "LR":
        M[s + "SHO"], M[s + "ELB"], M[s + "FIN"] = P[s + "Shoulder"], P[s + "Elbow"], P[s + "Hand"]
        across = np.array([0.0, 0.025, 0.0])
        M[s + "WRA"], M[s + "WRB"] = P[s + "Wrist"] + across, P[s + "Wrist"] - across
    for name, off in (("LASI", [0.1, 0.12, 0]), ("RASI", [0.1, -0.12, 0]), ("LPSI", [-0.1, 0.05, 0]), ("RPSI", [-0.1, -0.05, 0])):
        M[name] = P["Hips"] + off
    M["C7"], M["STRN"] = P["Neck"] + [-0.05, 0, 0], P["Spine"] + [0.1, 0, 0]
    M["LWRB"] = M["LWRB"].copy()
    M["LWRB"][list(lost)] = 0.0
    return M


def test_position_table_with_plug_in_gait_markers(tmp_path):
    """An optical mocap table names skin markers (Vicon's Plug-in Gait): LSHO, LELB, the wrist pair
    LWRA/LWRB (averaged), the pelvis markers (averaged into Hips). A marker pair that loses one
    marker is missing there, not shifted by half the pair's width, and the gap is filled."""
    n = 120
    t = np.arange(n) / 120
    left, right = smooth_arms(t, seed=3)
    P = body_points(left, right, up_axis="+y", unit="m")
    M = _plug_in_gait(P, n, lost=range(40, 46))
    f = tmp_path / "vicon.csv"
    write_positions(f, t, M, {k: k for k in M})
    rec = load_points(f)
    assert rec.source["joint_map"]["LWRA"] == rec.source["joint_map"]["LWRB"] == "LWrist"
    assert {rec.source["joint_map"][k] for k in ("LASI", "RASI", "LPSI", "RPSI")} == {"Hips"}
    assert np.allclose(rec.points["RWrist"], P["RWrist"], atol=1e-6)
    assert np.allclose(rec.points["Hips"], P["Hips"], atol=1e-6)
    assert np.all(rec.confidence["LWrist"][40:46] == 0) and np.all(rec.confidence["LWrist"][:40] == 1)
    d = load_demonstration(f, **raw())
    assert d.cleaning["filled"]["LWrist"] == 6
    assert_close_deg(d, "L", left, 1.0)
    assert_close_deg(d, "R", right, 1.0)


def test_isb_marker_names_map_to_the_joints_they_sit_on():
    from pcpg.loaders import resolve_names

    names = ["Subject1:L_SAE", "R_SAE", "L_HLE", "L_HME", "L_USP", "L_RSP", "L_HM2", "L_IAS", "R_IAS", "L_IPS",
             "R_IPS", "CV7", "TV10", "L_FLE"]  # fmt: skip
    got = resolve_names(names)
    assert got["Subject1:L_SAE"] == "LShoulder" and got["R_SAE"] == "RShoulder"
    assert got["L_HLE"] == got["L_HME"] == "LElbow" and got["L_USP"] == got["L_RSP"] == "LWrist"
    assert got["L_HM2"] == "LHand" and {got[n] for n in ("L_IAS", "R_IAS", "L_IPS", "R_IPS")} == {"Hips"}
    assert got["CV7"] == "Neck" and got["TV10"] == "Spine" and "L_FLE" not in got  # a knee marker


def test_joint_map_points_are_checked_and_unknown_names_are_listed(tmp_path):
    n = 30
    t = np.arange(n) / 30
    left, right = smooth_arms(t)
    P = body_points(left, right)
    cols = {"SHOU_L": "LShoulder", "SHOU_R": "RShoulder", "LeftForeArm": "LElbow", "LeftHand": "LWrist",
            "RightForeArm": "RElbow", "RightHand": "RWrist", "Hips": "Hips"}  # fmt: skip
    f = tmp_path / "p.csv"
    write_positions(f, t, P, cols)
    with pytest.raises(DemonstrationError, match=r"no LShoulder positions .*not recognised in the file: SHOU_L, SHOU_R\)") as e:
        load_demonstration(f)
    assert str(f) in str(e.value)
    with pytest.raises(DemonstrationError, match=r"joint_map must map 'SHOU_L' to one of pcpg's points .* not 'LeftShoulder'"):
        load_demonstration(f, joint_map={"SHOU_L": "LeftShoulder"})
    with pytest.raises(DemonstrationError, match="joint_map must map file joint names to points, got list"):
        load_demonstration(f, joint_map=["SHOU_L"])
    d = load_demonstration(f, joint_map={"SHOU_L": "LShoulder", "SHOU_R": "RShoulder"}, **raw())
    assert_close_deg(d, "L", left, 1.0)


def test_position_table_without_time_column_needs_frame_rate(tmp_path):
    n = 20
    left, right = smooth_arms(np.arange(n) / 30)
    P = body_points(left, right)
    f = tmp_path / "p.csv"
    lines = [",".join(f"{j}.{c}" for j in ("ShoulderLeft", "ElbowLeft", "WristLeft", "ShoulderRight", "ElbowRight", "WristRight", "HipCenter") for c in "xyz")]
    keys = ("LShoulder", "LElbow", "LWrist", "RShoulder", "RElbow", "RWrist", "Hips")
    for i in range(n):
        lines.append(",".join(f"{v:.6f}" for k in keys for v in P[k][i]))
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(DemonstrationError, match="frame_rate") as e:
        load_demonstration(f)
    assert f"{f}, line 1" in str(e.value)
    d = load_demonstration(f, frame_rate=25.0, **raw())
    assert d.sample_rate == pytest.approx(25.0)


# ---- BVH -----------------------------------------------------------------------------------


@pytest.mark.parametrize("orders", [("ZXY",), ("XYZ", "YZX"), ("ZYX", "YXZ", "XZY")])
@pytest.mark.parametrize("names", ["mixamo", "bandai"])
def test_bvh_any_channel_order(tmp_path, orders, names):
    n = 60
    t = np.arange(n) / 30
    left, right = smooth_arms(t, seed=7)
    f = tmp_path / "m.bvh"
    write_bvh(f, left, right, orders=orders, names=names)
    assert detect_format(f) == "bvh"
    d = load_demonstration(f, **raw())
    assert d.source["frame_rate"] == pytest.approx(30.0, rel=1e-4)
    assert d.source["units"] == "cm"
    assert_close_deg(d, "L", left, 0.5)
    assert_close_deg(d, "R", right, 0.5)


def test_bvh_position_channels_replace_offsets(tmp_path, monkeypatch):
    text = """HIERARCHY
ROOT Hips
{
  OFFSET 1 2 3
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 10 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
5 6 7 90 0 0 0 0 0
0 0 0 0 0 0 0 0 0
"""
    f = tmp_path / "tiny.bvh"
    f.write_text(text)
    with pytest.raises(DemonstrationError, match="too few frames"):
        load_demonstration(f)
    # the kinematics themselves, on the two frames
    from pcpg.loaders import bvh as bvh_mod

    monkeypatch.setattr(bvh_mod, "MIN_FRAMES", 1)
    data = parse_bvh(text, "tiny.bvh")
    pos = bvh_positions(data)
    assert np.allclose(pos["Hips"][0], [5, 6, 7]) and np.allclose(pos["Hips"][1], [0, 0, 0])
    assert np.allclose(pos["Arm"][0], [5, 16, 7])  # Rz(90) turns x into y
    assert np.allclose(pos["Arm"][1], [10, 0, 0])


def test_bvh_matches_bvhio_on_a_real_file():
    bvhio = pytest.importorskip("bvhio")
    from demo_helpers import SHARED_DEMOS

    files = sorted((SHARED_DEMOS / "bandai_wave_bvh").glob("*.bvh"))
    if not files:
        pytest.skip("shared demos not available")
    f = files[0]
    mine = bvh_positions(parse_bvh(f.read_text(), f))
    root = bvhio.readAsHierarchy(str(f))
    for frame in (0, 37):
        root.loadPose(frame)
        for j, _, _ in root.layout():
            assert np.allclose(mine[j.Name][frame], np.array(j.PositionWorld), atol=1e-2), j.Name


# ---- joint-angle tables --------------------------------------------------------------------


@pytest.mark.parametrize("units", ["rad", "deg"])
def test_angle_table_units_selection_and_mirror(tmp_path, units):
    n = 50
    t = np.arange(n) / 50
    left, right = smooth_arms(t)
    names = [s + j for s in "LR" for j in ARM4]
    a = np.column_stack([left, right])
    f = tmp_path / "ang.csv"
    write_angles(f, t, np.degrees(a) if units == "deg" else a, names)
    assert detect_format(f) == "angles"
    d = load_demonstration(f, angle_units=units, **raw())
    assert d.joint_names == tuple(names)
    assert np.allclose(d.angles, a, atol=1e-9)
    dl = load_demonstration(f, angle_units=units, arms="left", **raw())
    assert dl.joint_names == tuple(names[:4])
    dm = load_demonstration(f, angle_units=units, mirror=True, **raw())
    assert np.allclose(dm["RShoulderRoll"], -left[:, 1]) and np.allclose(dm["LShoulderPitch"], right[:, 0])


def test_angle_table_is_clipped_and_reported(tmp_path):
    n = 20
    t = np.arange(n) / 20
    a = np.zeros((n, 2))
    a[:, 0] = 3.0  # beyond the pitch limit
    a[:, 1] = -1.0
    f = tmp_path / "a.csv"
    write_angles(f, t, a, ["LShoulderPitch", "LElbowRoll"])
    d = load_demonstration(f, **raw())
    assert np.all(d["LShoulderPitch"] == nao.joint("LShoulderPitch").upper)
    assert d.cleaning["clipped"] == {"LShoulderPitch": n, "LElbowRoll": 0}


def test_save_csv_round_trip(tmp_path):
    n = 40
    t = np.arange(n) / 40
    left, right = smooth_arms(t)
    f = tmp_path / "a.csv"
    write_angles(f, t, np.column_stack([left, right]), [s + j for s in "LR" for j in ARM4])
    d = load_demonstration(f, **raw())
    out = tmp_path / "out.csv"
    d.save_csv(out)
    d2 = load_demonstration(out, clean=False)
    assert d2.joint_names == d.joint_names
    assert np.array_equal(d2.angles, d.angles) and np.allclose(d2.time, d.time)


# ---- format detection and override ---------------------------------------------------------


def test_format_override_and_unknown_format(tmp_path):
    n = 12
    t = np.arange(n) / 15
    _, _, P = kinect_body(t)
    f = tmp_path / "data.dat"
    write_msr(f, P)
    assert load_demonstration(f, format="real3d").source["format"] == "msr3d"
    with pytest.raises(DemonstrationError, match="columns") as e:
        load_demonstration(f, format="kinect")
    assert f"{f}, line 1" in str(e.value)
    with pytest.raises(DemonstrationError, match="unknown format") as e:
        load_demonstration(f, format="fbx")
    assert str(f) in str(e.value)
    g = tmp_path / "x.txt"
    g.write_text("1 2 3\n4 5 6\n")
    with pytest.raises(DemonstrationError, match="cannot tell the format") as e:
        load_demonstration(g)
    assert f"{g}, line 1" in str(e.value)


def test_load_points_gives_raw_positions(tmp_path):
    n = 30
    t = np.arange(n) / 30
    _, _, P = kinect_body(t)
    f = tmp_path / "k.txt"
    write_kinect(f, t, P)
    rec = load_points(f)
    assert np.allclose(rec.points["LElbow"], P["LElbow"], atol=1e-6)
    assert rec.up_axis == "+y" and rec.units == "m"


def test_clean_false_uses_the_samples_as_they_are(tmp_path):
    n = 40
    rng = np.random.default_rng(11)
    t = np.cumsum(np.r_[0.0, 1 / 30 + rng.uniform(-0.005, 0.005, n - 1)])
    _, _, P = kinect_body(t)
    f = tmp_path / "k.txt"
    write_kinect(f, t, P, untracked=[(10, "WristRight")])
    d = load_demonstration(f, clean=False)
    assert d.n_frames == n and np.allclose(d.time, t - t[0])  # not resampled
    assert d.cleaning["filled"] == {} and "not cleaned" in d.cleaning["notes"]
    c = load_demonstration(f)
    assert 1 <= c.cleaning["filled"]["RWrist"] <= 2 and c.cleaning["lowpass_hz"] == 6.0  # grid points in the gap


def test_declared_units_are_reported(tmp_path):
    n = 30
    t = np.arange(n) / 30
    left, right = smooth_arms(t)
    P = body_points(left, right, unit="mm")
    f = tmp_path / "p.csv"
    write_positions(f, t, P, {"LShoulder": "LShoulder", "LElbow": "LElbow", "LWrist": "LWrist", "RShoulder": "RShoulder",
                              "RElbow": "RElbow", "RWrist": "RWrist", "Hips": "Hips"})  # fmt: skip
    auto = load_demonstration(f, **raw())
    declared = load_demonstration(f, units="cm", **raw())
    assert auto.source["units"] == "mm" and not auto.source["units_declared"]
    assert declared.source["units"] == "cm" and declared.source["units_declared"]
    assert np.array_equal(auto.angles, declared.angles)  # angles are scale-free


def test_msr_fast_parse_equals_the_careful_one(tmp_path):
    # A plain file is parsed in one pass; a comment sends it through the line-by-line parse,
    # which names a bad line. Both must read the same numbers.
    from pcpg.loaders.msr import _fast_rows, parse_msr3d

    rng = np.random.default_rng(0)
    rows = np.column_stack([rng.normal(size=(20 * 12, 3)), rng.uniform(0, 1, 20 * 12)])
    text = "\n".join(" ".join(f"{v:.6f}" for v in r) for r in rows) + "\n"
    assert _fast_rows(text) is not None and _fast_rows("# note\n" + text) is None
    fast, careful = parse_msr3d(text), parse_msr3d("# note\n" + text)
    for name in fast.points:
        assert np.array_equal(fast.points[name], careful.points[name])
        assert np.array_equal(fast.confidence[name], careful.confidence[name])
