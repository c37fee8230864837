"""``pcpg.learn``: learn a Pattern from sampled signals with adaptive-frequency oscillators.

Methods
-------
``"rsl"`` (default)
    Repeated suggestion learning: rounds of suggest -> learn -> assess -> re-suggest around the
    oscillator pool, run in the C++ core (:mod:`pcpg._core`), so that the fundamental frequency
    is never missed and the error ends low.
``"pool"``
    One fixed pool of ``oscillators`` per channel started at ``initial_frequencies`` and
    integrated for ``learn_time`` simulated seconds: the original programmable CPG of
    Righetti & Ijspeert (ICRA 2006).
``"afs"``
    Baseline: an adaptive frequency phase oscillator with an adaptive Fourier series in its loop
    (Petric, Gams, Ijspeert & Zlajpah, IJRR 2011), in the C++ core; see :mod:`pcpg.baselines`.
``"fourier"``
    Baseline: an offline least-squares Fourier fit with a period estimated from the
    autocorrelation (or ``period=``); see :mod:`pcpg.baselines`.

rsl and ``fourier`` learn the rhythmic part of sampled signals, as the loader's ``trim`` finds it
(:func:`rhythmic_segment`; ``trim=False`` learns every sample); ``pool`` and ``afs`` every sample.

Each method has its options class in :mod:`pcpg.options` (``RslOptions``, ``PoolOptions``,
``AfsOptions``, ``FourierOptions``); ``learn(data, method=..., options=...)`` takes one of them or
a dict of its fields. Frequencies are angular (rad/s) throughout, times are in seconds.
"""

from __future__ import annotations

import functools
import json
import time as _time
from typing import Any, Callable, Sequence

import numpy as np

from . import _core
from . import metrics as _metrics
from ._version import __version__
from .baselines import learn_afs, learn_fourier
from .errors import LearningError, NoRhythmError
from .learned import LearnHistory, LearnResult
from .options import (AUTO_RK4_ABOVE, DEFAULT_BAND_HZ, INTEGRATORS, OPTIONS, PoolOptions, RslOptions, check_dt,
                      resolve_integrator, resolve_options)
from .pattern import Pattern

__all__ = ["learn", "spread_frequencies", "slower_estimate", "slower_than_the_band", "hand_repetition",
           "hand_repetition_text", "rhythmic_segment"]


def _as_signal(time, signals, names):
    t = np.asarray(time, dtype=float)
    x = np.asarray(signals, dtype=float)
    if t.ndim != 1:
        raise LearningError(f"time must be one-dimensional, got shape {t.shape}")
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise LearningError(f"signals must have shape (T,) or (T, channels), got {x.shape}")
    if x.shape[0] != t.shape[0]:
        raise LearningError(f"time has {t.shape[0]} samples but signals has {x.shape[0]}")
    if t.shape[0] < 4:
        raise LearningError(f"a recording needs at least 4 samples, got {t.shape[0]}")
    if x.shape[1] < 1:
        raise LearningError("signals has no channel")
    if not np.all(np.isfinite(t)):
        raise LearningError(f"time holds non-finite values at samples {np.flatnonzero(~np.isfinite(t))[:5].tolist()}")
    bad = ~np.isfinite(x)
    if bad.any():
        rows, cols = np.nonzero(bad)
        raise LearningError(
            f"signals hold {bad.sum()} non-finite values (first at sample {rows[0]}, channel {cols[0]}); "
            "clean or interpolate them first")
    dts = np.diff(t)
    if np.any(dts <= 0):
        k = int(np.flatnonzero(dts <= 0)[0]) + 1
        raise LearningError(f"time must increase strictly; sample {k} is at {t[k]} s after {t[k - 1]} s")
    if names is None:
        names = [f"channel{c}" for c in range(x.shape[1])] if x.shape[1] > 1 else ["signal"]
    if isinstance(names, (str, bytes)):  # list("ab") would be two channels 'a' and 'b'
        raise TypeError(f"names must be a sequence of channel names, got the string {names!r}; "
                        f"for one channel pass [{names!r}]")
    try:
        names = [str(n) for n in names]
    except TypeError:
        raise TypeError(f"names must be a sequence of channel names, got {type(names).__name__}") from None
    if len(names) != x.shape[1]:
        raise LearningError(f"{len(names)} names given for {x.shape[1]} channels")
    if len(set(names)) != len(names):
        raise LearningError(f"channel names must be unique, got {names}")
    for n in names:  # what a pattern file can store, said before learning rather than after
        try:
            n.encode("utf-8")
        except UnicodeEncodeError:
            raise LearningError(f"names: {n!r} is not valid Unicode text (a lone surrogate); a pattern file "
                                "writes its channel names as UTF-8") from None
        if not n:
            raise LearningError("names: a channel name is empty")
    return np.ascontiguousarray(t), np.ascontiguousarray(x), names


