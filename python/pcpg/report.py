"""A self-contained HTML report of a run: demonstration, learning, playback on the robot.

:func:`write_report` draws the pictures with matplotlib's Agg canvas (no display, no pyplot),
writes them as PNG files beside ``report.html`` and embeds them (and the robot's GIF) in the
HTML as base64, so the HTML file alone can be mailed or archived. Every section is optional:
give what you have (a demonstration and a learning result, a simulation, or all of them).

Pictures (file names in the output directory):

``fig_overview.png``      the run at a glance (robot, one joint, drum hits)
``fig_demonstration.png``  each joint of the demonstration against the learned pattern
``fig_learning.png``       oscillator frequencies over simulated learning time, and the error,
                           oscillators and fundamental round by round
``fig_tracking.png``       the robot's commanded against its simulated joint angles
``fig_drum.png``           the drum hits of both sticks against the beat, and their timing error
``report.json``            the key numbers of the report's table
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["write_report", "key_numbers", "observations", "plot_overview", "plot_demonstration", "plot_learning", "plot_tracking", "plot_drum"]

_LEFT = "#1f77b4"
_RIGHT = "#d62728"
_DEMO = "0.15"


def _figure(width: float, height: float, dpi: int = 100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _side_color(name: str) -> str:
    return _RIGHT if name.startswith("R") else _LEFT


def _grid(names: Sequence[str]):
    """(rows, columns, position of each name): left arm in the left column, right in the right."""
    left = [n for n in names if n.startswith("L")]
    right = [n for n in names if n.startswith("R")]
    other = [n for n in names if n not in left and n not in right]
    if left and right and not other:
        rows = max(len(left), len(right))
        pos = {n: (i, 0) for i, n in enumerate(left)}
        pos.update({n: (i, 1) for i, n in enumerate(right)})
        return rows, 2, pos
    cols = 1 if len(names) <= 4 else 2
    rows = math.ceil(len(names) / cols)
    return rows, cols, {n: (i % rows, i // rows) for i, n in enumerate(names)}


def _subplots(fig, names):
    rows, cols, pos = _grid(names)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    used = set(pos.values())
    for r in range(rows):
        for c in range(cols):
            if (r, c) not in used:
                axes[r, c].set_visible(False)
    return axes, pos, rows


# ---------------------------------------------------------------------------------------------
# pictures
# ---------------------------------------------------------------------------------------------
def align_pattern(pattern, time, values, channels=None, candidates: int = 720) -> float:
    """Phase phi_0 (rad) for which ``pattern.sample(time, phi_0)`` best matches ``values``
    (T, len(channels)); ``channels``: pattern channel indices of the columns (default all)."""
    phi0 = np.linspace(0.0, 2 * np.pi, candidates, endpoint=False)
    t = np.asarray(time, float)
    step = max(1, t.size // 200)
    ts, vs = t[::step], np.asarray(values, float)[::step]
    q = pattern.evaluate(phi0[:, None] + pattern.fundamental * ts[None, :])  # (P, T, C)
    if channels is not None:
        q = q[:, :, list(channels)]
    cost = np.sum((q - vs[None]) ** 2, axis=(1, 2))
    return float(phi0[int(np.argmin(cost))])


def plot_demonstration(demo, pattern, path, periods: float = 6.0, max_window: float = 8.0,
                       channel_error: Mapping[str, float] | None = None):
    """Each joint (deg) of the demonstration and of the learned pattern over a few periods in the
    middle of the recording.

    The pattern is played from the phase that best matches the window; the title of each joint
    gives the RMS difference over the window (and the learner's waveform error of that joint,
    ``channel_error``, when given). Returns the path.
    """
    names = [n for n in pattern.channel_names if n in demo.joint_names]
    idx = [demo.joint_names.index(n) for n in names]
    window = min(periods * pattern.period, max_window, demo.duration)
    mid = 0.5 * (demo.time[0] + demo.time[-1])
    m = (demo.time >= mid - 0.5 * window) & (demo.time <= mid + 0.5 * window)
    t = demo.time[m]
    x = demo.angles[m][:, idx]
    phi0 = align_pattern(pattern, t, x, [pattern.channel_names.index(n) for n in names])
    tt = np.linspace(t[0], t[-1], max(400, 40 * int(window / pattern.period + 1)))
    q = pattern.sample(tt, phi0)
    qd = pattern.sample(t, phi0)
    fig = _figure(11, 1.9 * math.ceil(len(names) / 2) + 1.2)
    axes, pos, rows = _subplots(fig, names)
    for j, name in enumerate(names):
        c = pattern.channel_names.index(name)
        ax = axes[pos[name]]
        ax.plot(t, np.degrees(x[:, j]), "o", color=_DEMO, ms=2.5, alpha=0.55, label="demonstration (retargeted)")
        ax.plot(tt, np.degrees(q[:, c]), "-", color=_side_color(name), lw=1.6, label="learned pattern")
        rms = float(np.degrees(np.sqrt(np.mean((qd[:, c] - x[:, j]) ** 2))))
        title = f"{name}   RMS difference {rms:.2f} deg"
        if channel_error and name in channel_error:
            title += f", waveform error {channel_error[name]:.3f}"
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("angle (deg)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25)
    for (r, c_), ax in np.ndenumerate(axes):
        if ax.get_visible() and (r == rows - 1 or not axes[min(r + 1, rows - 1), c_].get_visible()):
            ax.set_xlabel("time in the demonstration (s)", fontsize=8)
            ax.tick_params(labelbottom=True)
    first = axes[pos[names[0]]]
    handles, labels = first.get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(0.99, 0.965), fontsize=8, ncol=2, frameon=False)
    fig.suptitle(f"Demonstration vs learned pattern ({window:.1f} s from the middle of the recording; pattern at "
                 f"{pattern.frequency_hz:.3f} Hz, phase-aligned)", fontsize=11, x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    _save_figure(fig, path)
    return Path(path)


def _round_times(rounds):
    """Simulated time (s) at which each round starts (from the rounds' lengths)."""
    starts, t = [], 0.0
    for r in rounds:
        if r.get("start_time") is not None:
            t = float(r["start_time"])
        starts.append(t)
        d = r.get("simulated_time", r.get("duration"))
        if d is None:
            return []
        t += float(d)
    return starts


def final_round(rounds):
    """The round whose pattern was kept (``best``), else the last one; None without rounds."""
    if not rounds:
        return None
    for r in rounds:
        if r.get("best"):
            return r
    return rounds[-1]


def _count(value) -> float:
    """Total oscillators from a per-channel list of counts or of frequency lists."""
    if value is None:
        return float("nan")
    if isinstance(value, (list, tuple)):
        return float(sum(len(v) if isinstance(v, (list, tuple)) else int(v) for v in value))
    return float(value)


def plot_learning(result, path):
    """How repeated suggestion learning went: frequencies over simulated time, then per round
    the waveform error, the number of oscillators and the fundamental. Returns the path."""
    h = result.history
    rounds = list(result.rounds)
    pattern = result.pattern
    fig = _figure(11, 7.2 if rounds else 4.2)
    gs = fig.add_gridspec(2 if rounds else 1, 2, height_ratios=(1.35, 1.0) if rounds else None,
                          hspace=0.42, wspace=0.28)
    ax = fig.add_subplot(gs[0, :])
    tt = np.asarray(h.time, float)
    freq = np.asarray(h.frequency, float) / (2 * np.pi)
    names = pattern.channel_names
    chan = np.asarray(h.channel, int) if np.size(h.channel) else np.zeros(freq.shape[1] if freq.ndim == 2 else 0, int)
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    seen = set()
    if freq.ndim == 2 and freq.size:
        for k in range(freq.shape[1]):
            c = int(chan[k]) if k < chan.size else 0
            label = names[c] if c not in seen and c < len(names) else None
            seen.add(c)
            ax.plot(tt, freq[:, k], lw=0.8, color=cmap(c % 10), alpha=0.8, label=label)
    f0 = pattern.frequency_hz
    top = f0 * max(1, pattern.max_harmonic) * 1.25
    if freq.size and np.isfinite(freq).any():
        top = max(top, min(float(np.nanmax(freq)) * 1.05, 4 * top))
    n_lines = int(top // f0) if f0 > 0 else 0
    for k in range(1, min(max(1, pattern.max_harmonic), n_lines) + 1) if n_lines <= 24 else ():
        ax.axhline(k * f0, color="k", lw=0.6, ls=":", alpha=0.6, zorder=0)
    ax.text(tt[-1] if tt.size else 1.0, f0, f"  fundamental {f0:.3f} Hz", va="bottom", ha="right", fontsize=8)
    starts = _round_times(rounds)
    for i, s in enumerate(starts):
        ax.axvline(s, color="0.4", lw=0.8, ls="--")
        ax.text(s, top * 0.98, f" round {i}", fontsize=8, va="top", color="0.3")
    ax.set_ylim(0, top)
    if tt.size:
        ax.set_xlim(tt[0], tt[-1])
    ax.set_xlabel("simulated learning time (s)", fontsize=9)
    ax.set_ylabel("oscillator frequency (Hz)", fontsize=9)
    ax.set_title("Adaptive oscillator frequencies (dotted: harmonics of the learned fundamental)", fontsize=10)
    ax.tick_params(labelsize=8)
    if seen:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.005, 1.0), title="joint", title_fontsize=8,
                  frameon=False)

    if rounds:
        a1 = fig.add_subplot(gs[1, 0])
        a2 = fig.add_subplot(gs[1, 1])
        idx = np.arange(len(rounds))
        err = np.array([float(r.get("error", np.nan)) for r in rounds])
        from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

        a1.semilogy(idx, np.where(err > 0, err, np.nan), "o-", color="#2ca02c", lw=1.5, label="error")
        a1.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        a1.yaxis.set_major_formatter(FormatStrFormatter("%.3g"))
        a1.yaxis.set_minor_formatter(NullFormatter())
        tol = result.options.get("tolerance") if isinstance(result.options, Mapping) else None
        if tol:
            a1.axhline(float(tol), color="k", ls=":", lw=0.8, label=f"tolerance {float(tol):g}")
            a1.legend(fontsize=8)
        kept = [i for i, r in enumerate(rounds) if r.get("best")]
        if kept and np.isfinite(err[kept[0]]):
            a1.plot([kept[0]], [err[kept[0]]], "*", ms=16, color="#ff7f0e", zorder=5, label="pattern kept")
            a1.legend(fontsize=8)
        for i, e in zip(idx, err):
            if np.isfinite(e):
                a1.annotate(f"{e:.3f}", (i, e), textcoords="offset points", xytext=(0, 6), ha="center", fontsize=7)
        if np.isfinite(err).any():
            lo = min(float(np.nanmin(err)), float(tol) if tol else np.inf)
            a1.set_ylim(lo / 1.5, float(np.nanmax(err)) * 1.8)
        a1.set_xticks(idx)
        a1.set_xlabel("round", fontsize=9)
        a1.set_ylabel("waveform error (RMS / std)", fontsize=9)
        a1.set_title("Error of each round's pattern", fontsize=10)
        started = np.array([_count(r.get("oscillators")) for r in rounds], float)
        kept = np.array([_count(r.get("frequencies")) for r in rounds], float)
        a2.bar(idx - 0.2, started, width=0.4, color="0.8", label="oscillators started")
        a2.bar(idx + 0.2, kept, width=0.4, color="0.45", label="kept (merged, pruned)")
        a2.set_xticks(idx)
        a2.set_xlabel("round", fontsize=9)
        a2.set_ylabel("oscillators (all joints)", fontsize=9)
        a3 = a2.twinx()
        fund = np.array([float(r.get("fundamental") or np.nan) for r in rounds]) / (2 * np.pi)
        a3.plot(idx, fund, "s-", color="#9467bd", label="fundamental")
        a3.set_ylabel("fundamental (Hz)", fontsize=9, color="#9467bd")
        a3.tick_params(labelsize=8, colors="#9467bd")
        if np.isfinite(fund).any():
            lo, hi = np.nanmin(fund), np.nanmax(fund)
            pad = max(0.05 * hi, 1e-3)
            a3.set_ylim(max(0.0, lo - 3 * pad), hi + 3 * pad)
        a2.set_title("Oscillators and fundamental per round", fontsize=10)
        h1, l1 = a2.get_legend_handles_labels()
        h2, l2 = a3.get_legend_handles_labels()
        a2.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
        for a in (a1, a2):
            a.tick_params(labelsize=8)
            a.grid(alpha=0.25)
    method = result.options.get("method", "?") if isinstance(result.options, Mapping) else "?"
    what = f"{len(rounds)} rounds" if rounds else "one fixed oscillator pool"
    fig.suptitle(f"Learning ({method}): {what}, {result.wall_time:.1f} s of computation",
                 fontsize=11, x=0.02, ha="left")
    fig.subplots_adjust(left=0.08, right=0.87, top=0.9 if rounds else 0.84, bottom=0.08 if rounds else 0.13)
    _save_figure(fig, path)
    return Path(path)


