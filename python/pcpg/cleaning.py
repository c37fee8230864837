"""Cleaning of recorded trajectories before they become a :class:`~pcpg.demonstration.Demonstration`.

Steps, in the order :func:`pcpg.load_demonstration` applies them:

1. :func:`uniform_grid` and :func:`fill_gaps`: irregular timestamps are resampled (linear
   interpolation) onto a uniform grid at the nominal rate (the median sampling interval unless
   declared). Samples of a point that were not tracked (all zero) or below the confidence
   threshold are treated as missing; gaps up to ``max_gap`` seconds are bridged by interpolation
   ("filled"). A shoulder hidden for longer (a waving hand passes in front of it) is placed by
   :func:`bridge_from_partner` at the other shoulder plus the shoulder-to-shoulder vector
   interpolated across the gap: the shoulders are rigidly linked by the torso, and the other one
   is tracked. Gaps left after that are cut: the longest stretch where every required point is
   good is kept.
2. :func:`lowpass`: zero-phase Butterworth low-pass (``scipy.signal.sosfiltfilt``).
3. Retargeting (in :mod:`pcpg.retarget`), continuous and saturated at NAO's limits.
4. :func:`detect_rhythmic_segment`: the start and end of the recording where the arms are raised
   into the rhythm and lowered out of it are cut. A sample belongs to the rhythm when the motion one
   period later repeats it (sliding-window periodicity error below ``threshold``); only the two ends
   are cut, each by at most ``max_trim`` of the duration, and nothing is cut when no clear period is
   found.

Every step records what it did in a :class:`CleaningReport`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from . import metrics
from .errors import DemonstrationError

#: Sample rates (Hz) a recording is resampled at: the median interval of its timestamps, or
#: ``resample_rate``, must lie between them (motion capture runs at up to a few kHz; a median
#: interval of 1 us is a broken time column).
MIN_RATE, MAX_RATE = 1.0, 50_000.0
#: Most samples of a resampled recording (an hour at 500 Hz, about 16 MB per joint column).
MAX_SAMPLES = 2_000_000

__all__ = [
    "CleaningReport",
    "time_used",
    "summary_lines",
    "limits_text",
    "uniform_grid",
    "fill_gaps",
    "bridge_from_partner",
    "longest_run",
    "lowpass",
    "detect_rhythmic_segment",
    "repetition_peaks",
]


@dataclass
class CleaningReport:
    """What the cleaning did. ``as_dict()`` is what :attr:`Demonstration.cleaning` holds.

    Attributes
    ----------
    input_frames : int
        Frames in the file.
    output_frames : int
        Frames in the Demonstration.
    sample_rate : float
        Rate of the uniform grid (Hz).
    irregular : bool
        The input timestamps were not uniform (so they were resampled).
    invalid : dict
        Input samples per point that were untracked or below the confidence threshold.
    filled : dict
        Grid samples per point bridged by interpolation across a short gap, or (a shoulder) placed
        from the other shoulder across a longer one.
    dropped : int
        Grid samples removed in total (long gaps, rhythm trimming).
    dropped_gaps : int
        Grid samples removed because of long gaps.
    dropped_input_frames : int
        Input frames removed because the timestamps pause (jump by more than ``max_gap``).
    recorded_s : float
        Time span of the file (s), from its first to its last frame.
    paused_s : float
        Seconds of the file removed with the frames before or after a pause of the timestamps
        (the longest stretch between pauses is kept).
    lowpass_hz : float or None
        Cut-off of the zero-phase low-pass, None when not applied.
    clipped : dict
        Samples (of the kept frames) saturated at NAO's limits per joint.
    at_limit : dict
        Share (0..1) of the kept frames in which each joint is saturated at a limit.
    max_excess_deg : dict
        Largest excess beyond the limits per joint (deg): how far past its limit the angle the joint
        needed lay, before saturation.
    retarget_error : dict
        Cartesian error left by the retargeting over the kept frames (empty for angle tables): see
        :func:`pcpg.retarget.error_summary` (``elbow_deg``, ``hand_deg`` as ``{"rms", "max"}`` in
        degrees, ``hand_position`` as a fraction of NAO's arm length, ``arms`` per robot arm).
    segment : tuple of float
        (start, end) time (s, in the file's time axis) of the kept part.
    rhythm : dict
        Result of the rhythmic-segment detection (period, trimmed seconds at each end, reason).
    hands : dict
        How the hands' paths relative to the shoulders repeat over the whole cleaned recording,
        before the trimming (point recordings only; empty for angle tables or without cleaning):
        ``duration_s``, ``max_lag_s`` and ``peaks``, for each coordinate (``"RHand x"``...) the
        peaks of its standard autocorrelation as ``[lag_s, value]`` up to ``max_lag_s``
        (:func:`repetition_peaks`). The learner
        judges the demonstration by them (:func:`pcpg.learning.hand_repetition`).
    notes : list of str
    """

    input_frames: int = 0
    output_frames: int = 0
    sample_rate: float = 0.0
    irregular: bool = False
    invalid: dict = field(default_factory=dict)
    filled: dict = field(default_factory=dict)
    dropped: int = 0
    dropped_gaps: int = 0
    dropped_input_frames: int = 0
    recorded_s: float = 0.0
    paused_s: float = 0.0
    lowpass_hz: float | None = None
    clipped: dict = field(default_factory=dict)
    max_excess_deg: dict = field(default_factory=dict)
    at_limit: dict = field(default_factory=dict)
    retarget_error: dict = field(default_factory=dict)
    segment: tuple = (0.0, 0.0)
    rhythm: dict = field(default_factory=dict)
    hands: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    @property
    def filled_total(self) -> int:
        return int(sum(self.filled.values()))

    def as_dict(self) -> dict:
        d = asdict(self)
        d["filled_total"] = self.filled_total
        d["segment"] = tuple(float(v) for v in self.segment)
        return d


def _num(value, default=0.0) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return default
    return v if np.isfinite(v) else default


def time_used(cleaning) -> dict:
    """Where the seconds of a recording went, from a :attr:`Demonstration.cleaning` record:
    ``used_s`` (the kept part), ``recorded_s`` (the file, None when the record predates it),
    ``paused_s`` (dropped at a pause of the timestamps), ``gaps_s`` (cut at long tracking gaps),
    ``trimmed_start_s`` and ``trimmed_end_s`` (the rhythmic-segment trimming) and ``reason`` (the
    trimming's)."""
    c = cleaning or {}
    seg = c.get("segment") or (0.0, 0.0)
    rhythm = c.get("rhythm") or {}
    rate = _num(c.get("sample_rate"))
    recorded = _num(c.get("recorded_s"), None)
    return {
        "used_s": _num(seg[1]) - _num(seg[0]) if len(seg) == 2 else 0.0,
        "recorded_s": recorded if recorded else None,
        "paused_s": _num(c.get("paused_s")),
        "gaps_s": _num(c.get("dropped_gaps")) / rate if rate > 0 else 0.0,
        "trimmed_start_s": _num(rhythm.get("trimmed_start_s")),
        "trimmed_end_s": _num(rhythm.get("trimmed_end_s")),
        "reason": str(rhythm.get("reason") or ""),
    }


def limits_text(cleaning, joint_names=None) -> str:
    """``LShoulderRoll 12 % of frames (max 18° past), RElbowRoll 3 % (max 5° past)`` or ``none``:
    the joints saturated at NAO's limits, how often and by how much."""
    share = cleaning.get("at_limit") or {}
    excess = cleaning.get("max_excess_deg") or {}
    names = [n for n in (joint_names if joint_names is not None else share) if _num(share.get(n)) > 0.0]
    names.sort(key=lambda n: -_num(share[n]))
    if not names:
        return "none"
    parts = []
    for i, n in enumerate(names):
        pct = 100.0 * _num(share[n])
        pct_text = f"{pct:.0f} %" if pct >= 1.0 else "<1 %"
        past = _num(excess.get(n))
        parts.append(f"{n} {pct_text}{' of frames' if i == 0 else ''} (max {past:.{0 if past >= 1.0 else 1}f}\u00b0 past)")
    return ", ".join(parts)


def summary_lines(cleaning, joint_names=None) -> list[str]:
    """What the cleaning cut, filled and clipped, one line each (what ``pcpg learn`` prints and
    the report's table tells): the time used of the time recorded and why the rest went, the
    samples filled across short gaps, and (for angle tables, which are not retargeted; the
    retargeting line of :func:`pcpg.retarget.retargeting_line` tells it for positions) the
    joints clipped at NAO's limits."""
    c = cleaning or {}
    u = time_used(c)
    text = f"time: {u['used_s']:.1f} s used"
    if u["recorded_s"] is not None:
        text += f" of {u['recorded_s']:.1f} s recorded"
    why = []
    if u["paused_s"] > 0:
        why.append(f"{u['paused_s']:.1f} s dropped at a pause of the timestamps (the longest stretch between "
                   "pauses is kept)")
    if u["gaps_s"] > 0:
        why.append(f"{u['gaps_s']:.1f} s cut at tracking gaps longer than the fill limit")
    trimmed = u["trimmed_start_s"] + u["trimmed_end_s"]
    if trimmed > 0:
        why.append(f"{trimmed:.1f} s trimmed outside the rhythm ({u['trimmed_start_s']:.1f} s at the start, "
                   f"{u['trimmed_end_s']:.1f} s at the end: rest, raising and lowering the arms)")
    elif u["reason"] and u["reason"] != "ok":
        why.append(f"no trimming: {u['reason']}")
    lines = [text + (": " + "; ".join(why) if why else "")]
    filled = {k: int(v) for k, v in (c.get("filled") or {}).items() if _num(v) > 0}
    if filled:
        worst = sorted(filled, key=lambda k: -filled[k])
        lines.append(f"filled: {sum(filled.values())} point samples interpolated across short tracking gaps ("
                     + ", ".join(f"{k} {filled[k]}" for k in worst[:4]) + (", ..." if len(worst) > 4 else "") + ")")
    else:
        lines.append("filled: nothing (no tracking gap)" if c.get("filled") else "filled: nothing")
    if "elbow_deg" not in (c.get("retarget_error") or {}):
        lines.append("clipped to NAO's limits: " + limits_text(c, joint_names))
    return lines


def uniform_grid(time: np.ndarray, rate: float | None = None) -> tuple[np.ndarray, float, bool]:
    """Uniform time grid covering ``time``.

    Returns ``(grid, rate, irregular)``: the grid starts at ``time[0]`` with step ``1 / rate``
    (rate: declared, else 1 / median interval); ``irregular`` tells whether any input interval
    differs from the median by more than 5 %.
    """
    time = np.asarray(time, dtype=float)
    dt = np.diff(time)
    med = float(np.median(dt))
    irregular = bool(np.any(np.abs(dt - med) > 0.05 * med))
    if rate is None:
        if not med > 0:
            raise DemonstrationError("the timestamps do not increase")
        rate = 1.0 / med
        if not MIN_RATE <= rate <= MAX_RATE:
            raise DemonstrationError(
                f"the median interval between samples is {med:.3g} s ({rate:.3g} Hz), outside the "
                f"{MIN_RATE:g}-{MAX_RATE:g} Hz pcpg resamples at; check the time column or give resample_rate")
    elif not MIN_RATE <= rate <= MAX_RATE:
        raise DemonstrationError(f"resample_rate must lie in [{MIN_RATE:g}, {MAX_RATE:g}] Hz, got {rate!r}")
    n_float = (time[-1] - time[0]) * rate
    if not n_float < MAX_SAMPLES:
        raise DemonstrationError(
            f"{time[-1] - time[0]:.6g} s at {rate:.6g} Hz would be {n_float:.3g} samples; at most {MAX_SAMPLES:,} "
            f"(about {MAX_SAMPLES / rate / 60:.0f} min at this rate)")
    n = int(np.floor(n_float + 1e-6)) + 1
    grid = time[0] + np.arange(n) / rate
    return grid, float(rate), irregular


def fill_gaps(
    time: np.ndarray, values: np.ndarray, valid: np.ndarray, grid: np.ndarray, max_gap: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Resample one point's track onto ``grid`` using only its valid samples.

    Parameters
    ----------
    time : ndarray, shape (T,)
    values : ndarray, shape (T, D)
    valid : ndarray of bool, shape (T,)
    grid : ndarray, shape (G,)
    max_gap : float
        Longest gap (s, between the valid samples around it) bridged by interpolation.

    Returns
    -------
    resampled : ndarray, shape (G, D)
    good : ndarray of bool, shape (G,)
        False inside gaps longer than ``max_gap`` and outside the valid samples' time span.
    filled : int
        Grid samples inside bridged gaps.
    """
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    valid = np.asarray(valid, dtype=bool)
    G = grid.size
    if valid.sum() < 2:
        return np.zeros((G, values.shape[1])), np.zeros(G, dtype=bool), 0
    tv = time[valid]
    out = np.column_stack([np.interp(grid, tv, values[valid, k]) for k in range(values.shape[1])])
    nominal = float(np.median(np.diff(time)))
    idx = np.searchsorted(tv, grid, side="right")
    inside = (grid >= tv[0] - 1e-9) & (grid <= tv[-1] + 1e-9)
    lo = tv[np.clip(idx - 1, 0, tv.size - 1)]
    hi = tv[np.clip(idx, 0, tv.size - 1)]
    span = hi - lo
    tol = 1e-9 + 1e-6 * nominal
    on_sample = np.isclose(grid, lo, rtol=0.0, atol=tol) | np.isclose(grid, hi, rtol=0.0, atol=tol)
    in_gap = inside & ~on_sample & (span > 1.5 * nominal)
    good = inside & ~(in_gap & (span > max_gap))
    filled = int(np.count_nonzero(in_gap & good))
    return out, good, filled


def bridge_from_partner(
    values: np.ndarray, good: np.ndarray, partner: np.ndarray, partner_good: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int]:
    """Place a point where it is missing from a partner rigidly linked to it (one shoulder from
    the other: the torso carries both).

    Where ``good`` is False and ``partner_good`` True, the point becomes the partner plus the
    offset ``values - partner``, interpolated linearly in sample index between the samples where
    both are good (held at the nearest such sample beyond them). Nothing changes when the two
    are never good together.

    Returns ``(values, good, bridged)``: the completed track, its new good mask and the number of
    samples placed.
    """
    values = np.array(values, dtype=float)
    good = np.asarray(good, dtype=bool)
    partner_good = np.asarray(partner_good, dtype=bool)
    both = np.flatnonzero(good & partner_good)
    missing = np.flatnonzero(~good & partner_good)
    if both.size == 0 or missing.size == 0:
        return values, good.copy(), 0
    offset = values[both] - partner[both]
    for k in range(values.shape[1]):
        values[missing, k] = partner[missing, k] + np.interp(missing, both, offset[:, k])
    out = good.copy()
    out[missing] = True
    return values, out, int(missing.size)


def longest_run(mask: np.ndarray) -> tuple[int, int]:
    """``(start, stop)`` of the longest run of True in ``mask`` (stop exclusive); (0, 0) if none."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    if starts.size == 0:
        return 0, 0
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])


def lowpass(values: np.ndarray, rate: float, cutoff: float | None, order: int = 4) -> tuple[np.ndarray, float | None]:
    """Zero-phase Butterworth low-pass along axis 0.

    Returns ``(filtered, cutoff_used)``; the data is returned unchanged (``cutoff_used`` None) when
    ``cutoff`` is None or not below 0.9 of the Nyquist frequency, or when there are too few samples.
    """
    values = np.asarray(values, dtype=float)
    if cutoff is None or cutoff >= 0.9 * 0.5 * rate or values.shape[0] < 4:
        return values, None
    if not (np.isfinite(rate) and rate <= MAX_RATE and cutoff > 0 and cutoff / (0.5 * rate) >= 1e-4):
        # a cutoff far below the Nyquist frequency makes the filter's matrices singular
        raise DemonstrationError(f"cannot low-pass at {cutoff:g} Hz a signal sampled at {rate:.6g} Hz "
                                 f"(the rate must be at most {MAX_RATE:g} Hz and the cutoff above 1e-4 of Nyquist)")
    from scipy import signal  # here, not at the top: scipy.signal costs a second of every start-up

    try:
        sos = signal.butter(order, cutoff, fs=rate, output="sos")
        padlen = min(3 * (2 * sos.shape[0] + 1), values.shape[0] - 1)
        out = signal.sosfiltfilt(sos, values, axis=0, padlen=padlen)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise DemonstrationError(f"cannot low-pass at {cutoff:g} Hz at {rate:.6g} Hz: {exc}") from None
    if not np.all(np.isfinite(out)):
        raise DemonstrationError(f"low-pass at {cutoff:g} Hz at {rate:.6g} Hz gave non-finite values")
    return out, float(cutoff)


def repetition_peaks(values: np.ndarray, rate: float, max_lag_fraction: float = 0.75,
                     max_lag_s: float = np.inf) -> list[list]:
    """The peaks of the standard (biased) autocorrelation of ``values`` (T,) sampled at ``rate``
    (Hz): ``[[lag_s, r], ...]`` for every positive local maximum at lags of one sample to
    ``max_lag_fraction`` of the recording (and at most ``max_lag_s``), refined by a parabola.

    r(L) = sum_t x(t) x(t + L) / sum_t x(t)^2 over the mean-removed samples: the share of the
    recording's motion that recurs L later, counted over the whole recording. Unlike the
    normalised autocorrelation the learner's period estimate uses, it counts what does not
    repeat (a raise, a lowering, motion of another kind) and how much of the recording one lag
    leaves: a perfect repetition of n periods reads 1 - 1/n at its period. Empty for a constant
    signal or fewer than 4 samples."""
    x = np.asarray(values, dtype=float)
    x = x - x.mean()
    n = x.size
    energy = float(np.dot(x, x))
    if n < 4 or not energy > 1e-24 * max(1.0, float(np.max(np.abs(values))) ** 2) * n:
        return []
    spectrum = np.fft.rfft(x, 2 * n)
    r = np.fft.irfft(spectrum * np.conj(spectrum), 2 * n)[:n] / energy
    last = min(n - 2, int(max_lag_fraction * n), int(min(max_lag_s * rate, n)))
    lag = np.arange(1, last + 1)
    a, b, c = r[lag - 1], r[lag], r[lag + 1]
    keep = (b > a) & (b >= c) & (b > 0)
    lag, a, b, c = lag[keep], a[keep], b[keep], c[keep]
    curve = a - 2 * b + c
    shift = np.where(curve < 0, 0.5 * (a - c) / np.where(curve < 0, curve, -1.0), 0.0)
    return [[float(L), float(v)] for L, v in zip((lag + shift) / rate, b - 0.25 * (a - c) * shift)]


def _moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Mean of x[i:i+n] for i = 0 .. len(x) - n."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    return (c[n:] - c[:-n]) / n


def detect_rhythmic_segment(
    values: np.ndarray,
    rate: float,
    *,
    band: tuple[float, float] = metrics.DEFAULT_BAND_HZ,
    threshold: float = 0.5,
    max_trim: float = 0.45,
    min_strength: float = 0.3,
    min_cycles: float = 3.0,
    min_energy: float = 0.3,
    min_motion: float = np.radians(3.0),
) -> dict:
    """Find the rhythmic part of ``values`` (T, C) and the raise/lower transitions at its ends.

    The period P comes from the middle half of the recording (:func:`pcpg.metrics.estimate_period`),
    or from the whole recording when the middle half holds fewer than two periods of any rhythm (a
    short take), which also tells how much each joint carries the rhythm (its weight ``a_c``: share
    of the motion times periodicity squared). The periodicity error
    ``e(t) = sum_c a_c (x_c(t) - x_c(t + P))^2 / var_c / (2 sum_c a_c)`` (variances of the part the
    period came from) is ~0 in a steady rhythm, ~1 for unrelated motion and larger for a transition that shifts
    the posture; a joint that moves without the rhythm does not enter it (e is
    :func:`pcpg.metrics.repeat_error`, the measure whose mean over a whole signal is the learner's
    periodicity). The kept segment starts at the first t whose mean e over the next period is
    below ``threshold`` (and where the motion variance over a period, before and after t, is at
    least ``min_energy`` of the middle half's: a still pose repeats itself too) and ends one period
    after the last such t; each end is cut by at most ``max_trim`` of the recording (3 s of still
    rest on each side of a 2.3 s take are 36 % of the recording at each end). The judgement is
    then made again with the segment found, widened by a period at each end, as the recording
    (its middle half the reference), until the segment stops changing (three passes at most):
    still rest before and after a take puts the raise and the lowering into the recording's
    middle half, and their posture shift then inflates the variances and the period that judge
    the ends. As the ends are judged by a mean over a period, each may keep up to about half a
    period of the raise, the lowering or the rest. Nothing is cut when the rhythm is weak
    (autocorrelation below ``min_strength``), shorter than ``min_cycles`` periods (three: a
    depth-camera take often holds three waves between a raise and a lowering; the learner needs
    two after the cut), or when no channel of the middle half moves more than ``min_motion`` RMS
    (in the values' units; the loader passes joint angles in radians, and 3 degrees is about what
    a depth camera's noise gives a still arm): a still pose between a raise and a lower is no
    rhythm, however well it repeats.

    Returns a dict with ``start``, ``stop`` (sample indices, stop exclusive), ``period`` (s or None),
    ``strength``, ``reason``.
    """
    x = np.asarray(values, dtype=float)
    T = x.shape[0]
    if x.ndim != 2 or T < 8:
        return {"start": 0, "stop": T, "period": None, "strength": 0.0, "reason": "too short for rhythm detection"}
    settings = dict(band=band, threshold=threshold, min_strength=min_strength, min_cycles=min_cycles,
                    min_energy=min_energy, min_motion=min_motion)
    lim = int(np.floor(max_trim * T))
    found = None
    lo, hi = 0, T  # the part whose middle half is the reference
    for _ in range(3):
        seg = _segment_pass(x[lo:hi], rate, **settings)
        if seg["reason"] != "ok":
            if found is None:
                found = {**seg, "start": 0, "stop": T}
            break
        P = int(round(seg["period"] * rate))
        start, stop = min(lo + seg["start"], lim), max(lo + seg["stop"], T - lim)
        if stop - start < min_cycles * P:
            if found is None:
                found = {**seg, "start": 0, "stop": T, "reason": "rhythmic stretch too short; nothing cut"}
            break
        settled = found is not None and (start, stop) == (found["start"], found["stop"])
        found = {**seg, "start": start, "stop": stop}
        # judge again against the segment found (widened by a period, so that its ends can still
        # move): the recording's middle half may hold rest or a raise that the rhythm does not
        lo, hi = max(0, start - P), min(T, stop + P)
        if settled or (lo, hi) == (0, T):
            break
    return found


def _segment_pass(x: np.ndarray, rate: float, *, band, threshold, min_strength, min_cycles, min_energy,
                  min_motion) -> dict:
    """One pass of :func:`detect_rhythmic_segment` with the middle half of ``x`` as the reference
    (start and stop not yet limited by ``max_trim``)."""
    T = x.shape[0]
    full = {"start": 0, "stop": T, "period": None, "strength": 0.0}
    if x.ndim != 2 or T < 8:
        return {**full, "reason": "too short for rhythm detection"}
    mid = x[T // 4 : T - T // 4]
    var = mid.var(axis=0)
    keep = var > 1e-8
    if not keep.any():
        return {**full, "reason": "no motion"}
    if np.sqrt(var.max()) < min_motion:
        return {**full, "reason": "the middle of the recording barely moves; nothing cut"}
    x, mid, var = x[:, keep], mid[:, keep], var[keep]
    estimate = metrics.estimate_period(np.arange(mid.shape[0]) / rate, mid, band)
    if not (estimate.found and estimate.cycles >= 2):
        # A short take: its middle half holds fewer than two periods (two waves between a raise and
        # a lowering, 3 s at 15 fps). The whole take may hold them; the joints that carry the
        # rhythm there are weighted by its periodicity, not by the raise's larger motion.
        whole = metrics.estimate_period(np.arange(T) / rate, x, band)
        if whole.found and whole.cycles >= 2:
            estimate, var = whole, x.var(axis=0)
    strength = estimate.strength if estimate.found else 0.0
    full["strength"] = strength
    period = estimate.period if estimate.found and estimate.cycles >= 2 else None
    if period is None or strength < min_strength:
        return {**full, "period": period, "reason": "no clear period; nothing cut"}
    full["period"] = period
    P = int(round(period * rate))
    if T < min_cycles * P or P < 2:
        return {**full, "reason": f"fewer than {min_cycles:g} periods; nothing cut"}
    a = estimate.channel_weight / var  # weight per unit variance: the joints that carry the rhythm
    # e[t]: the core's repeat error one period later (the learner's periodicity is 1 - its mean)
    e = metrics.repeat_error(x, P, a, var)
    x = x * np.sqrt(a)
    var = var * a
    m = _moving_mean(e, P)  # m[i]: mean of e over [i, i+P)
    # motion energy over one period, relative to the middle: a still pose repeats itself too
    mean_p = np.column_stack([_moving_mean(x[:, c], P) for c in range(x.shape[1])])
    sq_p = np.column_stack([_moving_mean(x[:, c] ** 2, P) for c in range(x.shape[1])])
    energy = np.maximum(sq_p - mean_p**2, 0.0).sum(axis=1) / var.sum()  # [i, i+P)
    n = m.size
    active = (energy[:n] >= min_energy) & (energy[P : P + n] >= min_energy)
    good = np.flatnonzero((m <= threshold) & active)
    if good.size == 0:
        return {**full, "reason": "no stretch repeats itself; nothing cut"}
    last = int(good[-1])  # e over [last, last+P) small: samples up to last + 2P repeat
    return {**full, "start": int(good[0]), "stop": min(T, last + 2 * P), "reason": "ok"}
