"""The 3D view of a simulation (pcpg.sim.view3d): one HTML file, no network, the model's own
shapes posed by the simulated joint angles; drawn by headless Chromium when it is installed."""

from __future__ import annotations

import html
import importlib.util
import io
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from sim_helpers import drum_components, make_pattern, needs_dart

pytest.importorskip("dartpy", reason="the 3D view poses the DART model")

from pcpg.errors import SimulationError  # noqa: E402
from pcpg.sim import simulate  # noqa: E402
from pcpg.sim import view3d  # noqa: E402
from pcpg.sim.model import STICK_LENGTH, STICK_TIP_RADIUS, model_links  # noqa: E402

needs_meshcat = pytest.mark.skipif(not view3d.view_available(),
                                   reason="meshcat (its bundled three.js viewer) is not installed")
pytestmark = [needs_dart]


@pytest.fixture(scope="module")
def drum_run():
    return simulate(make_pattern(drum_components()), 2.0, scene="drum")


@pytest.fixture(scope="module")
def page(drum_run, tmp_path_factory):
    if not view3d.view_available():
        pytest.skip("meshcat (its bundled three.js viewer) is not installed")
    path = tmp_path_factory.mktemp("view3d") / "robot3d.html"
    view3d.write_view(drum_run, path)
    return path


def _scene(path):
    text = path.read_text(encoding="utf-8")
    m = re.search(r'<script id="pcpg-scene" type="application/json">(.*?)</script>', text, re.S)
    assert m, "the scene's commands are in the page"
    return text, json.loads(m.group(1))


def _rotate(q, v):
    """Rotate v by the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


@needs_meshcat
def test_the_page_holds_everything_it_needs(page):
    text, _ = _scene(page)
    # every script is inline and nothing is loaded from elsewhere: no src/href to any URL
    scripts = re.findall(r"<script\b([^>]*)>", text)
    assert len(scripts) >= 3
    assert not [s for s in scripts if "src=" in s], scripts
    assert not re.search(r"""<(?:link|img|iframe|source|video|audio)\b[^>]*(?:src|href)\s*=\s*["']?(?:https?:)?//""", text, re.I)
    assert "MeshCat.Viewer" in text  # meshcat's viewer, inlined
    assert page.stat().st_size < 2_000_000


@needs_meshcat
def test_the_scene_is_the_models_shapes_posed_as_simulated(page, drum_run):
    _, cmds = _scene(page)
    objects = {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}
    # every shape of every body of the model, sticks included, and the pad
    for link in model_links(drumsticks=True):
        for k, shape in enumerate(link.shapes):
            obj = objects[f"/pcpg/robot/{link.name}/shape{k}"]
            geom = obj["geometries"][0]
            kind = {"BoxGeometry": "box", "CylinderGeometry": "cylinder", "SphereGeometry": "sphere"}[geom["type"]]
            assert kind == shape.kind, link.name
    pad = [c for c in cmds if c["type"] == "set_transform" and c["path"] == "/pcpg/pad"]
    assert len(pad) == 1
    np.testing.assert_allclose(pad[0]["matrix"][12:15], drum_run.pad.center, atol=1e-6)
    pad_geom = objects["/pcpg/pad"]["geometries"][0]
    np.testing.assert_allclose([pad_geom["width"], pad_geom["height"], pad_geom["depth"]], drum_run.pad.size)

    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    moving = [link.name for link in model_links(drumsticks=True) if link.name != "torso"]
    assert {f"/pcpg/robot/{n}" for n in moving} <= set(clips)
    assert "/pcpg/robot/torso" not in clips  # welded to the world
    fps = clips["/pcpg/robot/LStick"]["fps"]
    assert fps == view3d.VIEW_FPS
    # the stick tips of the animation are where the simulator recorded them during the run (its
    # picture frames, at the same 25 frames/s): forward kinematics of the simulated angles
    tip = np.array([STICK_LENGTH, 0.0, 0.0])
    n = len(drum_run.frame_times)
    for k, side in enumerate("LR"):
        tracks = {t["name"]: t for t in clips[f"/pcpg/robot/{side}Stick"]["tracks"]}
        assert len(tracks[".position"]["times"]) == n
        pos = np.array(tracks[".position"]["values"]).reshape(-1, 3)
        quat = np.array(tracks[".quaternion"]["values"]).reshape(-1, 4)
        tips = np.array([p + _rotate(q / np.linalg.norm(q), tip) for p, q in zip(pos, quat)])
        np.testing.assert_allclose(tips, drum_run.frames[:, k, 4], atol=5e-5)
        assert np.ptp(tips[:, 2]) > 0.03  # the sticks go up and down
    # the contact balls show in the frames whose steps had the stick on the pad
    for k, side in enumerate("LR"):
        (vis,) = clips[f"/pcpg/robot/{side}Stick/contact"]["tracks"]
        shown = np.array(vis["values"], bool)
        assert shown.size == n and 0 < shown.sum() < n
        every = 40  # steps per frame (1 kHz / 25 frames/s)
        want = [drum_run.contacts[i * every:(i + 1) * every, k].any() for i in range(n)]
        np.testing.assert_array_equal(shown, want)
    ball = objects[f"/pcpg/robot/LStick/contact"]["object"]["matrix"]
    assert ball[12] == pytest.approx(STICK_LENGTH - STICK_TIP_RADIUS)


