"""Baseline of benchmarks/bench_report.py: the simulation's pictures as they were drawn before the
saving was made faster, a frozen copy of python/pcpg/sim/render.py at commit c728d86 (imports made
absolute). Not part of the package; its docstring then was:

Pictures of a simulation, drawn with matplotlib's Agg canvas (no display, no pyplot).

The robot is drawn from the body transforms recorded during the run (DART's OSG capture needs a
display): the torso as a box, each arm as its joint chain (shoulder, elbow, wrist, hand centre,
stick tip), the drum pad as a box; seen from the front (looking at NAO, its left on the right of
the picture) and from its right side (forward to the right).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pcpg import nao
from pcpg.sim.model import LINKS

__all__ = ["plot_tracking", "plot_torques", "animate", "stills", "draw_frame"]

_LEFT_COLOR = "#1f77b4"
_RIGHT_COLOR = "#d62728"
_STICK_COLOR = "#8c564b"


def _save_figure(fig, path):
    from pcpg._files import save_figure

    return save_figure(fig, path)


def _figure(width, height, dpi=100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def plot_tracking(result, path):
    """Desired versus actual angle (deg) of every arm joint; saturated steps marked."""
    names = result.joint_names
    fig = _figure(11, 12)
    axes = fig.subplots(5, 2, sharex=True)
    t = result.time
    for j, name in enumerate(names):
        ax = axes[j % 5, j // 5]
        ax.plot(t, np.degrees(result.desired[:, j]), color="0.3", lw=1.2, ls="--", label="desired")
        ax.plot(t, np.degrees(result.actual[:, j]), color=_LEFT_COLOR if j < 5 else _RIGHT_COLOR,
                lw=1.0, label="actual")
        sat = result.saturated[:, j]
        if sat.any():
            ax.plot(t[sat], np.degrees(result.actual[sat, j]), ".", ms=2, color="orange",
                    label="torque saturated")
        rms = result.metrics["rms_error_deg"][name]
        ax.set_title(f"{name}  (RMS error {rms:.2f} deg)", fontsize=9)
        ax.set_ylabel("deg", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"NAO arms: desired vs actual at speed x{result.metrics['speed']:g}", fontsize=11)
    fig.tight_layout()
    _save_figure(fig, path)
    return Path(path)


def plot_torques(result, path):
    """Applied torque (N m) of every joint with NAO's effort limits."""
    names = result.joint_names
    fig = _figure(11, 12)
    axes = fig.subplots(5, 2, sharex=True)
    for j, name in enumerate(names):
        ax = axes[j % 5, j // 5]
        e = nao.joint(name).effort
        ax.plot(result.time, result.torque[:, j], lw=0.8, color=_LEFT_COLOR if j < 5 else _RIGHT_COLOR)
        ax.axhline(e, color="k", lw=0.6, ls=":")
        ax.axhline(-e, color="k", lw=0.6, ls=":")
        share = 100 * result.metrics["saturation_share"][name]
        ax.set_title(f"{name}  (saturated {share:.1f} % of the time)", fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=8)
    fig.tight_layout()
    _save_figure(fig, path)
    return Path(path)


def _torso_box():
    shape = LINKS[0].shapes[0]
    c, s = np.array(shape.xyz), np.array(shape.size)
    return c - 0.5 * s, c + 0.5 * s


def _pad_corners(pad):
    if hasattr(pad, "corners"):
        return pad.corners()
    c, s = np.array(pad.center), np.array(pad.size)
    return np.array([c - 0.5 * s, c + 0.5 * s])


def _hull(points):
    """Convex hull (counter-clockwise) of 2-D points, monotone chain."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _bounds(result):
    pts = result.frames.reshape(-1, 3) if result.frames.size else np.zeros((1, 3))
    lo, hi = _torso_box()
    pts = np.vstack([pts, lo, hi, [0, 0, 0.24]])
    if result.pad is not None:
        pts = np.vstack([pts, _pad_corners(result.pad)])
    return pts.min(axis=0) - 0.03, pts.max(axis=0) + 0.03


def _setup_axes(fig, result):
    from matplotlib.patches import Circle, Polygon, Rectangle

    lo, hi = _bounds(result)
    front, side = fig.subplots(1, 2)
    tlo, thi = _torso_box()
    for ax, (h, hname), title in ((front, (1, "y (m), robot's left"), "front"),
                                  (side, (0, "x (m), forward"), "side (from the right)")):
        ax.set_xlim(lo[h], hi[h])
        ax.set_ylim(lo[2], hi[2])
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(hname, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.add_patch(Rectangle((tlo[h], tlo[2]), thi[h] - tlo[h], thi[2] - tlo[2],
                               fc="0.85", ec="0.4", lw=1.0, zorder=1))
        ax.add_patch(Circle((0.0, 0.1265 + 0.06), 0.055, fc="0.9", ec="0.4", lw=1.0, zorder=1))
        if result.pad is not None:
            hull = _hull(_pad_corners(result.pad)[:, [h, 2]])
            ax.add_patch(Polygon(hull, closed=True, fc="#bcbd22", ec="#6b6b10", lw=1.0, zorder=2))
    front.set_ylabel("z (m), up", fontsize=8)
    lines = {}
    for ax, h in ((front, 1), (side, 0)):
        for k, color in enumerate((_LEFT_COLOR, _RIGHT_COLOR)):
            (arm,) = ax.plot([], [], "-o", color=color, lw=3, ms=4, zorder=4 if h == 0 else 3)
            (stick,) = ax.plot([], [], "-", color=_STICK_COLOR, lw=2, zorder=5)
            (tip,) = ax.plot([], [], "o", color=_STICK_COLOR, ms=5, zorder=6)
            lines[(h, k)] = (arm, stick, tip)
    text = fig.text(0.5, 0.02, "", ha="center", fontsize=9)
    return lines, text


def _update(result, lines, text, f):
    pts = result.frames[f]
    hits = result.frame_contacts[f] if result.frame_contacts.size else (False, False, False)
    sticks = pts.shape[1] > 4
    for (h, k), (arm, stick, tip) in lines.items():
        chain = pts[k, :4]
        arm.set_data(chain[:, h], chain[:, 2])
        if sticks:
            seg = pts[k, 3:5]
            stick.set_data(seg[:, h], seg[:, 2])
            tip.set_data([seg[1, h]], [seg[1, 2]])
            tip.set_color("#ff7f0e" if hits[k] else _STICK_COLOR)
            tip.set_markersize(9 if hits[k] else 5)
    t = result.frame_times[f]
    text.set_text(f"t = {t:5.2f} s   phase = {np.degrees(np.interp(t, result.time, result.phase)):5.0f} deg")


def draw_frame(result, index, path):
    """One still (front and side view) of recorded frame ``index``."""
    fig = _figure(9, 4.8)
    lines, text = _setup_axes(fig, result)
    _update(result, lines, text, index)
    _save_figure(fig, path)
    return Path(path)


def stills(result, directory, count=3):
    """``count`` stills spread over the run: ``still_0.png`` ...; returns their paths."""
    n = len(result.frame_times)
    if n == 0:
        return []
    idx = np.unique(np.linspace(0, n - 1, count + 2)[1:-1].round().astype(int)) if n > 2 else np.arange(n)
    return [draw_frame(result, int(i), Path(directory) / f"still_{k}.png") for k, i in enumerate(idx)]


def animate(result, path, fps=None, max_frames=150, dpi=72):
    """Animated GIF (front and side views) of the recorded frames, written with PillowWriter."""
    from matplotlib.animation import PillowWriter

    n = len(result.frame_times)
    step = max(1, int(np.ceil(n / max_frames)))
    frames = range(0, n, step)
    if fps is None:
        dtf = np.median(np.diff(result.frame_times)) * step if n > 1 else 0.04
        fps = max(1, int(round(1.0 / dtf)))
    fig = _figure(9, 4.8, dpi=dpi)
    lines, text = _setup_axes(fig, result)
    writer = PillowWriter(fps=fps)
    from pcpg._files import atomic_path

    with atomic_path(path) as tmp, writer.saving(fig, str(tmp), dpi):
        for f in frames:
            _update(result, lines, text, f)
            writer.grab_frame()
    return Path(path)
