"""A self-contained HTML report of a run: demonstration, learning, playback on the robot.

:func:`write_report` draws the pictures with matplotlib's Agg canvas (no display, no pyplot),
writes them as PNG files beside ``report.html`` and embeds them (and the robot's GIF) in the
HTML as base64, so the HTML file alone can be mailed or archived. Every section is optional:
give what you have (a demonstration and a learning result, a simulation, or all of them).

Pictures (file names in the output directory):

``fig_overview.png``      the run at a glance (robot, one joint, drum hits)
``fig_demonstration.png``  each joint of the demonstration against the learned pattern
``fig_cycles.png``         each of the person's cycles, time-normalised, against the pattern's cycle
                           (the cycle-by-cycle fidelity of :func:`pcpg.metrics.cycle_fidelity`)
``fig_learning.png``       oscillator frequencies over simulated learning time, and the error,
                           oscillators and fundamental round by round
``fig_tracking.png``       the robot's commanded against its simulated joint angles
``fig_drum.png``           the drum hits of both sticks against the beat, and their timing error
``fig_retargeting.png``   the person's skeleton next to NAO's retargeted arms at a few instants,
                           and per joint the share of frames at a limit
``fig_period.png``         the recording's autocorrelation with the period estimate that starts
                           round 0 of repeated suggestion learning (and the learned period)
``report.json``            the key numbers of the report's table
``robot3d.html``           the simulated robot in 3D (:mod:`pcpg.sim.view3d`, with ``pip install "pcpg[view]"``),
                           a file of its own that the report embeds in an iframe

When learning fails, :func:`write_failure_report` writes a page of the same style that explains
the demonstration and why: the failure's reason at the top, every moving joint of the whole
demonstration with the part the loader kept (``fig_recording.png``), and the period estimate
(``fig_period.png``). Joints whose demonstration is constant (WristYaw, which a skeleton cannot
see and the retargeting holds at 0) are listed as held and not plotted, here and in
``fig_demonstration.png``.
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

from .cleaning import summary_lines, time_used
from .learned import kept_round
from .options import DEFAULT_BAND_HZ
from .retarget import retargeting_line

__all__ = ["write_report", "write_failure_report", "key_numbers", "observations", "held_joints", "period_estimate",
           "simulated_learning_time", "pad_placement", "retargeting_poses", "plot_retargeting", "demo_label",
           "plot_overview", "plot_demonstration", "plot_cycles", "plot_learning", "plot_tracking", "plot_drum",
           "plot_period", "plot_recording"]

_LEFT = "#1f77b4"
_RIGHT = "#d62728"
_DEMO = "0.15"


def _figure(width: float, height: float, dpi: int = 100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def demo_label(demo) -> str:
    """What the pictures call a demonstration: "generated demonstration" when it was generated
    (its source says so: the built-in drummer), else "human demonstration"."""
    source = getattr(demo, "source", None) or {}
    generated = bool(source.get("generated"))
    return "generated demonstration" if generated else "human demonstration"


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


def plot_demonstration(demo, pattern, path, periods: float = 6.0, max_window: float = 8.0, fidelity=None):
    """Each joint (deg) of the demonstration and of the learned pattern over a few periods in the
    middle of the recording; joints whose demonstration is constant (:func:`held_joints`) are left
    out.

    The pattern is played from the phase that best matches the window. The title of each joint
    gives the figures of ``fidelity`` (a :class:`pcpg.metrics.CycleFidelity` of the pattern
    against ``demo``): the RMS difference over every cycle of the person and the joint's cycle
    error, the same numbers as the report's table; without it, the RMS difference over the
    window shown. Returns the path.
    """
    held = set(held_joints(demo))
    names = [n for n in pattern.channel_names if n in demo.joint_names]
    names = [n for n in names if n not in held] or names  # a constant joint would be a flat line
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
        ax.plot(t, np.degrees(x[:, j]), "o", color=_DEMO, ms=2.5, alpha=0.55, label=f"{demo_label(demo)} (retargeted)")
        ax.plot(tt, np.degrees(q[:, c]), "-", color=_side_color(name), lw=1.6, label="learned pattern")
        if fidelity is not None and math.isfinite(float(fidelity.channel_rms[c])):
            title = (f"{name}   RMS difference {math.degrees(float(fidelity.channel_rms[c])):.2f} deg over "
                     f"{fidelity.cycles} cycles, cycle error {float(fidelity.channel_error[c]):.3f}")
        else:
            rms = float(np.degrees(np.sqrt(np.mean((qd[:, c] - x[:, j]) ** 2))))
            title = f"{name}   RMS difference {rms:.2f} deg (this window)"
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


def person_cycles(demo, fidelity, names, bins: int = 64) -> np.ndarray:
    """The person's cycles cut at ``fidelity.boundaries``, each time-normalised onto ``bins``
    phases (i + 0.5) / bins, for plotting: (cycles, bins, len(names)), joint angles in rad."""
    b = np.asarray(fidelity.boundaries, float)
    u = (np.arange(bins) + 0.5) / bins
    when = b[:-1, None] + u[None, :] * np.diff(b)[:, None]
    idx = [demo.joint_names.index(n) for n in names]
    return np.stack([np.interp(when, demo.time, demo.angles[:, i]) for i in idx], axis=2)


def plot_cycles(demo, pattern, fidelity, path):
    """The fidelity figure: for every moving joint, each of the person's cycles time-normalised
    (thin), their mean (black) and the pattern's cycle (colour), against the percentage of the
    cycle, as gait analysis draws strides. Titles: the joint's cycle error, amplitude ratio and
    phase lag (:class:`pcpg.metrics.CycleFidelity`). Returns the path."""
    held = set(held_joints(demo))
    names = [n for n in pattern.channel_names if n in demo.joint_names and n not in held] or \
        [n for n in pattern.channel_names if n in demo.joint_names]
    bins = fidelity.pattern_cycle.shape[0]
    cycles = person_cycles(demo, fidelity, names, bins)  # each cycle, for the thin lines
    u = (np.arange(bins) + 0.5) / bins
    fig = _figure(11, 1.9 * math.ceil(len(names) / 2) + 1.2)
    axes, pos, rows = _subplots(fig, names)
    for j, name in enumerate(names):
        c = pattern.channel_names.index(name)
        ax = axes[pos[name]]
        for k in range(cycles.shape[0]):
            ax.plot(100 * u, np.degrees(cycles[k, :, j]), "-", color="0.6", lw=0.6, alpha=0.6,
                    label="each of the person's cycles" if k == 0 else None)
        ax.plot(100 * u, np.degrees(fidelity.person_cycle[:, c]), "-", color=_DEMO, lw=1.8,
                label="the person's mean cycle")
        ax.plot(100 * u, np.degrees(fidelity.pattern_cycle[:, c]), "-", color=_side_color(name), lw=1.8,
                label="learned pattern")
        ratio, lag = float(fidelity.amplitude_ratio[c]), float(fidelity.phase_lag[c])
        title = f"{name}   cycle error {float(fidelity.channel_error[c]):.3f}"
        if math.isfinite(ratio):
            title += f", amplitude x{ratio:.2f}"
        if math.isfinite(lag):
            title += f", lag {math.degrees(lag):+.0f} deg"
        flags = [w for w, group in (("lost", fidelity.lost), ("overshoots", fidelity.overshoot),
                                    ("invented", fidelity.invented)) if c in group]
        ax.set_title(title + (f"  [{', '.join(flags)}]" if flags else ""), fontsize=9,
                     color="#c0392b" if flags else "black")
        ax.set_ylabel("angle (deg)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25)
    handles, labels = _bottom_labels_and_legend(axes, rows, "% of the cycle")
    fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(0.99, 0.965), fontsize=8, ncol=3, frameon=False)
    fig.suptitle(f"The person's {fidelity.cycles} cycles, each time-normalised, against the pattern's cycle "
                 f"(error {fidelity.error:.3f}; the person's own variation "
                 + (f"{fidelity.variation:.3f})" if math.isfinite(fidelity.variation) else "not defined)"),
                 fontsize=11, x=0.02, ha="left")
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
        a1.set_ylabel("the rounds' error (RMS / std)", fontsize=9)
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


def _bottom_labels_and_legend(axes, rows: int, xlabel: str):
    """Labels the time axis of the lowest visible panel of each column; returns the legend
    entries of all panels, each label once."""
    for (r, c_), ax in np.ndenumerate(axes):
        if ax.get_visible() and (r == rows - 1 or not axes[min(r + 1, rows - 1), c_].get_visible()):
            ax.set_xlabel(xlabel, fontsize=8)
            ax.tick_params(labelbottom=True)
    handles, labels = [], []
    for ax in axes.flat:
        for hd, lb in zip(*ax.get_legend_handles_labels()):
            if lb not in labels:
                handles.append(hd)
                labels.append(lb)
    return handles, labels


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
    handles, labels = _bottom_labels_and_legend(axes, rows, "simulated time (s)")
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
    a1.plot(t, np.degrees(x), "o", color=_DEMO, ms=3, alpha=0.6, label=demo_label(demo))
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


def pad_placement(sim) -> str:
    """How the drum pad of a simulation was placed (:func:`pcpg.sim.place_pad`), in one sentence."""
    pad = sim.pad
    c, size = (float(v) for v in pad.center), [float(v) for v in pad.size]
    cx, cy, _ = c
    return (f"The pad was placed from the pattern's own stick-tip path, not measured: its top "
            f"{100 * float(pad.strike_depth):.0f} cm above the higher of the sticks' lowest points (so that each stick "
            f"strikes that deep into its commanded path), centred between those points ({100 * cx:.1f} cm in front of "
            f"NAO's torso origin, {100 * cy:+.1f} cm to its left, the top {100 * pad.top:+.1f} cm above it; the "
            f"origin is 10 cm below the shoulders), {100 * size[0]:.0f} x {100 * size[1]:.0f} cm"
            + (f", turned {math.degrees(float(pad.roll)):.1f}\u00b0 so that both sticks reach it alike"
               if abs(float(pad.roll)) > 1e-6 else "") + ".")


def simulated_learning_time(result) -> float | None:
    """Simulated seconds of learning, the one number the command line and the report give: the
    rounds' lengths added (repeated suggestion; the progress bar's "in all"), else the pool's
    ``learn_time``, else the last record of the history; None for an offline fit."""
    rounds = [r for r in (result.rounds or []) if isinstance(r, Mapping)]
    if rounds and all(_finite(r.get("simulated_time")) for r in rounds):
        return float(sum(float(r["simulated_time"]) for r in rounds))
    options = result.options if isinstance(result.options, Mapping) else {}
    if _finite(options.get("learn_time")):
        return float(options["learn_time"])
    t = np.asarray(getattr(result.history, "time", ()), float)
    return float(t[-1]) if t.size and np.isfinite(t[-1]) and t[-1] > 0 else None


_ARM_CHAIN = ("Shoulder", "Elbow", "Wrist", "Hand")


def retargeting_poses(demo, recording=None, times=None, count: int = 4):
    """The person's skeleton and NAO's arms at ``count`` instants of a demonstration (``times``, s
    of the demonstration; default spread over its middle), for the retargeting check.

    The person's points are read again from the recording (``recording``, default the source's
    path), taken in the torso frame the retargeting used (x forward, y left, z up, origin between
    the shoulders), scaled to NAO's shoulder width and mirrored when the robot mirrors the person;
    NAO's are :func:`pcpg.retarget.arm_forward_kinematics` of the demonstration's angles at NAO's
    segment lengths. Returns ``(times, human, robot)`` (lists of ``{point: (3,) array}``), or None
    when the demonstration was not retargeted from points (an angle table) or the recording is gone.
    """
    from . import nao
    from .loaders import load_points
    from .retarget import _swap_sides, arm_forward_kinematics, torso_frames

    src = demo.source or {}
    fmt = src.get("format")
    path = recording or src.get("path")
    if fmt in (None, "angles") or not path or not os.path.isfile(str(path)):
        return None
    try:
        rec = load_points(path, fmt, frame_rate=src.get("frame_rate") if fmt == "msr3d" else None,
                          units=src.get("units"), up_axis=src.get("up_axis"))
    except Exception:  # noqa: BLE001 - the check is left out, the rest of the report stands
        return None
    seg = (demo.cleaning or {}).get("segment") or (0.0, 0.0)
    if times is None:
        mid, span = 0.5 * demo.duration, min(demo.duration, 2.0)
        times = mid - 0.5 * span + span * (np.arange(count) + 0.5) / count
    width = 2 * nao.SHOULDER_OFFSET[1]
    human, robot = [], []
    for t in times:
        f = int(np.argmin(np.abs(rec.time - (float(seg[0]) + float(t)))))
        pts = {k: np.asarray(v[f], float)[None, :] for k, v in rec.points.items()}
        if src.get("sides_swapped"):
            pts = _swap_sides(pts)
        try:
            R, _ = torso_frames(pts, src.get("up_axis"))
        except ValueError:
            return None
        top = 0.5 * (pts["LShoulder"] + pts["RShoulder"])
        scale = width / max(float(np.linalg.norm(pts["LShoulder"] - pts["RShoulder"])), 1e-12)
        local = {k: scale * ((v - top) @ R[0])[0] for k, v in pts.items()}
        if src.get("mirror"):
            local = _swap_sides({k: v * np.array([1.0, -1.0, 1.0]) for k, v in local.items()})
        human.append(local)
        k = int(np.argmin(np.abs(demo.time - float(t))))
        arms = {}
        for side, y in (("L", width / 2), ("R", -width / 2)):
            names = [f"{side}ShoulderPitch", f"{side}ShoulderRoll", f"{side}ElbowYaw", f"{side}ElbowRoll"]
            if all(n in demo.joint_names for n in names):
                a = np.array([[demo.angles[k, demo.joint_names.index(n)] for n in names]])
                fk = arm_forward_kinematics(a, side, shoulder=(0.0, y, 0.0), upper_length=nao.UPPER_ARM_LENGTH,
                                            fore_length=nao.LOWER_ARM_LENGTH, hand_length=nao.HAND_OFFSET_X)
                arms.update({side + p: fk[p][0] for p in _ARM_CHAIN})
        robot.append(arms)
    return list(map(float, times)), human, robot


def plot_retargeting(demo, path, recording=None, times=None, count: int = 4):
    """The retargeting check: at ``count`` instants, the person's skeleton (top row) next to NAO's
    arms in the retargeted pose (bottom row), seen from the front (the robot's left on the right of
    each panel, as when facing it); beside them, per joint, the share of frames the retargeting held
    at a NAO limit and how far past it the person went. None (nothing drawn) without the skeleton
    (see :func:`retargeting_poses`); else the path."""
    poses = retargeting_poses(demo, recording, times, count)
    if poses is None:
        return None
    times, human, robot = poses
    n = len(times)
    fig = _figure(13, 5.6)
    gs = fig.add_gridspec(2, n + 2, width_ratios=[1.0] * n + [0.15, 1.5], hspace=0.28, wspace=0.08)
    extent = [abs(float(v)) for pose in human + robot for p in pose.values() for v in p[1:]]
    lim = 1.1 * max(extent + [0.15])
    label = demo_label(demo).replace(" demonstration", "")
    for col in range(n):
        for row, (pts, who) in enumerate(((human[col], f"{label} (scaled)"), (robot[col], "NAO"))):
            ax = fig.add_subplot(gs[row, col])
            for side, color in (("L", _LEFT), ("R", _RIGHT)):
                chain = [pts[side + p] for p in _ARM_CHAIN if side + p in pts]
                if len(chain) >= 2:
                    c = np.array(chain)
                    ax.plot(c[:, 1], c[:, 2], "-o", color=color, lw=2.5, ms=3)
            if "LShoulder" in pts and "RShoulder" in pts:
                ax.plot([pts["LShoulder"][1], pts["RShoulder"][1]], [pts["LShoulder"][2], pts["RShoulder"][2]],
                        "-", color="0.4", lw=2)
            low = pts.get("Hips", pts.get("Spine"))
            if low is not None:
                ax.plot([0.0, low[1]], [0.0, low[2]], "-", color="0.4", lw=2)
            if "Head" in pts:
                ax.plot([pts["Head"][1]], [pts["Head"][2]], "o", color="0.4", ms=8)
            if who == "NAO":
                ax.plot([0.0, 0.0], [0.0, -0.1], "-", color="0.4", lw=2)  # torso, to NAO's origin
                ax.plot([0.0], [0.09], "o", color="0.4", ms=8)
            ax.set_xlim(-lim, lim)  # y to the right: facing the robot, its left on the right of the panel
            ax.set_ylim(-lim, 0.8 * lim)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(f"t = {times[col]:.2f} s", fontsize=9)
            if col == 0:
                ax.set_ylabel(who, fontsize=9)
    ab = fig.add_subplot(gs[:, n + 1])
    share = (demo.cleaning or {}).get("at_limit") or {}
    excess = (demo.cleaning or {}).get("max_excess_deg") or {}
    names = [j for j in demo.joint_names if j in share]
    y = np.arange(len(names))[::-1]
    values = [100 * float(share[j]) for j in names]
    ab.barh(y, values, color=[_side_color(j) for j in names], alpha=0.8)
    for yy, v, j in zip(y, values, names):
        if v > 0:
            ab.text(v + 1, yy, f"{v:.0f} %, up to {float(excess.get(j, 0.0)):.0f}\u00b0 past", va="center",
                    fontsize=7)
    if not any(values):
        ab.text(50, len(names) / 2, "no joint at a limit", ha="center", va="center", fontsize=9, color="0.3")
    ab.set_yticks(y)
    ab.set_yticklabels(names, fontsize=7)
    ab.set_xlim(0, max(100.0, max(values or [0.0]) * 1.4))
    ab.set_xlabel("frames at a NAO limit (%)", fontsize=8)
    ab.tick_params(axis="x", labelsize=7)
    ab.set_title("held at a limit by the retargeting", fontsize=9)
    ab.grid(axis="x", alpha=0.25)
    fig.suptitle(f"Retargeting check: the {demo_label(demo)} and NAO's arms at {n} instants (front view, "
                 "facing the person and the robot; blue: left arm, red: right arm)", fontsize=11, x=0.02, ha="left")
    fig.subplots_adjust(left=0.04, right=0.98, top=0.86, bottom=0.09)
    _save_figure(fig, path)
    return Path(path)


def held_joints(demo, tol: float = 1e-6) -> list[str]:
    """Joints whose demonstration is constant (standard deviation at most ``tol`` rad): WristYaw,
    which the retargeting holds at 0 (not observable from skeleton points), or a joint that did
    not move. The report lists them instead of drawing flat lines."""
    a = np.asarray(demo.angles, float)
    if a.ndim != 2 or a.shape[0] == 0:
        return []
    return [n for n, sd in zip(demo.joint_names, a.std(axis=0)) if not sd > tol]


def period_estimate(demo, band=DEFAULT_BAND_HZ, names: Sequence[str] | None = None):
    """:func:`pcpg.metrics.estimate_period` of the demonstration's joints ``names`` (default all),
    or None when the samples cannot be examined (the reason is then in the learner's error)."""
    from .errors import LearningError
    from .metrics import estimate_period

    names = list(demo.joint_names) if names is None else [n for n in names if n in demo.joint_names]
    if not names or demo.n_frames < 2:
        return None
    idx = [demo.joint_names.index(n) for n in names]
    try:
        return estimate_period(demo.time, np.asarray(demo.angles, float)[:, idx], band)
    except LearningError:
        return None


def _band(options) -> tuple[float, float]:
    band = options.get("band") if isinstance(options, Mapping) else None
    try:
        lo, hi = (float(b) for b in band)
        return lo, hi
    except (TypeError, ValueError):
        return DEFAULT_BAND_HZ


def plot_period(estimate, path, names: Sequence[str] = (), *, band=DEFAULT_BAND_HZ, learned_period: float | None = None,
                held: Sequence[str] = (), reason: str = ""):
    """The demonstration's autocorrelation against lag (s), as :func:`pcpg.metrics.estimate_period`
    combines it, with the period estimate (where round 0 of repeated suggestion learning starts),
    its multiples, the learned period (``learned_period``, when given), the lags outside ``band``
    (Hz) and the two-periods limit (lag = duration / 2: a longer period does not repeat twice in
    the recording). Beside it, when a period was found, how much each joint of ``names`` (the
    estimate's channels) carries the rhythm; ``held`` joints are left out. Returns the path."""
    e = estimate
    lags = np.asarray(e.lags, float) if e is not None else np.empty(0)
    acf = np.asarray(e.acf, float) if e is not None else np.empty(0)
    shown = [i for i, n in enumerate(names) if n not in set(held)]
    side = e is not None and e.found and bool(shown) and len(e.channel_weight) == len(names)
    fig = _figure(11, 5.0)
    if side:
        gs = fig.add_gridspec(1, 2, width_ratios=(2.7, 1.0), wspace=0.42)
        ax, aw = fig.add_subplot(gs[0]), fig.add_subplot(gs[1])
    else:
        ax, aw = fig.add_subplot(1, 1, 1), None
    lo_hz, hi_hz = (float(b) for b in band)
    if acf.size > 1:
        top = float(lags[-1])
        ax.axvspan(0.0, min(1.0 / hi_hz, top), color="0.9", lw=0, label=f"outside the band {lo_hz:g}-{hi_hz:g} Hz")
        if 1.0 / lo_hz < top:
            ax.axvspan(1.0 / lo_hz, top, color="0.9", lw=0)
        half = 0.5 * e.duration
        if half < top:
            ax.axvspan(half, top, color="#f6d5cf", alpha=0.6, lw=0)
        ax.axvline(half, color="#c0392b", ls="--", lw=1.2,
                   label=f"two-periods limit (duration / 2 = {half:.2f} s"
                         + ("; beyond the lags examined" if half >= top else "") + "): beyond it, fewer than two periods")
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.plot(lags, acf, color=_DEMO, lw=1.6, label="autocorrelation of the demonstration")
        if e.found:
            p = float(e.period)
            for k in range(2, int(top / p) + 1):
                ax.axvline(k * p, color="#ff7f0e", lw=0.8, ls=":", alpha=0.9)
            ax.axvline(p, color="#ff7f0e", lw=2.0, label=f"period estimate {p:.3f} s ({1 / p:.3f} Hz), "
                                                           f"strength {e.strength:.2f}")
            ax.plot([p], [e.strength], "o", color="#ff7f0e", ms=6, zorder=5)
        if learned_period:
            ax.axvline(float(learned_period), color="#2ca02c", lw=1.5, ls="-.",
                       label=f"learned period {float(learned_period):.3f} s ({1 / float(learned_period):.3f} Hz)")
        ax.set_xlim(0.0, top)
        ax.set_ylim(min(-1.05, float(np.min(acf)) - 0.05), max(1.1, float(np.max(acf)) + 0.05))
        ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=2, frameon=False)
    else:
        why = (e.reason if e is not None and e.reason else reason) or "the demonstration cannot be examined"
        ax.text(0.5, 0.5, "no autocorrelation to show:\n" + why, ha="center", va="center", fontsize=10,
                transform=ax.transAxes, wrap=True)
        ax.set_xticks([])
        ax.set_yticks([])
    ax.set_xlabel("lag (s)", fontsize=9)
    ax.set_ylabel("autocorrelation", fontsize=9)
    ax.tick_params(labelsize=8)
    ax.grid(alpha=0.25)
    if aw is not None:
        w = np.asarray(e.channel_weight, float)[shown]
        rp = np.asarray(e.channel_periodicity, float)[shown]
        labels = [names[i] for i in shown]
        y = np.arange(len(shown))[::-1]
        aw.barh(y, w, color=[_side_color(n) for n in labels], alpha=0.8)
        for yy, ww, r in zip(y, w, rp):
            aw.text(min(ww, 1.0) + 0.02, yy, f"r = {r:.2f}", va="center", fontsize=7)
        aw.set_yticks(y)
        aw.set_yticklabels(labels, fontsize=7)
        aw.set_xlim(0.0, 1.35)
        aw.set_xlabel("weight (r: own autocorrelation at the period)", fontsize=8)
        aw.tick_params(axis="x", labelsize=7)
        aw.set_title("how much each joint carries the rhythm", fontsize=9)
        aw.grid(axis="x", alpha=0.25)
    if e is not None and e.found:
        title = (f"Period of the demonstration from its autocorrelation: {e.period:.3f} s, {e.cycles:.1f} periods "
                 f"in {e.duration:.1f} s, {100 * e.share:.0f} % of the motion repeats")
    else:
        title = "No period found in the demonstration" + (f" ({e.duration:.1f} s)" if e is not None and e.duration else "")
    fig.suptitle(title, fontsize=11, x=0.02, ha="left")
    fig.subplots_adjust(left=0.07, right=0.97, top=0.86, bottom=0.25)
    _save_figure(fig, path)
    return Path(path)


