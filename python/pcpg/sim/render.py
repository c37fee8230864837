"""Pictures of a simulation, drawn with matplotlib's Agg canvas (no display, no pyplot).

The robot is drawn from the body transforms recorded during the run (DART's OSG capture needs a
display): the torso as a box, each arm as its joint chain (shoulder, elbow, wrist, hand centre,
stick tip), the drum pad as a box; seen from the front (looking at NAO, its left on the right of
the picture) and from its right side (forward to the right).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import nao
from .model import LINKS

__all__ = ["plot_tracking", "plot_torques", "animate", "stills", "draw_frame"]

_LEFT_COLOR = "#1f77b4"
_RIGHT_COLOR = "#d62728"
_STICK_COLOR = "#8c564b"


def _save_figure(fig, path):
    from .._files import save_figure

    return save_figure(fig, path)


def _figure(width, height, dpi=100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _arm_panels(fig):
    """Ten panels (left arm in the left column, right in the right) with a fixed layout: the
    layout engine (``tight_layout``) measured every tick label and cost more than the drawing."""
    axes = fig.subplots(5, 2, sharex=True)
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.05, top=0.93, hspace=0.42, wspace=0.16)
    return axes


def plot_tracking(result, path):
    """Desired versus actual angle (deg) of every arm joint; saturated steps marked."""
    names = result.joint_names
    fig = _figure(11, 12)
    axes = _arm_panels(fig)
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
        ax.set_title(f"{name}  (RMS error {rms:.2f} deg)", fontsize=9, y=1.0)  # y: no auto-placement
        ax.set_ylabel("angle (deg)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("simulated time (s)", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"NAO arms: desired vs actual at speed x{result.metrics['speed']:g}", fontsize=11)
    _save_figure(fig, path)
    return Path(path)


def plot_torques(result, path):
    """Applied torque (N m) of every joint with NAO's effort limits."""
    names = result.joint_names
    fig = _figure(11, 12)
    axes = _arm_panels(fig)
    for j, name in enumerate(names):
        ax = axes[j % 5, j // 5]
        e = nao.joint(name).effort
        ax.plot(result.time, result.torque[:, j], lw=0.8, color=_LEFT_COLOR if j < 5 else _RIGHT_COLOR,
                label="applied torque")
        ax.axhline(e, color="k", lw=0.6, ls=":", label="effort limit (+/-)")
        ax.axhline(-e, color="k", lw=0.6, ls=":")
        share = 100 * result.metrics["saturation_share"][name]
        ax.set_title(f"{name}  (limit {e:.2f} N m, saturated {share:.1f} % of the time)", fontsize=9, y=1.0)
        ax.set_ylabel("torque (N m)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("simulated time (s)", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"NAO arms: applied joint torques at speed x{result.metrics['speed']:g}", fontsize=11)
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
    return _stills_at(result, [index], [path])[0]


class _FrameCanvas:
    """The front and side views on one Agg canvas: the still parts (axes, torso, pad) are drawn
    once; :meth:`image` redraws only the arms and sticks (matplotlib's blitting) and writes the
    time with Pillow (laying out a matplotlib text cost more than drawing the arms)."""

    def __init__(self, result, dpi):
        from matplotlib import font_manager
        from PIL import ImageFont

        self.result = result
        self.fig = _figure(9, 4.8, dpi=dpi)
        self.lines, self.text = _setup_axes(self.fig, result)
        self.moving = [a for group in self.lines.values() for a in group]
        for artist in self.moving + [self.text]:
            artist.set_animated(True)  # left out of the background
        self.canvas = self.fig.canvas
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.size = self.canvas.get_width_height()
        path = font_manager.findfont(font_manager.FontProperties(size=self.text.get_fontsize()))
        self.font = ImageFont.truetype(path, max(1, int(round(self.text.get_fontsize() * dpi / 72.0))))
        x, y = self.text.get_position()  # figure fraction, centred on its baseline
        self.text_xy = (x * self.size[0], (1.0 - y) * self.size[1])

    def image(self, f):
        from PIL import Image, ImageDraw

        _update(self.result, self.lines, self.text, f)
        self.canvas.restore_region(self.background)
        for artist in self.moving:
            self.fig.draw_artist(artist)
        img = Image.frombuffer("RGBA", self.size, bytes(self.canvas.buffer_rgba()), "raw", "RGBA", 0, 1).convert("RGB")
        ImageDraw.Draw(img).text(self.text_xy, self.text.get_text(), fill=(0, 0, 0), font=self.font, anchor="ms")
        return img


def _stills_at(result, indices, paths, dpi=100):
    """Stills of the recorded frames ``indices`` into ``paths`` (PNG), drawn on one canvas."""
    from .._files import atomic_path

    frames = _FrameCanvas(result, dpi)
    for index, path in zip(indices, paths):
        with atomic_path(path) as tmp:
            frames.image(int(index)).save(tmp, format="PNG")
    return [Path(p) for p in paths]


def stills(result, directory, count=3):
    """``count`` stills spread over the run: ``still_0.png`` ...; returns their paths."""
    n = len(result.frame_times)
    if n == 0:
        return []
    idx = np.unique(np.linspace(0, n - 1, count + 2)[1:-1].round().astype(int)) if n > 2 else np.arange(n)
    return _stills_at(result, idx, [Path(directory) / f"still_{k}.png" for k in range(len(idx))])


#: Frame rate of :func:`animate` (frames/s): the simulation records its frames at this rate, and
#: the GIF shows each of them, in real time (a subsampled 1.8 Hz beat would look stroboscopic).
GIF_FPS = 25.0


def animate(result, path, fps=None, max_frames=250, dpi=72):
    """Animated GIF (front and side views) of the recorded frames, in real time.

    Every recorded frame is shown (the simulation records them at 25 frames/s) for as long as it
    lasts (``fps``: default the recording's rate); a run of more than ``max_frames`` frames is
    shown over its last ``max_frames`` (a window of the run, not a subsample, so the motion stays
    smooth). The still parts are drawn once (:class:`_FrameCanvas`), and Pillow writes the GIF
    with one palette for every frame.
    """
    from PIL import Image

    from .._files import atomic_path

    n = len(result.frame_times)
    if n == 0:
        raise ValueError("the simulation recorded no frame to animate")
    first = max(0, n - int(max_frames))
    if fps is None:
        fps = 1.0 / float(np.median(np.diff(result.frame_times))) if n > 1 else GIF_FPS
    canvas = _FrameCanvas(result, dpi)
    images = [canvas.image(f) for f in range(first, n)]
    # one palette for all frames, from a few of them (a hit's orange tip included when there is one)
    pick = {0, len(images) // 2, len(images) - 1}
    if result.frame_contacts.size:
        hit = np.nonzero(result.frame_contacts[first:, :2].any(axis=1))[0]
        pick.update(int(h) for h in hit[:1])
    sample = [np.asarray(images[i]) for i in sorted(pick)]
    palette = Image.fromarray(np.concatenate(sample, axis=0)).quantize(
        colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    duration_ms = int(round(1000.0 / fps))
    with atomic_path(path) as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=duration_ms, loop=0)
    return Path(path)
