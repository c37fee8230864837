"""Bad input: every problem is a DemonstrationError naming the file and, where it applies, the line."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pcpg.errors import DemonstrationError
from pcpg.loaders import load_demonstration
from pcpg.testing.recordings import body_points, write_angles, write_bvh, write_kinect, write_msr, write_positions


def _body(n):
    t = np.arange(n) / 30
    left = np.zeros((n, 4)) + [0.5, 0.3, -0.2, -0.8] + 0.2 * np.sin(t)[:, None]
    right = np.zeros((n, 4)) + [0.5, -0.3, 0.2, 0.8] + 0.2 * np.sin(t)[:, None]
    P = body_points(left, right, up_axis="+y")
    P = {k: Rotation.from_euler("y", 90, degrees=True).apply(v) + [0, 0.9, 2.5] for k, v in P.items()}
    return t, left, right, P


def good_file(tmp_path, fmt, n=30):
    t, left, right, P = _body(n)
    if fmt == "kinect":
        f = tmp_path / "rec.txt"
        write_kinect(f, t * 1000, P)
    elif fmt == "msr3d":
        f = tmp_path / "rec_skeleton3D.txt"
        write_msr(f, P)
    elif fmt == "positions":
        f = tmp_path / "rec.csv"
        names = {"ShoulderLeft": "LShoulder", "ElbowLeft": "LElbow", "WristLeft": "LWrist", "ShoulderRight": "RShoulder",
                 "ElbowRight": "RElbow", "WristRight": "RWrist", "HipCenter": "Hips"}  # fmt: skip
        write_positions(f, t, P, names)
    elif fmt == "angles":
        f = tmp_path / "ang.csv"
        write_angles(f, t, np.column_stack([left, right]), [s + j for s in "LR" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")])
    else:
        f = tmp_path / "rec.bvh"
        write_bvh(f, left, right)
    return f


FORMATS = ["kinect", "msr3d", "positions", "angles", "bvh"]


def check(path, *, line=None, match=None, **kw):
    with pytest.raises(DemonstrationError) as e:
        load_demonstration(path, **kw)
    msg = str(e.value)
    assert str(path) in msg, msg
    assert e.value.path is not None and str(e.value.path) == str(path)
    if line is not None:
        assert f"{path}, line {line}:" in msg, msg
        assert e.value.line == line
    if match is not None:
        assert re.search(match, msg), msg
    return e.value


def data_line_numbers(path):
    return [i for i, s in enumerate(path.read_text().splitlines(), start=1) if s.strip() and not s.startswith("#")]


def replace_line(path, lineno, new):
    lines = path.read_text().splitlines()
    lines[lineno - 1] = new
    path.write_text("\n".join(lines) + "\n")


def first_motion_line(path):
    lines = path.read_text().splitlines()
    return lines.index(next(s for s in lines if s.startswith("Frame Time"))) + 2


def a_data_line(path, fmt, k=5):
    if fmt == "bvh":
        return first_motion_line(path) + k
    nums = data_line_numbers(path)
    return nums[k + (1 if fmt in ("positions", "angles") else 0)]


def test_missing_file(tmp_path):
    check(tmp_path / "nope.txt", match="not found")


def test_directory(tmp_path):
    check(tmp_path, match="directory")


@pytest.mark.parametrize("content", ["", "\n\n   \n"])
def test_empty_file(tmp_path, content):
    f = tmp_path / "empty.csv"
    f.write_text(content)
    check(f, match="empty")


def test_binary_file(tmp_path):
    f = tmp_path / "bin.txt"
    f.write_bytes(b"\x00\x01\x02garbage")
    check(f, match="binary")
    g = tmp_path / "latin.txt"
    g.write_bytes(b"1 2 3 4\n\xff\xfe 1 2\n")
    check(g, line=2, match="UTF-8")


@pytest.mark.parametrize("fmt", FORMATS)
def test_text_in_numeric_field_names_the_line(tmp_path, fmt):
    f = good_file(tmp_path, fmt)
    ln = a_data_line(f, fmt)
    fields = f.read_text().splitlines()[ln - 1].split("," if fmt in ("positions", "angles") else None)
    fields[2] = "abc"
    replace_line(f, ln, ("," if fmt in ("positions", "angles") else " ").join(fields))
    check(f, line=ln, match="text 'abc' in numeric field", format=fmt)


@pytest.mark.parametrize("fmt", FORMATS)
def test_wrong_column_count_names_the_line(tmp_path, fmt):
    f = good_file(tmp_path, fmt)
    ln = a_data_line(f, fmt, k=7)
    sep = "," if fmt in ("positions", "angles") else " "
    line = f.read_text().splitlines()[ln - 1]
    replace_line(f, ln, line + sep + "1.0")
    check(f, line=ln, match=r"expected \d+ (columns|channel values)", format=fmt)


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "1e300"])
def test_nan_and_inf_are_rejected(tmp_path, fmt, bad):
    f = good_file(tmp_path, fmt)
    ln = a_data_line(f, fmt, k=3)
    sep = "," if fmt in ("positions", "angles") else " "
    fields = f.read_text().splitlines()[ln - 1].split(sep.strip() or None)
    fields[-1] = bad
    replace_line(f, ln, sep.join(fields))
    check(f, line=ln, match="not finite|out of range", format=fmt)


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("n", [1, 2, 5])
def test_too_few_frames(tmp_path, fmt, n):
    f = good_file(tmp_path, fmt, n=n)
    check(f, match="too few frames", format=fmt)


def test_decreasing_timestamps(tmp_path):
    f = good_file(tmp_path, "kinect")
    nums = data_line_numbers(f)
    lines = f.read_text().splitlines()
    a, b = nums[10] - 1, nums[11] - 1
    lines[a], lines[b] = lines[b], lines[a]
    f.write_text("\n".join(lines) + "\n")
    check(f, line=nums[11], match="increase")


def test_unknown_joint_in_angle_table(tmp_path):
    f = tmp_path / "a.csv"
    write_angles(f, np.arange(20) / 10, np.zeros((20, 2)), ["LShoulderPitch", "LKnee"])
    check(f, line=1, match="LKnee", format="angles")


def test_untracked_everywhere_is_too_few_frames(tmp_path):
    t, _, _, P = _body(40)
    f = tmp_path / "k.txt"
    write_kinect(f, t, P, untracked=[(i, "ElbowLeft") for i in range(40)])
    check(f, match="LElbow is tracked in too few frames")


def test_bad_options(tmp_path):
    f = good_file(tmp_path, "kinect")
    check(f, arms="middle", match="arms")
    check(f, units="inch", match="units")
    check(f, time_units="hours", match="time_units")
    check(good_file(tmp_path, "angles"), angle_units="grad", match="angle_units")
    check(f, frame_rate=0, match="frame_rate")
    check(f, resample_rate=float("nan"), match="resample_rate")
    check(f, max_gap=-1, match="max_gap")
    check(f, min_confidence=2, match="min_confidence")


def test_msr_confidence_outside_unit_interval(tmp_path):
    f = good_file(tmp_path, "msr3d")
    ln = data_line_numbers(f)[47]
    fields = f.read_text().splitlines()[ln - 1].split()
    fields[3] = "1.5"
    replace_line(f, ln, " ".join(fields))
    check(f, line=ln, match="confidence")


# ---- broken BVH hierarchies ----------------------------------------------------------------

TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 12
Frame Time: 0.0333333
""" + "".join("0 0 0 0 0 0 0 0 0\n" for _ in range(12))