def _recording_axis(demo) -> tuple[float, float, float, str]:
    """(offset of the demonstration's time in the recording, trimmed seconds at the start, at the
    end, the rhythm detection's reason) from ``demo.cleaning``."""
    c = demo.cleaning or {}
    seg = c.get("segment") or (0.0, 0.0)
    rhythm = c.get("rhythm") or {}
    start = float(seg[0]) if _finite(seg[0]) else 0.0
    trim0 = float(rhythm.get("trimmed_start_s") or 0.0)
    trim1 = float(rhythm.get("trimmed_end_s") or 0.0)
    return start, trim0, trim1, str(rhythm.get("reason") or "")


def plot_recording(demo, path, held: Sequence[str] | None = None, estimate=None):
    """Every moving joint (deg) of the whole demonstration against the recording's time, with the
    parts the loader trimmed (rest, raising and lowering the arms) shaded; ``held`` joints
    (default :func:`held_joints`) are left out. Returns the path."""
    held = held_joints(demo) if held is None else list(held)
    names = [n for n in demo.joint_names if n not in held] or list(demo.joint_names)
    start, trim0, trim1, _ = _recording_axis(demo)
    t = np.asarray(demo.time, float) + start
    clipped = (demo.cleaning or {}).get("clipped") or {}
    weight = {}
    if estimate is not None and estimate.found and len(estimate.channel_weight) == len(demo.joint_names):
        weight = dict(zip(demo.joint_names, estimate.channel_weight))
    fig = _figure(11, 1.6 * _grid(names)[0] + 1.4)
    axes, pos, rows = _subplots(fig, names)
    for name in names:
        ax = axes[pos[name]]
        x = np.degrees(np.asarray(demo[name], float))
        if trim0 > 0:
            ax.axvspan(start - trim0, start, color="0.88", lw=0, label="trimmed by the loader")
        if trim1 > 0:
            ax.axvspan(t[-1], t[-1] + trim1, color="0.88", lw=0, label="trimmed by the loader" if trim0 <= 0 else None)
        ax.plot(t, x, "-", color=_side_color(name), lw=1.2, label=f"{demo_label(demo)}, kept: cleaned, retargeted")
        title = f"{name}   range {float(np.ptp(x)):.1f} deg"
        if clipped.get(name):
            title += f", {int(clipped[name])} samples clipped to NAO's limits"
        if name in weight:
            title += f", carries the rhythm {weight[name]:.2f}"
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("angle (deg)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25)
        ax.set_xlim(start - trim0, t[-1] + trim1)
    handles, labels = _bottom_labels_and_legend(axes, rows, "time in the recording (s)")
    height = fig.get_figheight()  # inches: the title and the legend above the panels take 0.65
    fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(0.99, 1.0 - 0.32 / height), fontsize=8, ncol=2,
               frameon=False)
    what = f"{demo.duration:.1f} s kept, {demo.n_frames} frames at {demo.sample_rate:.1f} Hz"
    if trim0 > 0 or trim1 > 0:
        what += f"; {trim0:.1f} s trimmed at the start, {trim1:.1f} s at the end"
    fig.suptitle(f"The demonstration on NAO's joints ({what})", fontsize=11, x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 1.0 - 0.65 / height))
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