def spread_frequencies(n: int, band_hz=DEFAULT_BAND_HZ) -> np.ndarray:
    """n frequencies (rad/s) spread geometrically over a band given in Hz."""
    lo, hi = (float(b) for b in band_hz)
    if not (0 < lo < hi):
        raise LearningError(f"band must satisfy 0 < low < high (Hz), got {band_hz}")
    if n == 1:
        return np.array([2 * np.pi * np.sqrt(lo * hi)])
    return 2 * np.pi * np.geomspace(lo, hi, n)


def _scalars(source: dict) -> dict:
    """The entries of a Demonstration's source a pattern's provenance keeps: plain values, and the
    ``joint_map`` (file name -> point) that says which of the file's joints were read as which."""
    out = {k: v for k, v in source.items() if isinstance(v, (str, int, float, bool)) or v is None}
    mapping = source.get("joint_map")
    if isinstance(mapping, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in mapping.items()):
        out["joint_map"] = dict(mapping)
    return out


def _names_the_recording(func):
    """A :class:`LearningError` of ``func`` names the recording when its source says which (its
    ``path``), as the loaders' errors do."""

    @functools.wraps(func)
    def wrapper(data, *args, **kwargs):
        try:
            return func(data, *args, **kwargs)
        except LearningError as exc:
            source = kwargs.get("source")
            if source is None:
                source = getattr(data, "source", None)
            where = source.get("path") if isinstance(source, dict) else None
            if where and not str(exc).startswith(f"{where}: "):
                named = type(exc)(f"{where}: {exc}")
                named.__dict__.update(exc.__dict__)  # what the error says beyond its message
                raise named from None
            raise

    return wrapper


