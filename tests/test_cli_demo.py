"""``pcpg demo``: the whole pipeline on the built-in drumming demonstration, run once per module."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("dartpy", reason="the demo simulates NAO in DART")

FIGURES = ("fig_demonstration.png", "fig_cycles.png", "fig_period.png", "fig_learning.png", "fig_tracking.png", "fig_drum.png")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "pcpg-demo"
    r = subprocess.run([sys.executable, "-m", "pcpg", "demo", "-o", str(out), "--quick"],
                       capture_output=True, text=True, timeout=300)
    return r, out


def test_demo_succeeds_and_says_where_the_report_is(demo):
    r, out = demo
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1].startswith(f"report: {out / 'report.html'}")
    for k in range(1, 6):
        assert f"[{k}/5]" in r.stderr
    assert "round" in r.stderr and "decision" in r.stderr


def test_demo_writes_every_artefact(demo):
    _, out = demo
    expected = {
        "drumming.kinect.txt": 100_000, "pattern.json": 1_000, "trajectory.csv": 10_000,
        "report.html": 200_000, "report.json": 200,
        "simulation/metrics.json": 500, "simulation/trajectories.csv": 10_000, "simulation/robot.gif": 20_000,
        "simulation/tracking.png": 10_000, "simulation/still_0.png": 5_000,
    }
    expected.update({f: 10_000 for f in FIGURES})
    for name, size in expected.items():
        p = out / name
        assert p.is_file(), name
        assert p.stat().st_size > size, f"{name} is only {p.stat().st_size} bytes"
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(".")]
    assert not leftovers, leftovers


def test_the_recording_goes_through_the_normal_loader(demo):
    _, out = demo
    from pcpg.loaders import load_demonstration

    d = load_demonstration(out / "drumming.kinect.txt")
    assert d.source["format"] == "kinect"
    assert d.duration > 15


@pytest.mark.parametrize("name", FIGURES + ("simulation/still_0.png",))
def test_pictures_are_not_blank(demo, name):
    from matplotlib.image import imread

    img = imread(str(demo[1] / name))[..., :3]
    assert img.shape[0] > 300 and img.shape[1] > 600
    assert img.std() > 0.05  # not a flat picture
    # a real plot: plenty of pixels that are neither white nor the background
    assert np.mean(img.mean(axis=2) < 0.9) > 0.01


def test_the_html_is_self_contained(demo):
    _, out = demo
    html = (out / "report.html").read_text(encoding="utf-8")
    pngs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    gifs = re.findall(r'src="data:image/gif;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(pngs) >= len(FIGURES)
    assert len(gifs) == 1
    assert base64.b64decode(gifs[0])[:6] in (b"GIF87a", b"GIF89a")
    for data in pngs:
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    assert not re.search(r'<img src="(?!data:)', html), "an image is linked, not embedded"
    for words in ("Key numbers", "Demonstration and learned pattern", "The rhythm in the recording",
                  "Learning, round by round",
                  "tracking", "Drum hits against the beat", "fundamental", "cycle by cycle",
                  "Cycle by cycle: does the robot move as the person did?",
                  "Do it step by step", "pcpg learn drumming.kinect.txt"):
        assert words in html


def test_the_key_numbers(demo):
    _, out = demo
    numbers = json.loads((out / "report.json").read_text())
    import pcpg

    pattern = pcpg.Pattern.load(out / "pattern.json")
    assert numbers["pattern: fundamental"] == pytest.approx(pattern.fundamental)
    assert abs(numbers["pattern: frequency error"]) < 0.02
    assert numbers["learning: rounds"] >= 1
    assert numbers["drum: hits"] > 0
    # WristYaw is not learned (a skeleton cannot see it): the report lists it as held
    assert numbers["demonstration: held joints"] == ["LWristYaw", "RWristYaw"]
    assert "WristYaw" not in "".join(pattern.channel_names)
    assert numbers["learning: first period estimate"] == pytest.approx(pattern.provenance["estimate"]["period"])
    metrics = json.loads((out / "simulation" / "metrics.json").read_text())["metrics"]
    assert numbers["robot: tracking error"] == pytest.approx(metrics["rms_error_deg_worst"])
    assert pattern.provenance["source"]["path"] == str(out / "drumming.kinect.txt")