@pytest.mark.parametrize(
    "edit,line,match",
    [
        (lambda s: s.replace("  }\n}\nMOTION", "  }\nMOTION"), 15, "not closed"),
        (lambda s: s.replace("ROOT Hips", "ROOT Hips Extra"), 2, "expected '{'"),
        (lambda s: s.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation Xrotation"), 9, "channel names|channel values"),
        (lambda s: s.replace("CHANNELS 3 Zrotation", "CHANNELS x Zrotation"), 9, "not an integer"),
        (lambda s: s.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation Xrotation Wrotation"), 9, "channel names"),
        (lambda s: s.replace("    OFFSET 0 10 0\n", ""), 6, "no OFFSET"),
        (lambda s: s.replace("OFFSET 0 10 0", "OFFSET 0 ten 0"), 8, "text 'ten'"),
        (lambda s: s.replace("Frames: 12", "Frames: 14"), 30, "14"),
        (lambda s: s.replace("Frame Time: 0.0333333", "Frame Time: -1"), 18, "positive"),
        (lambda s: s.replace("Frame Time: 0.0333333", "FrameTime 0.03"), 18, "Frame Time"),
        (lambda s: s.replace("HIERARCHY\n", ""), 1, "HIERARCHY"),
        (lambda s: s.replace("JOINT Spine", "JOINT Hips"), 6, "used twice"),
        (lambda s: s.replace("End Site", "End Sight"), 10, "End Site"),
        (lambda s: s.replace("  }\n}\nMOTION", "  }\n}\n}\nMOTION"), 16, "without an open block"),
    ],
)
def test_broken_bvh_hierarchy(tmp_path, edit, line, match):
    f = tmp_path / "broken.bvh"
    text = edit(TINY)
    assert text != TINY
    f.write_text(text)
    check(f, line=line, match=match)


def test_bvh_without_motion(tmp_path):
    f = tmp_path / "nomotion.bvh"
    f.write_text(TINY.split("MOTION")[0])
    check(f, match="no MOTION")


def test_tiny_bvh_is_valid_apart_from_arms(tmp_path):
    # the reference text parses; it lacks arms, which is its own error
    f = tmp_path / "ok.bvh"
    f.write_text(TINY)
    check(f, match="no LShoulder positions")