def _time_text(cleaning) -> str:
    u = time_used(cleaning)
    parts = [f"{u['recorded_s']:.1f} s recorded" if u["recorded_s"] is not None else "recorded length unknown"]
    parts.append(f"{u['paused_s']:.1f} s dropped at a pause of the timestamps")
    parts.append(f"{u['gaps_s']:.1f} s cut at tracking gaps")
    parts.append(f"{u['trimmed_start_s']:.1f} s + {u['trimmed_end_s']:.1f} s trimmed at the start and end")
    return ", ".join(parts)


def key_numbers(demonstration=None, learn_result=None, pattern=None, simulation=None, generated=None,
                timings=None, estimate=None, fidelity=None) -> list[tuple[str, str, str, Any]]:
    """The report's table: (section, quantity, formatted value, raw value) rows; ``estimate``: a
    :class:`pcpg.metrics.PeriodEstimate` of the demonstration's joints (a failure report's);
    ``fidelity``: the :class:`pcpg.metrics.CycleFidelity` of the pattern against the
    demonstration (:func:`pcpg.fidelity.judge`), the report's headline."""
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
        loaded = bool((d.cleaning or {}).get("segment"))  # a loader's record, not a hand-made Demonstration
        cleaned = summary_lines(d.cleaning, d.joint_names) if loaded else None  # the lines pcpg learn prints
        used = cleaned[0].split(": ", 1)[1] if loaded else f"{d.duration:.1f} s"
        add("demonstration", "duration used", used + f"; {d.n_frames} frames at {d.sample_rate:.1f} Hz", d.duration)
        if loaded:
            add("demonstration", "time recorded and cut", _time_text(d.cleaning), time_used(d.cleaning))
        add("demonstration", "joints", f"{len(d.joint_names)}: " + ", ".join(d.joint_names), list(d.joint_names))
        if loaded:
            lp = d.cleaning.get("lowpass_hz")
            add("demonstration", "gaps filled", cleaned[1].split(": ", 1)[1], d.cleaning.get("filled_total", 0))
            add("demonstration", "low-pass", f"{float(lp):g} Hz, zero-phase" if _finite(lp) else "none", lp)
        seg = d.cleaning.get("segment")
        if seg and len(seg) == 2 and _finite(seg[0]) and _finite(seg[1]):
            _, trim0, trim1, why = _recording_axis(d)
            cut = (f"{trim0:.2f} s trimmed at the start, {trim1:.2f} s at the end" if trim0 > 0 or trim1 > 0
                   else "nothing trimmed" + (f": {why}" if why else ""))
            add("demonstration", "kept segment", f"{float(seg[0]):.2f} to {float(seg[1]):.2f} s of the recording "
                f"({cut})", [float(seg[0]), float(seg[1])])
        clipped = d.cleaning.get("clipped")
        if isinstance(clipped, Mapping):
            excess = d.cleaning.get("max_excess_deg") or {}
            hit = {k: int(v) for k, v in clipped.items() if v}
            add("demonstration", "clipped to NAO's limits", ", ".join(
                f"{k} {v} samples (up to {float(excess.get(k, float('nan'))):.1f} deg beyond)" for k, v in hit.items())
                or "no sample", hit)
        line = retargeting_line(d.cleaning, d.joint_names)
        if line:
            add("demonstration", "retargeting", line.split(": ", 1)[1],
                {"error": d.cleaning.get("retarget_error"), "at_limit": d.cleaning.get("at_limit")})
        held = held_joints(d)
        if held:
            note = d.source.get("wrist_yaw") if any(n.endswith("WristYaw") for n in held) else None
            add("demonstration", "held joints", ", ".join(held) + ": constant in the demonstration, not plotted"
                + (f"; WristYaw: {note}" if note else ""), held)
    if estimate is not None:
        e = estimate
        if e.found:
            add("period estimate", "period", f"{e.period:.3f} s ({1 / e.period:.3f} Hz), {e.cycles:.2f} periods in "
                f"{e.duration:.1f} s", float(e.period))
            add("period estimate", "strength", f"{e.strength:.2f} (autocorrelation at the period; 1: repeats exactly)",
                float(e.strength))
            add("period estimate", "share that repeats", f"{100 * e.share:.0f} % of the motion", float(e.share))
            if demonstration is not None and len(e.channel_weight) == len(demonstration.joint_names):
                carriers = e.carriers(demonstration.joint_names)
                add("period estimate", "carried by", ", ".join(carriers) or "no joint", carriers)
            if demonstration is not None:
                from .learning import hand_repetition, hand_repetition_text

                hands = hand_repetition(demonstration.cleaning, float(e.period))
                if hands is not None:
                    add("period estimate", "hands repeat", hand_repetition_text(hands), hands["repeat"])
        else:
            add("period estimate", "period", "none found: " + (e.reason or "?"), None)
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
        est = (p.provenance or {}).get("estimate")
        if isinstance(est, Mapping) and _finite(est.get("period")) and float(est["period"]) > 0:
            P = float(est["period"])
            add("learning", "first period estimate", f"{P:.3f} s ({1 / P:.3f} Hz) from the recording's "
                f"autocorrelation, strength {float(est.get('strength', float('nan'))):.2f}, "
                f"{100 * float(est.get('share', float('nan'))):.0f} % of the motion, "
                f"{float(est.get('cycles', float('nan'))):.1f} periods: round 0 starts there", P)
    if fidelity is not None and p is not None:
        _fidelity_rows(add, fidelity, p, demonstration)
    if learn_result is not None:
        r = learn_result
        if r.rounds:
            add("learning", "rounds", f"{len(r.rounds)} (the pattern of round {kept_round(r.rounds).get('round')}; "
                "the rounds' own error is in the table of rounds)", len(r.rounds))
        hands = (r.options or {}).get("hand_repeat")
        if isinstance(hands, Mapping):
            from .learning import hand_repetition_text

            add("learning", "hands repeat", hand_repetition_text(hands), hands.get("repeat"))
        sim_t = simulated_learning_time(r)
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