@needs_meshcat
def test_a_run_without_the_drum_has_no_sticks_or_pad(tmp_path):
    comps = {k: v for k, v in drum_components().items() if k.startswith("L")}
    run = simulate(make_pattern(comps), 0.5)
    _, cmds = _scene(view3d.write_view(run, tmp_path / "v.html"))
    paths = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert "/pcpg/robot/LHand/shape0" in paths and "/pcpg/robot/torso/shape0" in paths
    assert not [p for p in paths if "Stick" in p or p == "/pcpg/pad"]


def test_without_meshcat_the_view_says_how_to_install_it(monkeypatch, tmp_path, drum_run):
    from pcpg import report

    find = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "meshcat" else find(name, *a))
    assert not view3d.view_available()
    with pytest.raises(SimulationError, match=re.escape('pip install "pcpg[view]"')):
        view3d.write_view(drum_run, tmp_path / "v.html")
    assert not (tmp_path / "v.html").exists()
    section = report.robot3d_section(tmp_path, drum_run)
    assert 'pip install "pcpg[view]"' in html.unescape(section)
    assert not (tmp_path / "robot3d.html").exists()


@needs_meshcat
def test_simulate_report_writes_the_view_and_embeds_it(tmp_path):
    pattern = make_pattern(drum_components())
    if not hasattr(pattern, "save"):
        pytest.skip("the C++ core is not built (no pattern file to simulate)")
    pattern.save(tmp_path / "p.json")
    r = subprocess.run([sys.executable, "-m", "pcpg", "simulate", str(tmp_path / "p.json"), "--scene", "drum",
                        "--duration", "1", "--quick", "-o", str(tmp_path / "sim")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "sim" / "robot3d.html").stat().st_size > 100_000
    assert "<iframe src='robot3d.html'" in (tmp_path / "sim" / "report.html").read_text()


# --- in a browser ----------------------------------------------------------------------------
def _chromium():
    from chromium_page import chromium_path

    if chromium_path() is None:
        pytest.skip("Chromium is not installed (Debian: apt-get install chromium)")


def _pixels(png):
    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert("RGB"), dtype=int)


def _colour_counts(a):
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    return {"left arm (blue)": int(np.sum((b > r + 50) & (b > g + 15))),
            "right arm (red)": int(np.sum((r > g + 70) & (r > b + 70))),
            "pad (yellow-green)": int(np.sum((r > 90) & (g > 90) & (b < 60) & (abs(r - g) < 40)))}


@needs_meshcat
def test_chromium_draws_the_scene_and_replays_it_without_errors(page, drum_run):
    _chromium()
    from chromium_page import Page

    with Page(width=800, height=560) as pg:
        pg.open(page)
        pg.frames(5)
        state = pg.evaluate("JSON.stringify({ready: !!(window.pcpgView && pcpgView.ready), "
                            "webgl: viewer.renderer.getContext() instanceof WebGLRenderingContext || "
                            "viewer.renderer.getContext() instanceof WebGL2RenderingContext, "
                            "canvases: document.querySelectorAll('canvas').length, "
                            "duration: viewer.animator.duration, playing: viewer.animator.playing})")
        state = json.loads(state)
        assert state["ready"] and state["webgl"] and state["canvases"] >= 1, state
        assert state["playing"]  # it starts playing by itself
        assert state["duration"] == pytest.approx(drum_run.frame_times[-1], abs=1e-3)
        shots = []
        for t in (0.3, 0.6):  # half a cycle apart: the arms are elsewhere
            pg.evaluate(f"pcpgView.seek({t})")
            pg.frames(3)
            assert float(pg.evaluate("viewer.animator.time")) == pytest.approx(t)
            shots.append(_pixels(pg.screenshot()))
        errors = pg.errors()
        requests = pg.requests()
    for a in shots:
        assert a.std() > 10  # not a blank page
        counts = _colour_counts(a)
        assert min(counts.values()) > 300, counts  # both arms and the pad are drawn
    moved = np.abs(shots[0] - shots[1]).sum(axis=-1) > 60
    assert moved.sum() > 1000  # the robot moved between the two times
    assert errors == []
    assert [u for u in requests if not u.startswith(("file:", "data:", "blob:"))] == []
