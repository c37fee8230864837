"""A 3D view of a simulation that a reader turns and replays in the browser, with no network.

:func:`write_view` writes one self-contained HTML file: the simulated NAO (torso, arm links,
drumsticks) and the drum pad, drawn from the model's own shapes (:func:`pcpg.sim.model.model_links`,
the boxes, cylinders and spheres the DART model is made of), posed by DART's forward kinematics
of the simulated joint angles at ``fps`` frames per second, and animated over the simulated time.

The viewer is meshcat's bundled three.js viewer (``meshcat/viewer/dist/main.min.js`` of the
PyPI package ``meshcat``, MIT licence), inlined into the page; the scene is given to it as
commands of its documented API (``set_object``, ``set_transform``, ``set_property``,
``set_animation``), so nothing of meshcat's Python side (its ZeroMQ server) is imported or run.
``pip install "pcpg[view]"`` installs it; without it :func:`write_view` raises
:class:`pcpg.errors.SimulationError` saying so.

In the page: drag to turn, scroll to zoom, right-drag to pan; the bar at the bottom plays,
pauses and scrubs the time; an orange ball at a stick tip marks a contact with the pad.
"""

from __future__ import annotations

import html
import importlib.util
import json
import math
from pathlib import Path

import numpy as np

from ..errors import SimulationError
from .model import STICK_LENGTH, STICK_TIP_RADIUS, TORSO_HEIGHT, model_links

__all__ = ["VIEW_FPS", "viewer_script_path", "view_available", "body_poses", "scene_commands", "view_html", "write_view"]

#: Frame rate (frames/s) of the animation.
VIEW_FPS = 25.0

_INSTALL = 'pip install "pcpg[view]"'
_COLORS = {"torso": 0xB8B8B8, "L": 0x1F77B4, "R": 0xD62728, "stick": 0x9C6B3E, "pad": 0xBCBD22,
           "hit": 0xFF7F0E, "floor": 0xE4E4E4}
_ROOT = "/pcpg"
_ORBIT_CENTRE = (0.12, 0.0, -0.05)  # m, world (torso) frame
_CAMERA = (0.62, 0.32, 0.24)  # m, camera offset from the orbit centre, world frame


def viewer_script_path() -> Path:
    """Path of meshcat's bundled viewer (``main.min.js``); SimulationError if meshcat is missing.

    The package is located without being imported (importing it starts nothing, but pulls in
    its server's modules)."""
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise SimulationError(f"the 3D view needs meshcat's three.js viewer: {_INSTALL} (or pip install meshcat)")
    for root in spec.submodule_search_locations:
        p = Path(root) / "viewer" / "dist" / "main.min.js"
        if p.is_file():
            return p
    raise SimulationError(f"meshcat is installed but its viewer (viewer/dist/main.min.js) is missing; "
                          f"reinstall it: {_INSTALL}")


def view_available() -> bool:
    """True if :func:`write_view` can find meshcat's viewer."""
    try:
        viewer_script_path()
    except SimulationError:
        return False
    return True


# --- geometry ------------------------------------------------------------------------------
def _rpy(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _matrix(R=None, p=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def _column_major(T):
    return [round(float(v), 6) for v in np.asarray(T).T.ravel()]


_Y_TO_Z = _matrix(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]))  # three.js cylinders lie on y


def _geometry(shape, uuid):
    if shape.kind == "box":
        x, y, z = shape.size
        return {"uuid": uuid, "type": "BoxGeometry", "width": x, "height": y, "depth": z}, np.eye(4)
    if shape.kind == "cylinder":
        r, length = shape.size
        return ({"uuid": uuid, "type": "CylinderGeometry", "radiusTop": r, "radiusBottom": r, "height": length,
                 "radialSegments": 24}, _Y_TO_Z)
    if shape.kind == "sphere":
        return ({"uuid": uuid, "type": "SphereGeometry", "radius": shape.size[0], "widthSegments": 20,
                 "heightSegments": 14}, np.eye(4))
    raise SimulationError(f"the 3D view cannot draw a shape of kind {shape.kind!r}")