def _fidelity_rows(add, fid, p, demonstration) -> None:
    """The key numbers of the cycle-by-cycle fidelity (the same figures pcpg learn prints)."""
    from . import fidelity as _fidelity

    names = list(p.channel_names)
    held = set(held_joints(demonstration)) if demonstration is not None else set()
    add("fidelity", "cycle by cycle", _fidelity.headline(fid), float(fid.error))
    summary = _fidelity.summary(fid, names)
    add("fidelity", "faithful", "yes" if fid.faithful else "no: " + "; ".join(
        _fidelity.warnings(fid, names, demonstration.cleaning if demonstration is not None else None)
        or ["see the joints below"]), bool(fid.faithful))
    moving = [i for i in range(len(names)) if names[i] not in held and math.isfinite(float(fid.channel_error[i]))]
    order = sorted(moving, key=lambda i: float(fid.channel_error[i]))
    add("fidelity", "error per joint", ", ".join(
        f"{names[i]} {float(fid.channel_error[i]):.3f} ({math.degrees(float(fid.channel_rms[i])):.1f} deg RMS)"
        for i in order) or "no joint moves", {n: summary["joints"][n] for n in names})
    carriers = list(fid.carriers)
    if carriers:
        add("fidelity", "amplitude of the joints that carry the rhythm", ", ".join(
            f"{names[i]} x{float(fid.amplitude_ratio[i]):.2f}" for i in carriers)
            + " of the person's (0.75-1.33 keeps it)", {names[i]: float(fid.amplitude_ratio[i]) for i in carriers})
        lags = [i for i in carriers if math.isfinite(float(fid.phase_lag[i]))]
        add("fidelity", "phase lag", ", ".join(f"{names[i]} {math.degrees(float(fid.phase_lag[i])):+.0f} deg"
                                               for i in lags) + " (> 0: the pattern is late)",
            {names[i]: float(fid.phase_lag[i]) for i in lags})
    rel = 100 * (p.period - fid.period) / fid.period if fid.period > 0 else float("nan")
    add("fidelity", "tempo", f"the person's mean period {fid.period:.3f} s, the pattern's {p.period:.3f} s "
        f"({rel:+.1f} %); drift {fid.drift:.2f} rad from a steady beat", float(fid.period))


