"""The report's retargeting check, its wording for a generated demonstration, and its numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pcpg
from pcpg import report
from pcpg.builtin_demo import write_default_recording


@pytest.fixture(scope="module")
def kinect(tmp_path_factory):
    path = tmp_path_factory.mktemp("rt") / "drumming.kinect.txt"
    write_default_recording(path, seed=2)
    return path


def _angle(u, v):
    u, v = np.asarray(u, float), np.asarray(v, float)
    c = np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


@pytest.mark.parametrize("mirror", [False, True])
def test_the_retargeting_check_puts_nao_s_upper_arms_where_the_person_s_point(kinect, mirror):
    demo = pcpg.load_demonstration(kinect, mirror=mirror)
    assert not any(demo.cleaning["at_limit"].values())  # nothing held at a limit: NAO can follow exactly
    times, human, robot = report.retargeting_poses(demo, count=5)
    assert len(times) == len(human) == len(robot) == 5
    errors = []
    for h, r in zip(human, robot):
        for side in "LR":
            up_h = h[side + "Elbow"] - h[side + "Shoulder"]
            up_r = r[side + "Elbow"] - r[side + "Shoulder"]
            errors.append(_angle(up_h, up_r))
            other = "R" if side == "L" else "L"
            # the sides are told apart: each upper arm is nearer its own side's than the other's,
            # and each elbow is on its own side of the torso (left is +y)
            assert _angle(up_h, up_r) < _angle(up_h, r[other + "Elbow"] - r[other + "Shoulder"])
            assert (1 if side == "L" else -1) * r[side + "Elbow"][1] > 0
        assert h["LShoulder"][1] > 0 > h["RShoulder"][1]  # torso frame: left is +y
        assert np.linalg.norm(h["LShoulder"] - h["RShoulder"]) == pytest.approx(0.196)  # NAO's shoulder width
    # the raw, noisy points of one frame against the low-passed, resampled demonstration: a few degrees
    assert np.median(errors) < 3.0 and max(errors) < 10.0, errors


def test_the_report_holds_the_retargeting_check_and_the_share_at_a_limit(tmp_path):
    import os

    bvh = str(Path(__file__).resolve().parents[2] / "shared" / "demos" / "bandai_wave_bvh"
              / "dataset-1_bye_normal_001.bvh")

    if not os.path.exists(bvh):
        if os.environ.get("CI"):
            raise AssertionError("../shared/demos is missing on CI")
        pytest.skip("../shared/demos is not beside the checkout")
    demo = pcpg.load_demonstration(bvh)
    saved = {}
    real = report._save_figure

    def keep(fig, path):
        saved[str(path)] = fig
        real(fig, path)

    import unittest.mock as mock

    with mock.patch.object(report, "_save_figure", keep):
        out = report.plot_retargeting(demo, tmp_path / "fig_retargeting.png")
    assert out.exists() and out.stat().st_size > 20_000
    fig = saved[str(out)]
    bars = fig.axes[-1]
    texts = [t.get_text() for t in bars.texts]
    share = demo.cleaning["at_limit"]
    for joint in ("LElbowYaw", "RElbowYaw", "RElbowRoll"):
        assert share[joint] > 0.3
        assert f"{100 * share[joint]:.0f} %, up to {demo.cleaning['max_excess_deg'][joint]:.0f}\u00b0 past" in texts
    assert len(texts) == sum(1 for v in share.values() if v > 0)


def test_an_angle_table_has_no_skeleton_to_check(tmp_path):
    t = np.arange(300) / 30
    rec = tmp_path / "a.csv"
    rec.write_text("time,LShoulderPitch\n" + "\n".join(f"{x:.4f},{0.5 * np.sin(2 * np.pi * x):.5f}" for x in t))
    demo = pcpg.load_demonstration(rec)
    assert report.retargeting_poses(demo) is None
    assert report.plot_retargeting(demo, tmp_path / "x.png") is None and not (tmp_path / "x.png").exists()


def test_legends_say_generated_demonstration_when_it_was(monkeypatch, tmp_path):
    demo = pcpg.default_demonstration(seed=1)
    moving = [n for n in demo.joint_names if not n.endswith("WristYaw")]
    pattern = pcpg.Pattern.from_components(2 * np.pi * demo.source["generated"]["frequency_hz"],
                                           {n: (float(np.mean(demo[n])), [(1, 0.1, 0.0)]) for n in moving})
    figs = []
    monkeypatch.setattr(report, "_save_figure", lambda fig, path: figs.append(fig))
    report.plot_demonstration(demo, pattern, tmp_path / "d.png")
    labels = [t.get_text() for fig in figs for leg in fig.legends for t in leg.get_texts()]
    assert "generated demonstration (retargeted)" in labels
    assert report.demo_label(demo) == "generated demonstration"
    human = pcpg.Demonstration(demo.time, demo.angles, demo.joint_names, {"format": "kinect"}, demo.cleaning)
    assert report.demo_label(human) == "human demonstration"


def test_a_hand_made_demonstration_keeps_its_duration_in_the_table():
    t = np.arange(0, 12, 1 / 50)
    demo = pcpg.Demonstration(t, np.sin(2 * np.pi * t)[:, None], ("LShoulderPitch",), {}, {})
    rows = {what: (text, value) for _, what, text, value in report.key_numbers(demo)}
    assert rows["duration used"][0].startswith(f"{demo.duration:.1f} s;")
    assert "time recorded and cut" not in rows and "gaps filled" not in rows