def _mesh(geometry, intrinsic, color, name, opacity=1.0):
    """A three.js JSON object (ObjectLoader format) of one mesh."""
    return {
        "metadata": {"version": 4.5, "type": "Object"},
        "geometries": [geometry],
        "materials": [{"uuid": f"{name}-material", "type": "MeshLambertMaterial", "color": color,
                       "transparent": opacity < 1.0, "opacity": opacity, "side": 2}],
        "object": {"uuid": f"{name}-mesh", "type": "Mesh", "name": name, "geometry": geometry["uuid"],
                   "material": f"{name}-material", "matrix": _column_major(intrinsic)},
    }


def _shape_object(shape, color, name):
    geometry, inner = _geometry(shape, f"{name}-geometry")
    T = _matrix(_rpy(*shape.rpy), shape.xyz) @ inner
    return _mesh(geometry, T, color, name)


def _color(link_name):
    if link_name == "torso":
        return _COLORS["torso"]
    if link_name.endswith("Stick"):
        return _COLORS["stick"]
    return _COLORS[link_name[0]]


# --- the run's poses -----------------------------------------------------------------------
def _drumsticks(result) -> bool:
    if "drumsticks" in result.config:
        return bool(result.config["drumsticks"])
    return result.frames.ndim == 4 and result.frames.shape[2] > 4  # frames end at the stick tips