def observations(learn_result=None, pattern=None, simulation=None, generated=None, held: Sequence[str] = (),
                 fidelity=None, cleaning=None) -> list[str]:
    """Plain sentences about what stands out in the numbers (good or bad); ``held``: joints whose
    demonstration is constant (their error of 0 says nothing)."""
    notes = []
    p = pattern if pattern is not None else (learn_result.pattern if learn_result is not None else None)
    if p is not None and generated and generated.get("frequency_hz"):
        f = float(generated["frequency_hz"])
        rel = abs(p.frequency_hz - f) / f
        notes.append(f"The learned fundamental is {100 * rel:.2f} % {'off' if rel > 0.01 else 'from'} the "
                     f"frequency the recording was generated with ({f:.3f} Hz).")
    if fidelity is not None and p is not None:
        from . import fidelity as _fidelity

        problems = _fidelity.warnings(fidelity, p.channel_names, cleaning)
        if problems:
            notes += [f"Warning: {line[0].upper() + line[1:]}." for line in problems]
        else:
            notes.append(f"The robot moves as the person did, cycle by cycle: {_fidelity.headline(fidelity)}; "
                         "every joint that carries the rhythm keeps 0.75-1.33 of the person's amplitude.")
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
            lim = m.get("limited_by", "?")
            notes.append(f"Speed x{m['speed']:g} is beyond NAO's {lim} limit for this pattern (feasible up to "
                         f"x{m['max_speed_factor']:.2f}, {m.get(lim + '_limiting_joint', '?')}).")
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
.failure { border-left: 6px solid #c0392b; background: #fdecea; padding: 0.8em 1.2em; margin: 1em 0 1.5em;
           font-size: 1.1em; }