@_names_the_recording
def learn(
    data,
    signals=None,
    names: Sequence[str] | None = None,
    *,
    method: str | None = None,
    options: Any = None,
    progress: Callable[[dict], object] | None = None,
    source: dict | None = None,
    **misplaced,
) -> LearnResult:
    """Learn a periodic pattern from a demonstration or from sampled signals.

    Parameters
    ----------
    data : Demonstration or array_like
        A :class:`~pcpg.Demonstration` (its joint angles, joint names and source), or the sample
        times in seconds, shape (T,), strictly increasing (irregular sampling is fine), with
        ``signals``.
    signals : array_like, shape (T,) or (T, C)
        With sample times: one column per channel (joint), any units.
    names : sequence of str, optional
        With sample times: channel names (default ``channel0..``, or ``signal`` for one channel).
        A string is refused (TypeError), also for one channel: ``"ab"`` is not read as the names
        ``a`` and ``b``, nor as one name; pass ``["ab"]``.
    method : {"rsl", "pool", "afs", "fourier"}, optional
        See the module documentation. Default: the method of ``options`` when it is an options
        object, else ``"rsl"``.
    options : RslOptions, PoolOptions, AfsOptions, FourierOptions or dict, optional
        The method's options (:mod:`pcpg.options`; their defaults when omitted). A dict is checked
        as keyword arguments of the method's class: an option of another method is an error.
    progress : callable, optional
        Called with a dict ``{"stage", "simulated", "total", ...}`` as learning advances.
    source : dict, optional
        Stored in the pattern's provenance (e.g. the recording's path); default a
        Demonstration's own source.

    Returns
    -------
    LearnResult

    Notes
    -----
    rsl and the Fourier fit learn the rhythmic part of sampled signals: the rest, raise and
    lowering before and after the rhythm are cut as :func:`pcpg.load_demonstration` cuts them
    (:func:`rhythmic_segment`; option ``trim``, on by default). A Demonstration the loader made is
    learned as the loader's own ``trim`` left it, never trimmed twice; one made by hand (without
    the loader's record ``cleaning["rhythm"]``) is trimmed like sampled signals. The part learned
    is ``result.segment`` (``result.options["segment"]``, also in the pattern's provenance), with
    a ``message`` that says it in words. pool and afs, the published baselines, learn every sample
    they are given.
    """
    from .demonstration import Demonstration
    from .options import owners

    if misplaced:  # an option passed as a keyword: say where it goes (TypeError, as Python would)
        name = next(iter(misplaced))
        where = owners(name)
        if not where:
            raise TypeError(f"learn() got an unexpected keyword argument {name!r}")
        classes = " or ".join(f"options=pcpg.{OPTIONS[m].__name__}({name}=...)" for m in where)
        raise TypeError(f"learn(): {name} is an option of method {' and '.join(repr(m) for m in where)}; pass it as "
                        f"options={{{name!r}: ...}} or {classes}")
    if isinstance(data, Demonstration):
        if signals is not None or names is not None:
            raise LearningError("learn(demonstration) takes no signals or names: they are the demonstration's")
        t, x, names = data.time, data.angles, list(data.joint_names)
        if source is None:
            source = _scalars(data.source)
    else:
        if signals is None:
            raise LearningError("learn(time, signals): signals are missing (or pass a Demonstration)")
        t, x = data, signals
    if progress is not None and not callable(progress):
        raise TypeError(f"learn(): progress must be a callable taking a dict (or None), got {type(progress).__name__}")
    if source is not None:
        try:
            json.dumps(dict(source), allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"learn(): source must be a dict of JSON values (it goes into the pattern's "
                            f"provenance): {exc}") from None
    opts = resolve_options(method, options)
    t, x, names = _as_signal(t, x, names)
    record = opts.to_dict()
    started = _time.perf_counter()
    if hasattr(opts, "trim"):  # rsl and the Fourier fit learn the rhythmic part; pool and afs every sample
        t, x, record["segment"] = _learned_segment(data, t, x, opts)
    if opts.method in ("fourier", "rsl"):
        try:
            if opts.method == "fourier":
                result = learn_fourier(t, x, names, opts, record, progress, source)
            else:
                ref = None if opts.reference_channel is None else _reference(opts.reference_channel, x, names)
                record["reference_channel"] = None if ref is None else names[ref]
                result = _learn_rsl(t, x, names, ref, opts, record, progress, source)
        except NoRhythmError as exc:
            hint, period = slower_than_the_band(t, x, opts.band)
            if hint:
                slower = NoRhythmError(f"{exc}; {hint}")
                slower.slower_period = period
                raise _with_segment(slower, record) from None
            raise _with_segment(exc, record) from None
        if isinstance(data, Demonstration) and opts.min_hand_repeat > 0:
            hands = hand_repetition(data.cleaning, result[0].period)
            if hands is not None:
                record["hand_repeat"] = hands
                if hands["repeat"] < opts.min_hand_repeat:
                    weak = NoRhythmError(_weak_hands(hands, result[0].period, opts.min_hand_repeat,
                                                     data.cleaning.get("segment")))
                    weak.hand_repeat = hands
                    raise weak
    else:
        ref = _reference(opts.reference_channel, x, names)
        record["reference_channel"] = names[ref]
        mean, scale, _ = _core.compute_normalization(t, x)
        if opts.method == "pool":
            result = _learn_pool(t, x, names, mean, scale, ref, opts, record, progress, source)
        else:
            result = learn_afs(t, x, names, mean, scale, ref, opts, record, progress, source)
    return LearnResult(result[0], result[1], result[2], record, _time.perf_counter() - started)


#: rhythmic_segment cuts nothing when no channel's middle half moves more than this share of the
#: channel's standard deviation over the whole signal: the loader's ``min_motion`` (3 degrees of a
#: joint angle) in units of the signal itself, which may be any. A still pose between a raise and a
#: lowering is no rhythm, however well it repeats.
SEGMENT_MIN_MOTION = 0.1