def plot_tracking(sim, path, periods: float = 6.0, names: Sequence[str] | None = None):
    """Commanded vs simulated angle (deg) of the pattern's joints over the last periods of the run."""
    all_names = list(sim.joint_names)
    names = list(names or all_names)
    driven = set(sim.metrics.get("pattern_joints") or all_names)
    idx = [all_names.index(n) for n in names]
    speed = float(sim.metrics.get("speed", 1.0))
    period = float(sim.metrics.get("period_s", 0.0)) or None
    t = sim.time
    window = t[-1] - t[0]
    if period:
        window = min(window, periods * period / speed)
    m = t >= t[-1] - window
    fig = _figure(11, 1.9 * math.ceil(len(names) / 2) + 1.2)
    axes, pos, rows = _subplots(fig, names)
    rms = sim.metrics.get("rms_error_deg", {})
    mx = sim.metrics.get("max_error_deg", {})
    for j, name in zip(idx, names):
        ax = axes[pos[name]]
        ax.plot(t[m], np.degrees(sim.desired[m, j]), "--", color="0.25", lw=1.3, label="commanded (pattern generator)")
        ax.plot(t[m], np.degrees(sim.actual[m, j]), "-", color=_side_color(name), lw=1.2, label="simulated NAO (blue left, red right arm)")
        sat = sim.saturated[:, j] & m
        if sat.any():
            ax.plot(t[sat], np.degrees(sim.actual[sat, j]), ".", ms=2, color="orange", label="torque saturated")
        held = "" if name in driven else " (held, not in the pattern)"
        ax.set_title(f"{name}{held}   RMS {rms.get(name, float('nan')):.2f} deg, max {mx.get(name, float('nan')):.2f} deg",
                     fontsize=9)
        ax.set_ylabel("angle (deg)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25)
    for (r, c_), ax in np.ndenumerate(axes):
        if ax.get_visible() and (r == rows - 1 or not axes[min(r + 1, rows - 1), c_].get_visible()):
            ax.set_xlabel("simulated time (s)", fontsize=8)
            ax.tick_params(labelbottom=True)
    handles, labels = [], []
    for ax in axes.flat:
        for hd, lb in zip(*ax.get_legend_handles_labels()):
            if lb not in labels:
                handles.append(hd)
                labels.append(lb)
    fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(0.99, 0.965), fontsize=8, ncol=3, frameon=False)
    fig.suptitle(f"Robot tracking at speed x{speed:g} (last {window:.1f} s shown; errors over the whole run)", fontsize=11, x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    _save_figure(fig, path)
    return Path(path)


def plot_drum(sim, path):
    """Hits of both sticks against the beat (expected hit times), and the timing error of each."""
    drum = sim.metrics["drum"]
    fig = _figure(11, 5.2)
    gs = fig.add_gridspec(2, 1, height_ratios=(1.0, 1.1), hspace=0.55)
    ax = fig.add_subplot(gs[0])
    t0, t1 = float(sim.time[0]), float(sim.time[-1])
    errors = {}
    for k, (side, color) in enumerate((("left", _LEFT), ("right", _RIGHT))):
        d = drum[side]
        exp = np.asarray(d.get("expected_times_s", []), float)
        hits = np.asarray(d.get("hit_times_s", []), float)
        y = 1 - k
        ax.vlines(exp, y - 0.32, y + 0.32, color="0.55", lw=1.2, label="beat (expected hit)" if k == 0 else None)
        ax.plot(hits, np.full(hits.size, y), "v", color=color, ms=8, label=f"{side} stick hit")
        if exp.size and hits.size:
            near = exp[np.argmin(np.abs(hits[:, None] - exp[None, :]), axis=1)]
            errors[side] = 1000 * (hits - near)
    ax.set_yticks([1, 0])
    ax.set_yticklabels(["left stick", "right stick"], fontsize=9)
    ax.set_ylim(-0.7, 1.7)
    ax.set_xlim(t0, t1)
    ax.set_xlabel("simulated time (s)", fontsize=9)
    ax.tick_params(labelsize=8)
    ax.legend(fontsize=8, ncol=3, loc="upper right", bbox_to_anchor=(1.0, 1.32), frameon=False)
    ax.set_title(f"Drum hits: {drum['hits']} of {drum['expected_hits']} expected "
                 f"({drum['missed']} missed, {drum['extra']} extra)", fontsize=10, loc="left")
    ax.grid(axis="x", alpha=0.25)

    a2 = fig.add_subplot(gs[1])
    allerr = np.concatenate(list(errors.values())) if errors else np.empty(0)
    if allerr.size:
        lim = max(5.0, float(np.max(np.abs(allerr))) * 1.1)
        bins = np.linspace(-lim, lim, 31)
        for side, color in (("left", _LEFT), ("right", _RIGHT)):
            if side in errors:
                jit = drum[side].get("timing_jitter_s")
                off = drum[side].get("timing_offset_s")
                label = f"{side}: offset {1000 * off:+.1f} ms" if off is not None and math.isfinite(off) else side
                if jit is not None and math.isfinite(jit):
                    label += f", jitter {1000 * jit:.1f} ms"
                a2.hist(errors[side], bins=bins, color=color, alpha=0.6, label=label)
        from matplotlib.ticker import MaxNLocator

        a2.yaxis.set_major_locator(MaxNLocator(integer=True))
        a2.axvline(0, color="k", lw=0.8)
        a2.legend(fontsize=8)
    else:
        a2.text(0.5, 0.5, "no hits", ha="center", va="center", transform=a2.transAxes)
    a2.set_xlabel("hit time minus nearest beat (ms)", fontsize=9)
    a2.set_ylabel("hits", fontsize=9)
    a2.set_title("Timing of the hits", fontsize=10, loc="left")
    a2.tick_params(labelsize=8)
    a2.grid(alpha=0.25)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.86, bottom=0.1)
    _save_figure(fig, path)
    return Path(path)