.failure .why { font-family: monospace; font-size: 0.95em; margin-top: 0.4em; white-space: pre-wrap; }
"""


def _img(path: Path, alt: str) -> str:
    mime = "image/gif" if path.suffix.lower() == ".gif" else "image/png"
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img src="data:{mime};base64,{data}" alt="{html.escape(alt)}">'


def _figure_html(path: Path, alt: str, caption: str) -> str:
    return f"<figure>{_img(path, alt)}<figcaption>{caption}</figcaption></figure>"


def _table_html(rows) -> str:
    table = ["<table class='numbers'>"]
    last = None
    for section, what, text, _ in rows:
        sec = html.escape(section) if section != last else ""
        last = section
        table.append(f"<tr><td class='section'>{sec}</td><th>{html.escape(what)}</th><td>{html.escape(text)}</td></tr>")
    table.append("</table>")
    return "\n".join(table)


def _files_html(d: Path) -> str:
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
    return "<h2>Files</h2><p class='flow'>" + flow + "</p><ul class='files'>" + "\n".join(files) + "</ul>"


def _page(title: str, lead: str, body: str) -> str:
    from ._version import __version__

    stamp = time.strftime("%Y-%m-%d %H:%M")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1"><style>{_CSS}</style></head>
<body><main>
<h1>{html.escape(title)}</h1>
<p class="lead">{lead}pcpg {html.escape(__version__)}, {stamp}.</p>
{body}
</main></body></html>
"""


def _period_caption(estimate) -> str:
    found = estimate is not None and estimate.found
    weights = ("weighted by how much it moves times the square of how well it repeats, so the joints that carry "
               "the rhythm decide it" if found else
               "weighted by how much it moves (no joint repeats itself, so none carries more weight)")
    return (f"The autocorrelation of the demonstration against the lag: every moving joint's own, {weights}. "
            "The period estimate is its first high peak within the band (grey: outside it); a longer period would "
            "repeat fewer than two times in the recording (beyond the red dashed two-periods limit, lag = duration "
            "/ 2)." + (" Right: how much each joint carries the rhythm (r: its own autocorrelation at the period)."
                       if found else ""))


def _save_figure(fig, path) -> None:
    from ._files import save_figure

    save_figure(fig, path)


def _atomic_write(path: Path, text: str) -> None:
    from ._files import write_text

    write_text(path, text)


def robot3d_section(directory, simulation, name: str = "robot3d.html") -> str:
    """Write the 3D view of ``simulation`` (:func:`pcpg.sim.view3d.write_view`) as ``name`` into
    ``directory`` and return the report's section that embeds it; without meshcat's viewer, the
    section says how to install it."""
    from .errors import SimulationError
    from .sim import view3d

    head = "<h2>The simulated robot in 3D</h2>"
    if not view3d.view_available():
        return (head + "<p>The 3D view needs meshcat's three.js viewer: <code>pip install \"pcpg[view]\"</code> "
                "(then run again).</p>")
    try:
        view3d.write_view(simulation, Path(directory) / name)
    except SimulationError as exc:
        return head + f"<p>The 3D view could not be written: {html.escape(str(exc))}</p>"
    src = html.escape(name)
    return (head + f"<figure><iframe src='{src}' title='3D view of the simulated NAO' loading='lazy' "
            "style='width: 100%; height: 520px; border: 1px solid #eee'></iframe>"
            f"<figcaption>The simulation's own shapes (the boxes, cylinders and spheres of the DART model"
            + (", the drumsticks and the pad" if simulation.pad is not None else "")
            + f") posed by its simulated joint angles at {view3d.VIEW_FPS:g} frames/s: drag to turn, scroll "
            f"to zoom, play, pause or scrub the time in the bar at its bottom. No network is needed; the view is "
            f"<a href='{src}'>{src}</a> beside this page (open it on its own for a full window).</figcaption></figure>")