def rhythmic_segment(time, signals, band=DEFAULT_BAND_HZ) -> dict:
    """The rhythmic part of sampled signals, found as :func:`pcpg.load_demonstration` (``trim``)
    finds it: :func:`pcpg.cleaning.detect_rhythmic_segment` on the signals, each channel in units of
    its standard deviation (so that any units will do; see SEGMENT_MIN_MOTION), irregular samples
    put on a uniform grid at their median interval for the detection only.

    Returns a dict of plain values: ``start_s`` and ``stop_s`` (times of the first and the last
    sample kept, in ``time``'s axis), ``trimmed_start_s`` and ``trimmed_end_s`` (seconds cut before
    and after), ``trimmed`` (whether anything was cut), ``period`` (s, or None) and ``strength``
    of the rhythm the detection judged by, and its ``reason`` ("ok" when it found the rhythm's
    ends; else why nothing was cut)."""
    from .cleaning import detect_rhythmic_segment, uniform_grid  # the loader's detection
    from .errors import DemonstrationError

    t, x, _ = _as_signal(time, signals, None)
    whole = {"start_s": float(t[0]), "stop_s": float(t[-1]), "trimmed_start_s": 0.0, "trimmed_end_s": 0.0,
             "trimmed": False, "period": None, "strength": 0.0}
    try:
        grid, rate, irregular = uniform_grid(t)
    except DemonstrationError as exc:
        return {**whole, "reason": f"not judged: {exc}"}
    if not irregular and grid.size == t.size:
        values = x
    else:
        values = np.column_stack([np.interp(grid, t, x[:, c]) for c in range(x.shape[1])])
    spread = values.std(axis=0)
    values = (values - values.mean(axis=0)) / np.where(spread > 0, spread, 1.0)
    seg = detect_rhythmic_segment(values, rate, band=tuple(band), min_motion=SEGMENT_MIN_MOTION)
    out = {**whole, "period": None if seg["period"] is None else float(seg["period"]),
           "strength": float(seg["strength"]), "reason": str(seg["reason"])}
    start, stop = int(seg["start"]), int(seg["stop"])
    if seg["reason"] == "ok":
        start, stop = _moving_ends(values, rate, start, stop, float(seg["period"]), band)
    if seg["reason"] != "ok" or (start == 0 and stop >= grid.size):
        return out
    first, last = float(grid[start]), float(grid[stop - 1])
    kept = t[(t >= first - 1e-9) & (t <= last + 1e-9)]
    if kept.size < 4:
        return {**out, "reason": "the rhythmic stretch holds fewer than 4 samples; nothing cut"}
    return {**out, "start_s": float(kept[0]), "stop_s": float(kept[-1]), "trimmed": True,
            "trimmed_start_s": float(kept[0] - t[0]), "trimmed_end_s": float(t[-1] - kept[-1])}


#: The ends of the rhythmic part rhythmic_segment keeps: the first and the last sample at the centre
#: of a period whose motion reaches this share of the motion of the part's middle half (the
#: loader's ``min_energy``, judged on the period centred on each sample).
SEGMENT_MIN_ENERGY = 0.3