def _samples(result, fps):
    """Indices into the run's steps at ``fps`` frames per second (the first step included)."""
    t = np.asarray(result.time, float)
    if t.size == 0:
        raise SimulationError("the 3D view needs a simulation with at least one step")
    want = t[0] + np.arange(int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
    return np.clip(np.searchsorted(t, want - 1e-9), 0, t.size - 1)


def body_poses(result, fps=VIEW_FPS, arms=None):
    """World transforms (F, 4, 4) of every body at ``fps`` frames per second, from DART's forward
    kinematics of the simulated joint angles (``result.actual``).

    Returns ``(times, steps, poses)``: the frames' times (s, from the run's start), the indices of
    their control steps in ``result``, and ``{body name: (F, 4, 4) transforms}``."""
    from .simulate import make_arms

    idx = _samples(result, fps)
    if arms is None:
        arms = make_arms(drumsticks=_drumsticks(result))
    names = arms.body_names()
    poses = {n: np.empty((idx.size, 4, 4)) for n in names}
    for k, i in enumerate(idx):
        arms.set_state(result.actual[i])
        for n in names:
            poses[n][k] = arms.body_transform(n)
    return np.asarray(result.time, float)[idx] - float(result.time[0]), idx, poses


def _quaternion_xyzw(R):
    """Unit quaternion (x, y, z, w) of a rotation matrix (three.js order)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s)
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = (0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s)
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = ((R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = ((R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s)
    q = np.array(q)
    return q / np.linalg.norm(q)


def _contact_frames(result, idx):
    """Per frame and stick: did the stick touch the pad during the steps since the last frame?"""
    con = np.asarray(result.contacts, bool)
    out = np.zeros((idx.size, 2), bool)
    if con.size == 0:
        return out
    edges = np.append(idx, con.shape[0])
    for k in range(idx.size):
        a, b = edges[k], max(edges[k + 1], edges[k] + 1)
        out[k] = con[a:b, :2].any(axis=0)
    return out


# --- the scene -----------------------------------------------------------------------------
def scene_commands(result, fps=VIEW_FPS, arms=None) -> list[dict]:
    """The meshcat viewer commands that build and animate the scene of ``result`` (a
    :class:`pcpg.sim.SimulationResult`)."""
    times, idx, poses = body_poses(result, fps, arms)
    sticks = _drumsticks(result)
    links = {link.name: link for link in model_links(sticks)}
    cmds: list[dict] = [
        # a floor square under NAO's feet (instead of meshcat's 20 m grid); the camera orbits a point
        # between the chest and the pad, from the front, on the robot's left, a little above
        {"type": "set_property", "path": "/Grid", "property": "visible", "value": False},
        {"type": "set_object", "path": f"{_ROOT}/floor",
         "object": _mesh({"uuid": "floor-geometry", "type": "BoxGeometry", "width": 0.8, "height": 0.8, "depth": 0.002},
                         _matrix(p=(0.1, 0.0, -TORSO_HEIGHT - 0.001)), _COLORS["floor"], "floor")},
        {"type": "set_transform", "path": "/Cameras/default", "matrix": _column_major(_matrix(p=_ORBIT_CENTRE))},
        {"type": "set_property", "path": "/Cameras/default/rotated/<object>", "property": "position",
         "value": [_CAMERA[0], _CAMERA[2], -_CAMERA[1]]},  # the viewer's camera frame is y-up: (x, z, -y)
        {"type": "set_property", "path": "/Background", "property": "top_color", "value": [1.0, 1.0, 1.0]},
        {"type": "set_property", "path": "/Background", "property": "bottom_color", "value": [0.82, 0.84, 0.88]},
    ]
    tracks = []
    for name, T in poses.items():
        link = links.get(name)
        if link is None:
            continue
        path = f"{_ROOT}/robot/{name}"
        for k, shape in enumerate(link.shapes):
            cmds.append({"type": "set_object", "path": f"{path}/shape{k}",
                         "object": _shape_object(shape, _color(name), f"{name}-{k}")})
        cmds.append({"type": "set_transform", "path": path, "matrix": _column_major(T[0])})
        if name == "torso":
            continue  # welded to the world
        position = np.round(T[:, :3, 3], 5).ravel().tolist()
        quaternion = np.round(np.array([_quaternion_xyzw(R) for R in T[:, :3, :3]]), 5).ravel().tolist()
        tracks.append((path, [{"name": ".position", "type": "vector3", "values": position},
                              {"name": ".quaternion", "type": "quaternion", "values": quaternion}]))
    if sticks:
        hits = _contact_frames(result, idx)
        for k, side in enumerate(("L", "R")):
            path = f"{_ROOT}/robot/{side}Stick/contact"
            ball = _mesh({"uuid": f"{side}-contact-geometry", "type": "SphereGeometry",
                          "radius": 1.8 * STICK_TIP_RADIUS, "widthSegments": 16, "heightSegments": 12},
                         _matrix(p=(STICK_LENGTH - STICK_TIP_RADIUS, 0.0, 0.0)), _COLORS["hit"],
                         f"{side}-contact", opacity=0.75)
            cmds.append({"type": "set_object", "path": path, "object": ball})
            cmds.append({"type": "set_property", "path": path, "property": "visible", "value": bool(hits[0, k])})
            tracks.append((path, [{"name": ".visible", "type": "bool", "values": hits[:, k].tolist()}]))
    if result.pad is not None:
        pad = result.pad
        box = {"uuid": "pad-geometry", "type": "BoxGeometry", "width": pad.size[0], "height": pad.size[1],
               "depth": pad.size[2]}
        cmds.append({"type": "set_object", "path": f"{_ROOT}/pad", "object": _mesh(box, np.eye(4), _COLORS["pad"], "pad")})
        cmds.append({"type": "set_transform", "path": f"{_ROOT}/pad",
                     "matrix": _column_major(_matrix(_rpy(pad.roll, 0.0, 0.0), pad.center))})
    frames = list(range(len(times)))
    animations = [{"path": path, "clip": {"fps": fps, "name": "run",
                                          "tracks": [dict(tr, times=frames) for tr in trs]}}
                  for path, trs in tracks]
    if len(times) > 1:
        cmds.append({"type": "set_animation", "animations": animations,
                     "options": {"play": True, "repetitions": 1_000_000, "clampWhenFinished": True}})
    return cmds


_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
html, body {{ margin: 0; height: 100%; overflow: hidden; font-family: system-ui, sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#pcpg-caption {{ position: absolute; left: 8px; top: 6px; max-width: calc(100% - 270px); font-size: 13px; color: #222;
  background: rgba(255,255,255,0.75); padding: 3px 6px; border-radius: 4px; pointer-events: none; }}
#pcpg-bar {{ position: absolute; left: 8px; right: 8px; bottom: 8px; display: flex; gap: 8px;
  align-items: center; font-size: 13px; background: rgba(255,255,255,0.8); padding: 4px 8px; border-radius: 4px; }}
#pcpg-bar input[type=range] {{ flex: 1; }}
#pcpg-bar button {{ min-width: 4.5em; }}
#pcpg-time {{ font-variant-numeric: tabular-nums; min-width: 7.5em; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="pcpg-caption">{caption}</div>
<div id="pcpg-bar"><button id="pcpg-play" type="button">pause</button>
<input id="pcpg-scrub" type="range" min="0" max="{duration:.3f}" step="0.001" value="0" aria-label="time">
<span id="pcpg-time">t = 0.00 s</span></div>
<script>
{viewer}
</script>
<script id="pcpg-scene" type="application/json">{scene}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var pcpgScene = JSON.parse(document.getElementById("pcpg-scene").textContent);
pcpgScene.forEach(function (cmd) {{ viewer.handle_command(cmd); }});
viewer.show_background();
(function () {{
  var animator = viewer.animator, button = document.getElementById("pcpg-play");
  var scrub = document.getElementById("pcpg-scrub"), label = document.getElementById("pcpg-time");
  function now() {{ return animator.duration > 0 ? animator.time % animator.duration : 0; }}
  function show() {{ var t = now(); scrub.value = t; label.textContent = "t = " + t.toFixed(2) + " s";
    button.textContent = animator.playing ? "pause" : "play"; }}
  button.addEventListener("click", function () {{ if (animator.playing) animator.pause(); else animator.play(); show(); }});
  scrub.addEventListener("input", function () {{ if (animator.playing) animator.pause();
    animator.seek(parseFloat(scrub.value)); animator.display_progress(parseFloat(scrub.value)); show(); }});
  (function tick() {{ show(); requestAnimationFrame(tick); }})();
  window.pcpgView = {{ ready: true, commands: pcpgScene.length, duration: animator.duration,
    seek: function (t) {{ animator.pause(); animator.seek(t); animator.display_progress(t); show(); }} }};
}})();
</script>
</body></html>
"""


def view_html(result, fps=VIEW_FPS, title="NAO in DART (3D)", arms=None) -> str:
    """The self-contained HTML page of the 3D view (str); see :func:`write_view`."""
    script = viewer_script_path().read_text(encoding="utf-8")
    cmds = scene_commands(result, fps, arms)
    scene = json.dumps(cmds, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    duration = float(result.time[-1] - result.time[0]) if len(result.time) else 0.0
    parts = ["torso, arms"]
    if _drumsticks(result):
        parts.append("drumsticks")
    if result.pad is not None:
        parts.append("drum pad")
    caption = (f"{html.escape(title)}: {', '.join(parts)} as simulated ({duration:.1f} s at {fps:g} frames/s). "
               "Drag to turn, scroll to zoom, right-drag to pan."
               + (" Orange: a stick touching the pad." if _drumsticks(result) else ""))
    return _PAGE.format(title=html.escape(title), caption=caption, duration=duration,
                        viewer=script.replace("</script", "<\\/script"), scene=scene)


def write_view(result, path, fps=VIEW_FPS, title="NAO in DART (3D)", arms=None) -> Path:
    """Write the 3D view of ``result`` (a :class:`pcpg.sim.SimulationResult`) to ``path`` (an
    HTML file, written atomically) and return the path.

    Raises :class:`pcpg.errors.SimulationError` when meshcat's viewer is not installed (the
    message says ``pip install "pcpg[view]"``) or dartpy is missing.
    """
    from .._files import write_text

    fps = float(fps)
    if not (math.isfinite(fps) and 0.0 < fps <= 200.0):
        raise SimulationError(f"the 3D view's fps must be in (0, 200], got {fps!r}")
    return write_text(path, view_html(result, fps, title, arms))