def _self_collision_sections(pattern_sweep: Mapping | None, simulation) -> list[str]:
    """The self-collision section(s): the pattern's pre-flight sweep and the simulation's."""
    out = []
    sim_sweep = simulation.metrics.get("self_collision") if simulation is not None else None
    for sweep, what in ((pattern_sweep, "the pattern's cycle (pre-flight check, kinematic)"),
                        (sim_sweep, "the simulated run (the joints' simulated angles)")):
        if not sweep or not sweep.get("checked"):
            continue
        kinds = ("arm-arm, stick-stick, arm/stick-torso/head; the arms hold drumsticks" if sweep.get("drumsticks")
                 else "arm-arm, arm-torso/head; no sticks")
        head = (f"<h2>Self-collision</h2><p>Checked along {html.escape(what)}: {int(sweep.get('samples', 0))} poses, "
                f"{int(sweep.get('checked_pairs', 0))} body pairs ({kinds}).</p>")
        pairs = sweep.get("pairs") or []
        if not pairs:
            out.append(head + "<p>No pair touches.</p>")
            continue
        rows = []
        for p in pairs:
            spans = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in p.get("intervals_s", [])[:6])
            rows.append((str(p.get("kind", "")), " - ".join(p.get("bodies", [])), spans, None))
        out.append(head + "<p><b>These pairs touch</b> (a real NAO would hit itself here), with the times "
                   "they are in contact:</p>" + _table_html(rows))
    return out