def _moving_ends(values, rate, start, stop, period, band) -> tuple[int, int]:
    """The segment [start, stop) of the grid ``values`` (G, C) narrowed to the samples at the centre
    of a period that moves (SEGMENT_MIN_ENERGY; a sample within half a period of the grid's ends is
    judged by the grid's first or last period), the channels weighted by how much they carry the
    rhythm of the segment's middle half. The detection judges each end by the period after a sample
    (the start) or a period before it (the end), and so keeps up to most of a period of rest
    there, which the learner's final round, on the last whole periods it is given, would learn."""
    P = int(round(period * rate))
    G = values.shape[0]
    if P < 2 or stop - start < 3 * P or G < P:
        return start, stop
    x = values[start:stop]
    mid = x[x.shape[0] // 4: x.shape[0] - x.shape[0] // 4]
    try:
        e = _metrics.estimate_period(np.arange(mid.shape[0]) / rate, mid, band)
    except LearningError:
        return start, stop
    a = np.asarray(e.channel_weight, dtype=float) if e.found else np.ones(x.shape[1])
    reference = float(np.dot(a, mid.var(axis=0)))
    if not reference > 0:
        return start, stop
    c = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    c2 = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values ** 2, axis=0)])
    mean, square = (c[P:] - c[:-P]) / P, (c2[P:] - c2[:-P]) / P  # row i: samples [i, i + P)
    energy = np.maximum(square - mean ** 2, 0.0) @ a / reference
    rows = np.clip(np.arange(start, stop) - P // 2, 0, energy.size - 1)  # the period centred on each sample
    moving = np.flatnonzero(energy[rows] >= SEGMENT_MIN_ENERGY)
    if moving.size == 0 or moving[-1] + 1 - moving[0] < 3 * P:
        return start, stop
    return start + int(moving[0]), start + int(moving[-1]) + 1


def _segment_message(seg: dict) -> str:
    span = f"{seg['start_s']:.3g}-{seg['stop_s']:.3g} s"
    if seg["trimmed"]:
        return (f"learned the rhythmic part {span}: {seg['trimmed_start_s']:.3g} s cut before it and "
                f"{seg['trimmed_end_s']:.3g} s after it (rest, raising or lowering outside the rhythm; "
                "trim=False learns every sample)")
    if seg["reason"] == "ok":
        return f"learned every sample ({span}): the whole signal is rhythmic"
    return f"learned every sample ({span}): {seg['reason']}"


def _with_segment(exc: LearningError, record: dict) -> LearningError:
    """A refusal ``exc`` that says which part of the signals was judged when learn cut some."""
    seg = record.get("segment") or {}
    if not seg.get("trimmed"):
        return exc
    named = type(exc)(f"{exc}; {seg['message']}")
    named.__dict__.update(exc.__dict__)
    return named


def _learned_segment(data, t, x, opts):
    """The part of the signals that rsl and the Fourier fit learn, and its record (the result's
    ``options["segment"]``, kept in the pattern's provenance): the rhythmic part of sampled signals
    (:func:`rhythmic_segment`) unless ``trim`` is off; a Demonstration that the loader made is
    learned whole, as the loader's own trimming (``load_demonstration(trim=...)``) left it."""
    from .demonstration import Demonstration

    whole = {"start_s": float(t[0]), "stop_s": float(t[-1]), "trimmed_start_s": 0.0, "trimmed_end_s": 0.0,
             "trimmed": False, "period": None, "strength": 0.0}
    if isinstance(data, Demonstration) and "rhythm" in (data.cleaning or {}):
        rhythm = data.cleaning.get("rhythm") or {}
        seg = {**whole, "by": "load_demonstration",
               "reason": f"the loader's trim decided ({rhythm.get('reason') or 'no record'})"}
        seg["message"] = (f"learned every sample ({seg['start_s']:.3g}-{seg['stop_s']:.3g} s): {seg['reason']}; "
                          "a loaded demonstration is not trimmed twice")
        return t, x, seg
    if not opts.trim:
        seg = {**whole, "by": None, "reason": "not requested (trim=False)"}
        seg["message"] = f"learned every sample ({seg['start_s']:.3g}-{seg['stop_s']:.3g} s): trim=False"
        return t, x, seg
    seg = {**rhythmic_segment(t, x, opts.band), "by": "learn"}
    seg["message"] = _segment_message(seg)
    if not seg["trimmed"]:
        return t, x, seg
    keep = (t >= seg["start_s"]) & (t <= seg["stop_s"])
    return np.ascontiguousarray(t[keep]), np.ascontiguousarray(x[keep]), seg


#: A repetition slower than the band is named in the refusal when it is this clear (combined
#: autocorrelation, share of the motion) and the recording holds this many of its periods. Smooth
#: noise (moving averages of 0.5-4 s over 20 and 45 s, 960 draws) passed none below the default
#: band: the clearest was 86 % alike but held 1.8 periods.
SLOWER_HINT = dict(strength=0.7, share=0.5, cycles=3.0)


def slower_estimate(t, x, band):
    """The period estimate (:func:`pcpg.metrics.estimate_period`) between half the band's low end
    and its low end when it is as clear as SLOWER_HINT asks, else None."""
    lo = float(band[0])
    try:
        e = _metrics.estimate_period(t, x, band=(lo / 2, lo))
    except LearningError:
        return None
    clear = (e.found and e.strength >= SLOWER_HINT["strength"] and e.share >= SLOWER_HINT["share"]
             and e.cycles >= SLOWER_HINT["cycles"])
    return e if clear else None


def slower_than_the_band(t, x, band) -> tuple[str, float | None]:
    """The note a refusal gets when the recording repeats clearly at a period up to twice the
    band's longest (a person lifting both arms every 8 s, below a 0.15 Hz band), and that period;
    ("", None) otherwise. The note names the period and a band that looks for it. (At that band
    rsl learned generated lifts every 7, 7.5 and 8 s in 45 s within 1 %, but for one of the two
    takes of 7.5 s, which it refused.)"""
    e = slower_estimate(t, x, band)
    if e is None:
        return "", None
    lo, hi = (float(b) for b in band)
    wider = f"{lo / 2:g}, {hi:g}"
    return (f"the motion repeats at {e.period:.3g} s ({100 * e.strength:.0f} % alike one period later, "
            f"{e.cycles:.1f} periods), slower than the band's longest period {1 / lo:.3g} s: "
            f"band=({wider}) (--band {wider.replace(' ', '')}) looks for it there"), float(e.period)


#: How far (relative) from the learned period a hand coordinate's repetition counts as being at it.
HAND_PERIOD_TOLERANCE = 0.15


def hand_repetition(cleaning: dict, period: float) -> dict | None:
    """How well the hands of a point recording repeat at ``period`` (s), from the loader's
    ``cleaning["hands"]`` (:attr:`pcpg.cleaning.CleaningReport.hands`): the highest peak of the
    standard autocorrelation of any hand or wrist coordinate relative to its shoulder, over the
    whole cleaned recording, within HAND_PERIOD_TOLERANCE of ``period``.

    Returns ``{"repeat", "coordinate", "lag", "period", "duration_s"}`` (``repeat`` 0 and ``coordinate``
    None when no coordinate peaks near the period), or None when the demonstration holds no such
    figures (an angle table, a recording loaded without cleaning) or none at lags that long (a
    period beyond ``cleaning["hands"]["max_lag_s"]``, 60 s at most).

    A person who demonstrates a rhythm moves the hands in it; the joint angles follow from the
    hands through the retargeting, where an ill-conditioned joint can repeat better or worse than
    the motion did. The measure counts the whole recording, the raise into the rhythm and the
    lowering out of it included, and how much of it one period leaves: a perfect repetition of n
    periods reads 1 - 1/n; a11_s08_e01 (../shared/demos), three waves of both hands between a
    raise and a lowering, reads 0.42."""
    hands = (cleaning or {}).get("hands") or {}
    peaks = hands.get("peaks") or {}
    if not peaks or not period > 0:
        return None
    if period * (1 + HAND_PERIOD_TOLERANCE) > float(hands.get("max_lag_s", np.inf)):
        return None  # slower than the lags the loader kept
    best = {"repeat": 0.0, "coordinate": None, "lag": None, "period": float(period),
            "duration_s": float(hands.get("duration_s", 0.0))}
    for name, found in peaks.items():
        for lag, value in found:
            if abs(lag / period - 1) <= HAND_PERIOD_TOLERANCE and value > best["repeat"]:
                best.update(repeat=float(value), coordinate=name, lag=float(lag))
    return best


def hand_repetition_text(hands: dict) -> str:
    """:func:`hand_repetition`'s figure in words, as the refusal, ``pcpg learn`` and the report give it."""
    where = f"over the whole recording ({float(hands.get('duration_s', 0.0)):.3g} s)"
    if hands.get("coordinate") is None:
        return f"no hand or wrist path relative to its shoulder repeats near the period ({hands['period']:.3g} s) {where}"
    return (f"{100 * float(hands['repeat']):.0f} % of the motion of {hands['coordinate']} (relative to the shoulder) "
            f"recurs one period ({float(hands['lag']):.3g} s) later {where}")


def _weak_hands(hands: dict, period: float, threshold: float, segment=None) -> str:
    kept = ""
    if segment is not None and len(segment) == 2:
        kept = f" of the kept segment ({float(segment[0]):.2f}-{float(segment[1]):.2f} s)"
    return (f"the hands repeat too weakly to be a rhythm: {hand_repetition_text(hands)}, under the "
            f"{100 * threshold:.0f} % a usable rhythm needs (min_hand_repeat={threshold:g}). The joint angles{kept} "
            f"were learned at {period:.3g} s: min_hand_repeat=0 keeps that pattern")


def _reference(channel, x, names) -> int:
    """Index of the reference channel: given by name or index, or the one of largest deviation."""
    if channel is None:
        return int(np.argmax(np.std(x, axis=0)))
    if isinstance(channel, str):
        if channel not in names:
            raise LearningError(f"reference_channel {channel!r} is not one of {names}")
        return names.index(channel)
    if not 0 <= channel < x.shape[1]:
        raise LearningError(f"reference_channel {channel} out of range for {x.shape[1]} channels")
    return int(channel)


def _provenance(method: str, record: dict, source) -> str:
    return json.dumps({"method": method, "options": record, "source": dict(source or {}),
                       "pcpg_version": __version__})


def _learn_pool(t, x, names, mean, scale, ref, opts: PoolOptions, record, progress, source):
    C = x.shape[1]
    n = opts.oscillators
    if opts.initial_frequencies is None:
        w = np.tile(spread_frequencies(n, opts.band), (C, 1))
    else:
        w = np.asarray(opts.initial_frequencies, dtype=float)
        if w.ndim == 1:
            w = np.tile(w, (C, 1))
        if w.shape[0] != C:
            raise LearningError(f"initial_frequencies must have one row for every channel or one row per "
                                f"channel ({C}), got shape {np.shape(opts.initial_frequencies)}")
        n = w.shape[1]
    integrator = resolve_integrator(opts.integrator, float(w.max()), opts.dt)
    check_dt(opts.dt, float(w.max()), integrator)
    record.update(integrator=integrator, oscillators=n, initial_frequencies=w.tolist())

    learner = _core.Learner([n] * C, opts.gains.to_core(), INTEGRATORS[integrator], ref)
    learner.set_normalization(mean, scale)
    learner.set_frequencies(w.reshape(-1))

    def report(done, total):
        if progress is not None:
            progress({"stage": "learn", "round": 0, "simulated": done, "total": total})
        return True

    try:
        h = learner.integrate(t, x, opts.learn_time, opts.dt, opts.record_interval, 0.0, 0.0,
                              report if progress else None, max(1.0, opts.learn_time / 100))
    except ValueError as exc:
        raise LearningError(str(exc)) from None
    pattern = Pattern(_core.make_pattern(learner, names, _provenance("pool", record, source), 0.0))
    channel = np.repeat(np.arange(C), n)
    history = LearnHistory(h.time, h.frequency, h.amplitude, h.phase, h.offset, channel)
    return pattern, history, []


def _learn_rsl(t, x, names, ref, opts: RslOptions, record, progress, source):
    lo, hi = opts.band
    check_dt(opts.dt, 2 * 2 * np.pi * hi, "euler" if opts.integrator == "auto" else opts.integrator)
    o = _core.RslOptions()
    o.band_low, o.band_high = 2 * np.pi * lo, 2 * np.pi * hi
    o.initial_oscillators = opts.initial_oscillators
    o.max_oscillators = opts.max_oscillators
    o.max_rounds = opts.max_rounds
    o.tolerance = opts.tolerance
    o.round_periods = opts.round_periods
    o.dt = opts.dt
    o.integrator = INTEGRATORS["rk4" if opts.integrator == "rk4" else "euler"]
    o.rk4_above_phase_step = AUTO_RK4_ABOVE if opts.integrator == "auto" else float("inf")
    o.gains = opts.gains.to_core()
    o.seed = opts.seed
    o.record_interval = opts.record_interval
    o.reference_channel = -1 if ref is None else int(ref)

    callback = None
    if progress is not None:
        def callback(round_index, done, total, overall):
            progress({"stage": "learn", "round": int(round_index), "simulated": done, "total": total,
                      "overall": overall})
            return True

    out = _core.learn_rsl(t, x, names, o, callback, _provenance("rsl", record, source))
    if out.status == _core.Result.NO_RHYTHM:
        raise NoRhythmError(out.message)
    if out.status != _core.Result.OK:
        raise LearningError(out.message)
    pattern = Pattern(out.pattern)
    # The one round log: written by the core into the pattern's provenance (docs/methods.md).
    records = [dict(r) for r in pattern.provenance["rounds"]]
    return pattern, _stitch_history(out.rounds, x.shape[1]), records


def _stitch_history(rounds, channels) -> LearnHistory:
    """One history over all rounds; a column per oscillator of any round (NaN where absent)."""
    columns = sum(len(r.history_channel) for r in rounds)
    rows = sum(r.history.time.shape[0] for r in rounds)
    out = {k: np.full((rows, columns), np.nan) for k in ("frequency", "amplitude", "phase")}
    offset = np.full((rows, channels), np.nan)
    time = np.zeros(rows)
    channel = np.zeros(columns, dtype=int)
    row = col = 0
    for r in rounds:
        h = r.history
        n, m = h.time.shape[0], len(r.history_channel)
        time[row:row + n] = h.time
        for k in out:
            out[k][row:row + n, col:col + m] = getattr(h, k)
        offset[row:row + n] = h.offset
        channel[col:col + m] = r.history_channel
        row += n
        col += m
    return LearnHistory(time, out["frequency"], out["amplitude"], out["phase"], offset, channel)