def plot_overview(demo, pattern, sim, path, joint: str | None = None, dpi: int = 80):
    """One picture of the whole run: the robot at a drum hit (front and side views), one joint of
    the demonstration against the learned pattern, and the hits against the beat."""
    from .sim import render

    fig = _figure(13, 4.4, dpi=dpi)
    left, right = fig.subfigures(1, 2, width_ratios=(1.25, 1.0), wspace=0.02)
    lines, text = render._setup_axes(left, sim)
    f = 0
    if sim.frame_contacts.size:
        hit = np.nonzero(sim.frame_contacts[:, 0] | sim.frame_contacts[:, 1])[0]
        if hit.size:
            f = int(hit[min(len(hit) - 1, len(hit) // 2)])
    if len(sim.frame_times):
        render._update(sim, lines, text, f)
    left.suptitle("simulated NAO drumming (orange tip: stick on the pad)", fontsize=10)
    a1, a2 = right.subplots(2, 1, gridspec_kw={"height_ratios": (1.4, 1.0), "hspace": 0.6})
    right.subplots_adjust(left=0.1, right=0.86, top=0.9, bottom=0.12)
    names = [n for n in pattern.channel_names if n in demo.joint_names]
    if joint is None:
        joint = max(names, key=lambda n: float(np.std(demo[n])))
    c = pattern.channel_names.index(joint)
    window = min(4 * pattern.period, demo.duration)
    mid = 0.5 * (demo.time[0] + demo.time[-1])
    m = (demo.time >= mid - 0.5 * window) & (demo.time <= mid + 0.5 * window)
    t, x = demo.time[m], demo[joint][m]
    phi0 = align_pattern(pattern, t, x[:, None], [c])
    tt = np.linspace(t[0], t[-1], 400)
    a1.plot(t, np.degrees(x), "o", color=_DEMO, ms=3, alpha=0.6, label="human demonstration")
    a1.plot(tt, np.degrees(pattern.sample(tt, phi0)[:, c]), color=_side_color(joint), lw=1.8, label="learned pattern")
    a1.set_title(f"{joint}: demonstration vs learned ({pattern.frequency_hz:.2f} Hz)", fontsize=10)
    a1.set_xlabel("time (s)", fontsize=8)
    a1.set_ylabel("angle (deg)", fontsize=8)
    lo, hi = a1.get_ylim()
    a1.set_ylim(lo, hi + 0.45 * (hi - lo))
    a1.legend(fontsize=7, loc="upper right", ncol=2, frameon=False)
    a1.tick_params(labelsize=7)
    a1.grid(alpha=0.25)
    drum = sim.metrics.get("drum")
    if drum:
        for k, (side, color) in enumerate((("left", _LEFT), ("right", _RIGHT))):
            exp = np.asarray(drum[side].get("expected_times_s", []), float)
            hits = np.asarray(drum[side].get("hit_times_s", []), float)
            a2.vlines(exp, 1 - k - 0.3, 1 - k + 0.3, color="0.55", lw=1.2, label="beat" if k == 0 else None)
            a2.plot(hits, np.full(hits.size, 1 - k), "v", color=color, ms=7, label=f"{side} hit")
        a2.set_yticks([1, 0])
        a2.set_yticklabels(["left", "right"], fontsize=8)
        a2.set_ylim(-0.6, 1.6)
        span = min(float(sim.time[-1] - sim.time[0]), 8 * pattern.period / float(sim.metrics.get("speed", 1.0)))
        a2.set_xlim(sim.time[-1] - span, sim.time[-1])
        a2.set_title(f"drum hits: {drum['hits']} of {drum['expected_hits']} on the beat"
                     + (f" (last {span:.1f} s shown)" if span < sim.time[-1] - sim.time[0] - 1e-9 else ""),
                     fontsize=10)
        a2.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
    a2.set_xlabel("simulated time (s)", fontsize=8)
    a2.tick_params(labelsize=7)
    _save_figure(fig, path)
    return Path(path)


# ---------------------------------------------------------------------------------------------
# numbers
# ---------------------------------------------------------------------------------------------
def _finite(x) -> bool:
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def key_numbers(demonstration=None, learn_result=None, pattern=None, simulation=None, generated=None,
                timings=None) -> list[tuple[str, str, str, Any]]:
    """The report's table: (section, quantity, formatted value, raw value) rows."""
    rows: list[tuple[str, str, str, Any]] = []

    def add(section, what, text, value=None):
        rows.append((section, what, text, value))

    if generated:
        g = generated
        add("demonstration", "generated", f"drumming at {g.get('frequency_hz', float('nan')):.4f} Hz, both arms in "
            f"anti-phase, {g.get('frames', '?')} Kinect frames ({g.get('lost_frames', '?')} lost, "
            f"{g.get('lost_joint_samples', '?')} joint samples lost), seed {g.get('seed', '?')}", dict(g))
    if demonstration is not None:
        d = demonstration
        add("demonstration", "recording", str(d.source.get("path", "?")).split(os.sep)[-1] +
            f" ({d.source.get('format', '?')})", d.source.get("path"))
        add("demonstration", "duration used", f"{d.duration:.1f} s, {d.n_frames} frames at {d.sample_rate:.1f} Hz",
            d.duration)
        add("demonstration", "joints", f"{len(d.joint_names)}: " + ", ".join(d.joint_names), list(d.joint_names))
        filled = d.cleaning.get("filled_total")
        if filled is not None:
            add("demonstration", "cleaning", f"{filled} point samples filled, {d.cleaning.get('dropped', 0)} frames "
                f"trimmed, low-pass {d.cleaning.get('lowpass_hz')} Hz", filled)
    p = pattern if pattern is not None else (learn_result.pattern if learn_result is not None else None)
    if p is not None:
        add("pattern", "fundamental", f"{p.fundamental:.4f} rad/s = {p.frequency_hz:.4f} Hz (period {p.period:.3f} s)",
            p.fundamental)
        if generated and generated.get("frequency_hz"):
            f = float(generated["frequency_hz"])
            add("pattern", "frequency error", f"{100 * (p.frequency_hz - f) / f:+.3f} % (generated at {f:.4f} Hz)",
                (p.frequency_hz - f) / f)
        comps = sum(len(p.components(i)) for i in range(p.n_channels))
        add("pattern", "components", f"{comps} over {p.n_channels} joints, harmonics up to {p.max_harmonic}", comps)
    if learn_result is not None:
        r = learn_result
        if r.rounds:
            err = final_round(r.rounds).get("error")
            if _finite(err):
                add("learning", "waveform error", f"{float(err):.4f} (RMS over one cycle / std)", float(err))
            ce = final_round(r.rounds).get("channel_error")
            if ce and len(ce) == r.pattern.n_channels:
                order = np.argsort(ce)
                text = ", ".join(f"{r.pattern.channel_names[i]} {ce[i]:.3f}" for i in order)
                add("learning", "waveform error per joint", text,
                    dict(zip(r.pattern.channel_names, map(float, ce))))
            add("learning", "rounds", str(len(r.rounds)), len(r.rounds))
        sim_t = float(r.history.time[-1]) if np.size(r.history.time) else None
        if sim_t:
            add("learning", "simulated learning time", f"{sim_t:.0f} s", sim_t)
        add("learning", "computation", f"{r.wall_time:.2f} s" + (f" (x{sim_t / r.wall_time:.0f} faster than real time)"
                                                                  if sim_t and r.wall_time > 0 else ""), r.wall_time)
    if simulation is not None:
        m = simulation.metrics
        add("robot", "tracking error", f"worst joint RMS {m['rms_error_deg_worst']:.2f} deg, "
            f"worst max {m['max_error_deg_worst']:.2f} deg", m["rms_error_deg_worst"])
        add("robot", "torque saturation", f"{100 * m['saturation_share_any']:.1f} % of the time", m["saturation_share_any"])
        lim = m.get("limited_by", "?")
        if _finite(m.get("max_speed_factor")):
            add("robot", "fastest feasible speed", f"x{m['max_speed_factor']:.2f} ({lim} limit, "
                f"{m.get(lim + '_limiting_joint', '?')})", m["max_speed_factor"])
        else:  # a pattern that does not move reaches no limit
            add("robot", "fastest feasible speed", "no limit (the pattern does not move the joints)", None)
        drum = m.get("drum")
        if drum:
            add("drum", "hits", f"{drum['hits']} of {drum['expected_hits']} expected ({drum['missed']} missed, "
                f"{drum['extra']} extra) in {drum['cycles']:.1f} cycles", drum["hits"])
            if _finite(drum.get("timing_jitter_s")):
                add("drum", "timing jitter", f"{1000 * drum['timing_jitter_s']:.1f} ms (worst stick)",
                    drum["timing_jitter_s"])
        add("robot", "simulation speed", f"{m['duration_s']:.1f} s simulated in {m['wall_time_s']:.1f} s "
            f"(x{m['real_time_factor']:.1f} real time, 1 kHz)", m["real_time_factor"])
    if timings:
        add("run", "wall time", ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()), dict(timings))
    return rows


def observations(learn_result=None, pattern=None, simulation=None, generated=None) -> list[str]:
    """Plain sentences about what stands out in the numbers (good or bad)."""
    notes = []
    p = pattern if pattern is not None else (learn_result.pattern if learn_result is not None else None)
    if p is not None and generated and generated.get("frequency_hz"):
        f = float(generated["frequency_hz"])
        rel = abs(p.frequency_hz - f) / f
        notes.append(f"The learned fundamental is {100 * rel:.2f} % {'off' if rel > 0.01 else 'from'} the "
                     f"frequency the recording was generated with ({f:.3f} Hz).")
    if learn_result is not None and learn_result.rounds:
        r = final_round(learn_result.rounds)
        tol = learn_result.options.get("tolerance") if isinstance(learn_result.options, Mapping) else None
        err, ce = r.get("error"), r.get("channel_error")
        if _finite(err) and tol and float(err) > float(tol) and ce and len(ce) == p.n_channels:
            order = list(np.argsort(ce)[::-1])
            worst = [f"{p.channel_names[i]} ({ce[i]:.2f})" for i in order[:2]]
            best = [f"{p.channel_names[i]} ({ce[i]:.2f})" for i in order[-2:]]
            notes.append(f"The waveform error {float(err):.3f} is above the tolerance {float(tol):g}: worst "
                         f"{' and '.join(worst)}, best {' and '.join(best)}. Joints that move little carry "
                         "relatively more tracking and retargeting noise.")
        elif _finite(err) and tol:
            notes.append(f"The waveform error {float(err):.3f} is within the tolerance {float(tol):g}.")
    if simulation is not None:
        m = simulation.metrics
        rms = m.get("rms_error_deg", {})
        bad = sorted(((v, k) for k, v in rms.items() if v > 5.0), reverse=True)
        driven = set(m.get("pattern_joints") or rms)
        if bad:
            sat = m.get("saturation_share", {})
            notes.append("The robot does not follow the command on " + ", ".join(
                f"{k}{'' if k in driven else ', held still'} (RMS {v:.1f} deg, torque saturated "
                f"{100 * sat.get(k, 0.0):.0f} % of the time)" for v, k in bad[:3]) + ": see the tracking plot.")
        else:
            notes.append(f"The robot tracks the command within {m['rms_error_deg_worst']:.1f} deg RMS on every joint.")
        if m.get("beyond_max_speed"):
            notes.append(f"Speed x{m['speed']:g} is beyond what NAO's limits allow for this pattern "
                         f"(x{m['max_speed_factor']:.2f}).")
        drum = m.get("drum")
        if drum:
            if drum["missed"] or drum["extra"]:
                notes.append(f"The drum: {drum['missed']} expected hits missed and {drum['extra']} extra hits.")
            else:
                notes.append(f"Every one of the {drum['expected_hits']} expected drum hits landed, none extra.")
    return notes


# ---------------------------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------------------------
_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0; color: #222;
       background: #fafafa; }
main { max-width: 1120px; margin: 0 auto; padding: 1.5em 2em 3em; background: #fff; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 2em; }
p.lead { color: #555; margin-top: 0; }
table.numbers { border-collapse: collapse; font-size: 0.95em; }
table.numbers td, table.numbers th { padding: 0.3em 0.9em; border-bottom: 1px solid #eee; text-align: left;
                                     vertical-align: top; }
table.numbers td.section { color: #888; font-size: 0.85em; text-transform: uppercase; }
figure { margin: 1em 0; }
figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #555; font-size: 0.9em; margin-top: 0.3em; }
.flow { font-family: monospace; background: #f4f4f4; padding: 0.6em 1em; border-radius: 4px; }
ul.files li { font-family: monospace; }
ul.notes { color: #333; font-size: 0.95em; padding-left: 1.2em; }
.top { display: flex; gap: 2em; flex-wrap: wrap; align-items: flex-start; }
.top > div { flex: 1 1 420px; }
"""


def _img(path: Path, alt: str) -> str:
    mime = "image/gif" if path.suffix.lower() == ".gif" else "image/png"
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img src="data:{mime};base64,{data}" alt="{html.escape(alt)}">'


def _figure_html(path: Path, alt: str, caption: str) -> str:
    return f"<figure>{_img(path, alt)}<figcaption>{caption}</figcaption></figure>"


def _save_figure(fig, path) -> None:
    from ._files import save_figure

    save_figure(fig, path)


def _atomic_write(path: Path, text: str) -> None:
    from ._files import write_text

    write_text(path, text)


def write_report(directory, *, demonstration=None, learn_result=None, pattern=None, simulation=None,
                 simulation_dir: str | None = None, recording: str | None = None, generated: Mapping | None = None,
                 timings: Mapping | None = None, commands: Sequence[str] | None = None,
                 title: str = "pcpg report") -> Path:
    """Draw the pictures and write ``report.html`` (self-contained) into ``directory``.

    Parameters
    ----------
    directory : path
        Output directory (created); the PNGs are written beside the HTML.
    demonstration : pcpg.demonstration.Demonstration, optional
        What was learned from (joint angles in rad).
    learn_result : pcpg.LearnResult, optional
        Its rounds and history are drawn; its pattern is used when ``pattern`` is None.
    pattern : pcpg.Pattern, optional
    simulation : pcpg.sim.SimulationResult, optional
        Tracking, drum hits and the robot GIF (``robot.gif`` in ``simulation_dir`` or
        ``directory``, when present).
    simulation_dir : str, optional
        Sub-directory (relative to ``directory``) holding the saved simulation.
    recording : str, optional
        File name of the recording inside ``directory``, listed among the files.
    generated : mapping, optional
        Parameters of a generated recording (``frequency_hz``: the true frequency).
    timings : mapping, optional
        Wall time of the steps (s).
    commands : sequence of str, optional
        Command lines that reproduce the run step by step, shown in the report.
    title : str

    Returns
    -------
    Path of ``report.html``.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    if pattern is None and learn_result is not None:
        pattern = learn_result.pattern
    sections: list[str] = []
    figures = {}
    channel_error = None
    if learn_result is not None and learn_result.rounds:
        ce = final_round(learn_result.rounds).get("channel_error")
        if ce and len(ce) == pattern.n_channels:
            channel_error = dict(zip(pattern.channel_names, map(float, ce)))
    if demonstration is not None and pattern is not None:
        figures["demonstration"] = plot_demonstration(demonstration, pattern, d / "fig_demonstration.png",
                                                      channel_error=channel_error)
    if learn_result is not None:
        figures["learning"] = plot_learning(learn_result, d / "fig_learning.png")
    if demonstration is not None and pattern is not None and simulation is not None and simulation.pad is not None:
        figures["overview"] = plot_overview(demonstration, pattern, simulation, d / "fig_overview.png")
    if simulation is not None:
        figures["tracking"] = plot_tracking(simulation, d / "fig_tracking.png")
        if simulation.metrics.get("drum"):
            figures["drum"] = plot_drum(simulation, d / "fig_drum.png")
    sim_dir = d / simulation_dir if simulation_dir else d
    gif = sim_dir / "robot.gif"

    rows = key_numbers(demonstration, learn_result, pattern, simulation, generated, timings)
    table = ["<table class='numbers'>"]
    last = None
    for section, what, text, _ in rows:
        sec = html.escape(section) if section != last else ""
        last = section
        table.append(f"<tr><td class='section'>{sec}</td><th>{html.escape(what)}</th><td>{html.escape(text)}</td></tr>")
    table.append("</table>")

    if "overview" in figures:
        sections.append(_figure_html(figures["overview"], "overview of the run",
                                     "The run at a glance: the simulated robot at a drum hit, the most moving joint "
                                     "of the demonstration against the learned pattern, and the hits against the beat."))
    notes = observations(learn_result, pattern, simulation, generated)
    top = ["<div class='top'>", "<div>", "<h2 style='margin-top:0.5em'>Key numbers</h2>", "\n".join(table)]
    if notes:
        top.append("<ul class='notes'>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
    top.append("</div>")
    if gif.exists():
        top += ["<div>", "<h2 style='margin-top:0.5em'>NAO drumming (simulated)</h2>",
                _figure_html(gif, "animation of the simulated NAO",
                             "Front and side views of the simulated arms (blue: left, red: right; brown: "
                             "drumsticks, orange tip: touching the pad)."), "</div>"]
    top.append("</div>")
    sections.append("\n".join(top))

    if "demonstration" in figures:
        sections.append("<h2>Demonstration and learned pattern</h2>" + _figure_html(
            figures["demonstration"], "demonstration against the learned pattern",
            "Grey dots: the recording after cleaning and retargeting onto NAO's joints. Line: the learned "
            "pattern, played at its learned frequency from the phase that matches best. A constant lag "
            "would show a frequency error; a different shape, a missed harmonic."))
    if "learning" in figures:
        sections.append("<h2>Learning, round by round</h2>" + _figure_html(
            figures["learning"], "oscillator frequencies and error per round",
            "Top: every adaptive oscillator's frequency while it learns; dashed lines start a new round of "
            "repeated suggestion (oscillators merged, pruned, and new ones suggested at missing harmonics). "
            "Bottom: the waveform error of each round's frozen pattern over one cycle, the oscillators kept "
            "and the fundamental found."))
        if learn_result.rounds:
            from .cli import rounds_table

            sections.append("<pre>" + html.escape(rounds_table(learn_result.rounds)) + "</pre>")
    if "tracking" in figures:
        sections.append("<h2>The robot's tracking</h2>" + _figure_html(
            figures["tracking"], "commanded and simulated joint angles",
            "Dashed: what the pattern generator commands at 1 kHz. Coloured: the simulated NAO joint under "
            "the computed-torque servo (NAO's joint, velocity and torque limits enforced). Orange dots mark "
            "saturated torque."))
    if "drum" in figures:
        sections.append("<h2>Drum hits against the beat</h2>" + _figure_html(
            figures["drum"], "drum hits against the expected beat",
            "Grey ticks: when the commanded stick path passes the pad's top (the beat). Triangles: the "
            "contacts the physics simulation detected. Bottom: how early or late each hit came."))

    if commands:
        sections.append("<h2>Do it step by step</h2><p>The same run with the command line, from this "
                        "directory:</p><pre>" + html.escape("\n".join(commands)) + "</pre>")
    files = []
    for name in sorted(os.listdir(d)):
        if name.startswith(".") or name == "report.html":
            continue
        p = d / name
        if p.is_dir():
            inner = ", ".join(sorted(x for x in os.listdir(p) if not x.startswith(".")))
            files.append(f"<li><a href='{html.escape(name)}/'>{html.escape(name)}/</a> ({html.escape(inner)})</li>")
        else:
            files.append(f"<li><a href='{html.escape(name)}'>{html.escape(name)}</a> "
                         f"({p.stat().st_size / 1024:.0f} kB)</li>")
    flow = ("recording &rarr; Demonstration (cleaned, retargeted onto NAO) &rarr; learn (adaptive Hopf "
            "oscillators, repeated suggestion) &rarr; Pattern &rarr; PatternGenerator (limit cycle, 1 kHz) "
            "&rarr; NAO in DART &rarr; metrics and pictures")
    sections.append("<h2>Files</h2><p class='flow'>" + flow + "</p><ul class='files'>" + "\n".join(files) + "</ul>")
    from . import __version__

    body = "\n".join(sections)
    stamp = time.strftime("%Y-%m-%d %H:%M")
    lead = "Generated recording (not a real person): " if generated else ""
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1"><style>{_CSS}</style></head>
<body><main>
<h1>{html.escape(title)}</h1>
<p class="lead">{lead}pcpg {html.escape(__version__)}, {stamp}.</p>
{body}
</main></body></html>
"""
    summary = {section + ": " + what: value for section, what, _, value in rows}
    summary["notes"] = notes
    _atomic_write(d / "report.json", json.dumps(summary, indent=2, default=str))
    out = d / "report.html"
    _atomic_write(out, page)
    return out