def write_report(directory, *, demonstration=None, learn_result=None, pattern=None, simulation=None,
                 simulation_dir: str | None = None, recording: str | None = None, generated: Mapping | None = None,
                 timings: Mapping | None = None, commands: Sequence[str] | None = None,
                 title: str = "pcpg report", self_collision: Mapping | None = None) -> Path:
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
    self_collision : mapping, optional
        A pre-flight self-collision sweep of the pattern (:func:`pcpg.preflight.check`'s
        ``self_collision``); a simulation's own sweep is taken from its metrics.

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
    judged = None
    if demonstration is not None and pattern is not None:
        from .fidelity import judge

        judged = judge(pattern, demonstration)  # one measure for the table, the titles and the notes
        figures["demonstration"] = plot_demonstration(demonstration, pattern, d / "fig_demonstration.png",
                                                      fidelity=judged)
        if judged is not None:
            figures["cycles"] = plot_cycles(demonstration, pattern, judged, d / "fig_cycles.png")
    held = held_joints(demonstration) if demonstration is not None else []
    if demonstration is not None and pattern is not None:
        band = _band(learn_result.options if learn_result is not None else (pattern.provenance or {}).get("options"))
        names = [n for n in pattern.channel_names if n in demonstration.joint_names]
        estimate = period_estimate(demonstration, band, names)
        period_caption = _period_caption(estimate)
        if estimate is not None:
            figures["period"] = plot_period(estimate, d / "fig_period.png", names, band=band,
                                            learned_period=pattern.period, held=held)
    if demonstration is not None:
        rec_path = d / recording if recording else None
        check = plot_retargeting(demonstration, d / "fig_retargeting.png",
                                 recording=rec_path if rec_path is not None and rec_path.is_file() else None)
        if check is not None:
            figures["retargeting"] = check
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

    rows = key_numbers(demonstration, learn_result, pattern, simulation, generated, timings, fidelity=judged)

    if "overview" in figures:
        sections.append(_figure_html(figures["overview"], "overview of the run",
                                     "The run at a glance: the simulated robot at a drum hit, the most moving joint "
                                     "of the demonstration against the learned pattern, and the hits against the beat."))
    notes = observations(learn_result, pattern, simulation, generated, held=held, fidelity=judged,
                         cleaning=demonstration.cleaning if demonstration is not None else None)
    top = ["<div class='top'>", "<div>", "<h2 style='margin-top:0.5em'>Key numbers</h2>", _table_html(rows)]
    if notes:
        top.append("<ul class='notes'>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
    top.append("</div>")
    drumming = simulation is not None and simulation.pad is not None
    if gif.exists():
        top += ["<div>", "<h2 style='margin-top:0.5em'>"
                + ("NAO drumming (simulated)" if drumming else "NAO playing the pattern (simulated, free space)")
                + "</h2>",
                _figure_html(gif, "animation of the simulated NAO",
                             "Front and side views of the simulated arms, in real time (25 frames/s; blue: left, "
                             "red: right" + ("; brown: drumsticks, orange tip: touching the pad)." if drumming
                                             else "; no drum, no sticks).")), "</div>"]
        if drumming:
            top.insert(-1, f"<p class='pad'>{html.escape(pad_placement(simulation))}</p>")
    top.append("</div>")
    sections.append("\n".join(top))
    if simulation is not None:
        sections.append(robot3d_section(d, simulation))

    if "demonstration" in figures:
        sections.append("<h2>Demonstration and learned pattern</h2>" + _figure_html(
            figures["demonstration"], "demonstration against the learned pattern",
            "Grey dots: the recording after cleaning and retargeting onto NAO's joints. Line: the learned "
            "pattern, played at its learned frequency from the phase that matches best. A constant lag "
            "would show a frequency error; a different shape, a missed harmonic."
            + (f" Held (constant in the demonstration, not shown): {html.escape(', '.join(held))}." if held else "")))
    if "cycles" in figures:
        sections.append("<h2>Cycle by cycle: does the robot move as the person did?</h2>" + _figure_html(
            figures["cycles"], "each of the person's cycles against the pattern's cycle",
            "Each of the person's cycles, located by the pattern's phase as it tracks the person and "
            "time-normalised (thin grey: one cycle; black: their mean), against the learned pattern's cycle "
            "(colour). A pattern as close to every cycle as the person's cycles are to each other scores a "
            "ratio near 1; the amplitude ratio and the phase lag say what a joint on the robot will do "
            "differently. Folding the recording at one fixed period instead would smear the cycles when the "
            "tempo drifts."))
    if "retargeting" in figures:
        sections.append("<h2>Retargeting check</h2>" + _figure_html(
            figures["retargeting"], "the person's skeleton next to NAO's retargeted arms",
            "Top: the recorded skeleton at a few instants, in the torso frame the retargeting uses, scaled to "
            "NAO's shoulder width. Bottom: NAO's arms in the joint angles the retargeting gave (NAO's own segment "
            "lengths; WristYaw does not move these points). Arms that point the same way were reproduced; a "
            "difference shows a joint at one of NAO's limits (right: how often, and how far the person went "
            "past it) or an angle the points do not determine."))
    if "period" in figures:
        rsl = (learn_result.options.get("method") if learn_result is not None and isinstance(learn_result.options, Mapping)
               else (pattern.provenance or {}).get("method")) == "rsl"
        sections.append("<h2>The rhythm in the recording</h2>" + _figure_html(
            figures["period"], "autocorrelation of the demonstration with the period estimate",
            period_caption + (" Round 0 of repeated suggestion learning starts from this estimate (oscillators "
                               "at its harmonics, on a loop spliced at whole periods); the green dash-dotted line "
                               "is the period the rounds ended with." if rsl else
                               " The green dash-dotted line is the learned period.")))
    if "learning" in figures:
        sections.append("<h2>Learning, round by round</h2>" + _figure_html(
            figures["learning"], "oscillator frequencies and error per round",
            "Top: every adaptive oscillator's frequency while it learns; dashed lines start a new round of "
            "repeated suggestion (oscillators merged, pruned, and new ones suggested at missing harmonics). "
            "Bottom: the rounds' own error (each round's frozen pattern over one cycle against the mean of the "
            "last five periods of its loop: the figure that stops the rounds, not the fidelity above), the "
            "oscillators kept and the fundamental found."))
        if learn_result.rounds:
            from .rounds import rounds_table

            sections.append("<pre>" + html.escape(rounds_table(learn_result.rounds, width=118, full=True)) + "</pre>")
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

    sections += _self_collision_sections(self_collision, simulation)
    if commands:
        sections.append("<h2>Do it step by step</h2><p>The same run with the command line, from this "
                        "directory:</p><pre>" + html.escape("\n".join(commands)) + "</pre>")
    sections.append(_files_html(d))
    lead = "Generated recording (not a real person): " if generated else ""
    page = _page(title, lead, "\n".join(sections))
    summary = {section + ": " + what: value for section, what, _, value in rows}
    summary["notes"] = notes
    _atomic_write(d / "report.json", json.dumps(summary, indent=2, default=str))
    out = d / "report.html"
    _atomic_write(out, page)
    return out


def failure_observations(demonstration, estimate, band=DEFAULT_BAND_HZ) -> list[str]:
    """Plain sentences on what the period estimate says about a demonstration that could not be
    learned (read with the failure's reason)."""
    notes = []
    e = estimate
    lo, hi = (float(b) for b in band)
    if e is None:
        return notes
    if not e.found:
        if e.acf.size > 1:
            notes.append(f"The autocorrelation has no prominent peak between {1 / hi:.2f} s and "
                         f"{min(1 / lo, float(e.lags[-1])):.2f} s: no joint returns to where it was one period "
                         f"earlier for a period in the band {lo:g}-{hi:g} Hz. A single movement (raising the arm, "
                         "say) decays without returning; a rhythm slower than the recording allows looks the same.")
        else:
            notes.append(f"The period estimate could not be computed: {e.reason}.")
    else:
        if e.cycles < 2:
            notes.append(f"The strongest repetition has a period of {e.period:.3f} s, but the {e.duration:.1f} s "
                         f"kept hold only {e.cycles:.2f} of them (its peak lies beyond the two-periods limit); "
                         "learning needs at least two. A longer recording of the same rhythm would do.")
        if e.strength < 0.5:
            notes.append(f"The repetition at {e.period:.3f} s is weak (strength {e.strength:.2f}): one period "
                         "later the motion is only partly where it was.")
        if e.share < 0.5:
            notes.append(f"Only {100 * e.share:.0f} % of the motion repeats at {e.period:.3f} s; the rest drifts or "
                         "moves once.")
    start, trim0, trim1, why = _recording_axis(demonstration)
    if trim0 <= 0 and trim1 <= 0 and why and why != "ok":
        notes.append(f"The loader kept the whole recording ({why}).")
    return notes


def write_failure_report(directory, *, demonstration, reason: str, band=DEFAULT_BAND_HZ, method: str | None = None,
                         title: str = "pcpg: learning failed") -> Path:
    """Write ``report.html`` (self-contained) into ``directory`` for a demonstration that could not
    be learned: the reason at the top, the demonstration (every moving joint over the whole
    recording, with the segment the loader kept), its period estimate
    (:func:`pcpg.metrics.estimate_period` over ``band``, Hz, with the autocorrelation) and the key
    numbers of the cleaning. Joints whose demonstration is constant are listed as held.

    Parameters
    ----------
    directory : path
        Output directory (created); ``fig_recording.png``, ``fig_period.png`` and ``report.json``
        are written beside the HTML.
    demonstration : pcpg.demonstration.Demonstration
        What the learner was given.
    reason : str
        Why learning failed (the learner's error message).
    band : (float, float)
        The band of the fundamental (Hz) the learner was given.
    method : str, optional
        The learning method that failed.
    title : str
    self_collision : mapping, optional
        A pre-flight self-collision sweep of the pattern (:func:`pcpg.preflight.check`'s
        ``self_collision``); a simulation's own sweep is taken from its metrics.

    Returns
    -------
    Path of ``report.html``.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    band = tuple(float(b) for b in band)
    held = held_joints(demonstration)
    estimate = period_estimate(demonstration, band)
    # A motion that repeats slower than the band (the learner's message names it): the figure
    # shows that estimate, whose autocorrelation runs down to half the band's low end.
    from .learning import slower_estimate

    slower = slower_estimate(demonstration.time, np.asarray(demonstration.angles, float), band)
    shown = estimate if slower is None else slower
    figures = {"period": plot_period(shown, d / "fig_period.png", list(demonstration.joint_names), band=band,
                                     held=held, reason=reason)}
    moving = len(held) < len(demonstration.joint_names)
    if moving:
        figures["recording"] = plot_recording(demonstration, d / "fig_recording.png", held=held, estimate=estimate)
    rows = key_numbers(demonstration, estimate=estimate)
    rows[:0] = [("learning", "method", method, method)] if method else []
    rows.insert(1 if method else 0, ("learning", "band of the fundamental", f"{band[0]:g} to {band[1]:g} Hz",
                                     list(band)))
    if slower is not None:
        rows.append(("period estimate", "slower than the band",
                     f"{slower.period:.3f} s ({100 * slower.strength:.0f} % alike one period later, "
                     f"{slower.cycles:.1f} periods); the band's longest period is {1 / band[0]:.3g} s",
                     float(slower.period)))
    caption = _period_caption(shown) + (
        f" The curve runs below the band, to lags of {1 / (band[0] / 2):.3g} s, because the motion repeats slower than "
        f"the band's longest period ({1 / band[0]:.3g} s, the grey beyond it): the estimate drawn is the one there, "
        f"at {slower.period:.3f} s." if slower is not None else "")
    notes = failure_observations(demonstration, estimate, band)
    sections = [
        "<div class='failure'><strong>Learning failed: nothing was learned and no pattern was written.</strong>"
        f"<div class='why'>{html.escape(str(reason))}</div></div>",
        "<div class='top'><div><h2 style='margin-top:0.5em'>Key numbers</h2>" + _table_html(rows)
        + ("<ul class='notes'>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>" if notes else "")
        + "</div></div>",
        "<h2>The rhythm the learner looked for</h2>" + _figure_html(
            figures["period"], "autocorrelation of the demonstration with the period estimate", caption
            + " Repeated suggestion learning starts from this estimate; without a period in the band, or with fewer "
              "than two periods in the recording, it stops before round 0."),
        "<h2>The demonstration</h2>" + (_figure_html(
            figures["recording"], "the demonstration's joint angles over the whole recording",
            "Each joint of the recording after cleaning and retargeting onto NAO (blue: left arm, red: right arm), "
            "against the recording's time; grey: the parts the loader trimmed (rest, raising and lowering the arms)."
            + (f" Held (constant in the demonstration, not shown): {html.escape(', '.join(held))}." if held else ""))
            if moving else f"<p>No joint moves: every joint is constant in the demonstration (held: "
                           f"{html.escape(', '.join(held))}).</p>"),
        _files_html(d),
    ]
    page = _page(title, "", "\n".join(sections))
    summary = {"failed": True, "reason": str(reason)}
    summary.update({section + ": " + what: value for section, what, _, value in rows})
    summary["notes"] = notes
    _atomic_write(d / "report.json", json.dumps(summary, indent=2, default=str))
    out = d / "report.html"
    _atomic_write(out, page)
    return out
