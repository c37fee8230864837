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

Frequencies are angular (rad/s) throughout, times are in seconds.
"""

from __future__ import annotations

import json
import time as _time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from . import _core
from .errors import LearningError, NoRhythmError
from .pattern import Pattern

__all__ = ["learn", "LearnResult", "LearnHistory", "DEFAULT_BAND_HZ"]

#: Plausible band of the fundamental of human arm rhythms (Hz).
DEFAULT_BAND_HZ = (0.2, 5.0)
_INTEGRATORS = {"euler": _core.Integrator.EULER, "rk4": _core.Integrator.RK4}


@dataclass(frozen=True)
class LearnHistory:
    """Learner state over simulated time (decimated).

    Attributes
    ----------
    time : ndarray, shape (R,)
        Simulated time of each record (s), counted over all rounds.
    frequency, amplitude, phase : ndarray, shape (R, M)
        Per oscillator: frequency (rad/s), amplitude (channel units), phase offset (rad).
        Oscillators that do not exist in a record's round are NaN.
    offset : ndarray, shape (R, C)
        Learned offset per channel (channel units).
    channel : ndarray of int, shape (M,)
        Channel of each oscillator column.
    """

    time: np.ndarray
    frequency: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    channel: np.ndarray


@dataclass(frozen=True)
class LearnResult:
    """What :func:`learn` returns.

    Attributes
    ----------
    pattern : Pattern
        The learned model.
    history : LearnHistory
        Frequencies and amplitudes over simulated time.
    rounds : list of dict
        One record per repeated-suggestion round (empty for ``method="pool"``): oscillators and
        frequencies started and kept, amplitudes, harmonics, fundamental (rad/s), ``error`` (the
        waveform error against the mean of the last five periods, which decides when to stop),
        ``loop_error`` (against the mean of every period of the loop, which chooses the kept
        round, ``best``, on a steady beat), tempo deviation, whether a resampled copy was
        learned, integrator, and the ``decision`` that followed.
    options : dict
        Every option used, defaults included.
    wall_time : float
        Seconds of computation.
    """

    pattern: Pattern
    history: LearnHistory
    rounds: list = field(default_factory=list)
    options: dict = field(default_factory=dict)
    wall_time: float = 0.0

    def __repr__(self) -> str:
        return (f"LearnResult({self.pattern!r}, rounds={len(self.rounds)}, "
                f"wall_time={self.wall_time:.2f} s)")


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
    names = [str(n) for n in names]
    if len(names) != x.shape[1]:
        raise LearningError(f"{len(names)} names given for {x.shape[1]} channels")
    if len(set(names)) != len(names):
        raise LearningError(f"channel names must be unique, got {names}")
    return np.ascontiguousarray(t), np.ascontiguousarray(x), names


AUTO_RK4_ABOVE = 0.05  # rad per step; see learn(integrator=...)


def resolve_integrator(name, w_max, dt):
    """``"auto"`` -> ``"rk4"`` when the fastest oscillator (w_max, rad/s) turns more than
    AUTO_RK4_ABOVE rad per step of dt, else ``"euler"``; other names are returned as given."""
    if name != "auto":
        return name
    return "rk4" if w_max * dt > AUTO_RK4_ABOVE else "euler"


def _check_dt(dt, w_max, integrator):
    if not (np.isfinite(dt) and dt > 0):
        raise LearningError(f"dt must be a finite time > 0 s, got {dt!r}")
    limit = _core.Learner.MAX_PHASE_STEP / w_max  # the core's own bound on |w| dt
    if dt > limit:
        raise LearningError(
            f"dt = {dt} s is too large for the highest frequency {w_max:.1f} rad/s "
            f"({integrator}); use dt <= {limit:.2g} s")


def spread_frequencies(n: int, band_hz=DEFAULT_BAND_HZ) -> np.ndarray:
    """n frequencies (rad/s) spread geometrically over a band given in Hz."""
    lo, hi = (float(b) for b in band_hz)
    if not (0 < lo < hi):
        raise LearningError(f"band must satisfy 0 < low < high (Hz), got {band_hz}")
    if n == 1:
        return np.array([2 * np.pi * np.sqrt(lo * hi)])
    return 2 * np.pi * np.geomspace(lo, hi, n)


#: Bounds of the options that set the size of the work (docs/limits.md lists them with the rest).
LIMITS = dict(dt=(1e-5, 0.05), oscillators=(1, 64), learn_time=(0.0, 1e5), max_rounds=(1, 100),
              round_periods=(1.0, 1e4), seed=(0, 2**32 - 1))


def _number(name, value, lo, hi, integer=False, open_low=False):
    try:
        v = int(value) if integer else float(value)
    except (TypeError, ValueError, OverflowError):
        raise LearningError(f"{name} must be a number, got {value!r}") from None
    if integer and v != value:
        raise LearningError(f"{name} must be a whole number, got {value!r}")
    if (not integer and not np.isfinite(v)) or v > hi or v < lo or (open_low and v <= lo):
        low = f"> {lo:g}" if open_low else f">= {lo:g}"
        high = f"{hi:d}" if integer else f"{hi:g}"
        raise LearningError(f"{name} must be {low} and <= {high}, got {value!r}")
    return v


def _check_options(band, gains, dt, record_interval, seed, oscillators, learn_time, initial_oscillators,
                   max_oscillators, max_rounds, round_periods, tolerance):
    """Checks every option against its bound before any work starts; returns the band as two floats."""
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise LearningError(f"band must be two frequencies (low, high) in Hz, got {band!r}") from None
    if not (0 < lo < hi and np.isfinite(hi)):
        raise LearningError(f"band must satisfy 0 < low < high (Hz), got {band!r}")
    for name, value in (gains or {}).items():
        if isinstance(value, (int, float, np.floating, np.integer)) and not (np.isfinite(value) and value >= 0):
            raise LearningError(f"gain {name} must be finite and >= 0, got {value!r}")
    _number("dt", dt, *LIMITS["dt"])
    _number("record_interval", record_interval, float(dt), 1e4)
    _number("seed", seed, *LIMITS["seed"], integer=True)
    for name, value in (("oscillators", oscillators), ("initial_oscillators", initial_oscillators),
                        ("max_oscillators", max_oscillators)):
        _number(name, value, *LIMITS["oscillators"], integer=True)
    _number("learn_time", learn_time, *LIMITS["learn_time"], open_low=True)
    _number("max_rounds", max_rounds, *LIMITS["max_rounds"], integer=True)
    _number("round_periods", round_periods, *LIMITS["round_periods"])
    _number("tolerance", tolerance, 0.0, 10.0, open_low=True)
    return (lo, hi)



def _names_the_recording(func):
    """A :class:`LearningError` of ``func`` names the recording when ``source`` says which (its
    ``path``), as the loaders' errors do."""
    import functools

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except LearningError as exc:
            source = kwargs.get("source")
            where = source.get("path") if isinstance(source, dict) else None
            if where and not str(exc).startswith(f"{where}: "):
                raise type(exc)(f"{where}: {exc}") from None
            raise

    return wrapper


@_names_the_recording
def learn(
    time,
    signals,
    names: Sequence[str] | None = None,
    *,
    method: str = "rsl",
    oscillators: int = 4,
    initial_frequencies=None,
    learn_time: float = 200.0,
    dt: float = 0.001,
    integrator: str = "rk4",
    band=DEFAULT_BAND_HZ,
    gains: dict | None = None,
    reference_channel: int | str | None = None,
    record_interval: float = 0.1,
    progress: Callable[[dict], object] | None = None,
    source: dict | None = None,
    initial_oscillators: int = 8,
    max_oscillators: int = 16,
    max_rounds: int = 6,
    tolerance: float = 0.05,
    round_periods: float = 100.0,
    seed: int = 0,
    **method_options,
) -> LearnResult:
    """Learn a periodic pattern from sampled signals.

    Parameters
    ----------
    time : array_like, shape (T,)
        Sample times in seconds, strictly increasing (irregular sampling is fine).
    signals : array_like, shape (T,) or (T, C)
        One column per channel (joint), any units.
    names : sequence of str, optional
        Channel names (default ``channel0..``, or ``signal`` for one channel).
    method : {"rsl", "pool", "afs", "fourier"}
        See the module documentation.
    oscillators : int
        Oscillators per channel (``"pool"``).
    initial_frequencies : array_like, optional
        Start frequencies in rad/s, shape (oscillators,) for every channel or (C, oscillators);
        default: spread geometrically over ``band``.
    learn_time : float
        Simulated learning time in seconds (``"pool"``); the recording is replayed as a loop.
    dt : float
        Integration step (s), 1e-5 to 0.05 (:data:`LIMITS` holds every bound checked here;
        docs/limits.md lists them).
    integrator : {"rk4", "auto", "euler"}
        RK4 by default. At |w| dt ~ 0.1 (the sixth harmonic of 3 Hz at 1 ms) Euler's phase error
        detunes the weaker harmonics by ~1e-4, and a detuned oscillator locks with a phase lag
        (six-harmonic signals: waveform error 0.028 against 0.002 with RK4; 5 % noise: 0.016
        against 0.007). Euler is about three times faster. ``"auto"``: RK4 wherever the fastest
        oscillator turns more than 0.05 rad per step (for rsl round by round; the round log
        names the integrator), Euler elsewhere: as fast as Euler on slow joint motion.
    band : (float, float)
        Plausible band of the fundamental in Hz.
    gains : dict, optional
        Learning gains ``gamma, mu, epsilon, eta, tau`` (defaults 8, 1, 0.9, 0.5, 2).
    reference_channel : int or str, optional
        Channel that carries the reference oscillator; default the one of largest deviation.
    record_interval : float
        Simulated seconds between history records (at least ``dt``).
    progress : callable, optional
        Called with a dict ``{"stage", "simulated", "total", ...}`` as learning advances.
    source : dict, optional
        Stored in the pattern's provenance (e.g. the recording's path).
    initial_oscillators, max_oscillators : int
        Oscillators per channel in round 0 (at the harmonics of the recording's period estimate,
        up to the harmonic ceiling) and at most (``"rsl"``); 1 to 64.
    max_rounds : int
        Budget of repeated-suggestion rounds.
    tolerance : float
        Waveform error (RMS over standard deviation) under which the rounds may stop.
    round_periods : float
        Length of each round after the first, in estimated periods.
    seed : int
        Start phases of the round-0 oscillators (0 to 2^32 - 1); learning is deterministic for a
        seed.
    **method_options
        Options of the baselines only (``"afs"``: harmonics, coupling, learning_rate,
        initial_frequency, splice_fraction; ``"fourier"``: period, harmonics, min_periodicity);
        see :mod:`pcpg.baselines`.

    Returns
    -------
    LearnResult
    """
    t, x, names = _as_signal(time, signals, names)
    band = _check_options(band, gains, dt, record_interval, seed, oscillators, learn_time,
                          initial_oscillators, max_oscillators, max_rounds, round_periods, tolerance)
    if integrator not in (*_INTEGRATORS, "auto"):
        raise LearningError(f"integrator must be one of {sorted([*_INTEGRATORS, 'auto'])}, got {integrator!r}")
    g = dict(gamma=8.0, mu=1.0, epsilon=0.9, eta=0.5, tau=2.0)
    if gains:
        unknown = set(gains) - set(g)
        if unknown:
            raise LearningError(f"unknown gains {sorted(unknown)}; known: {sorted(g)}")
        g.update({k: float(v) for k, v in gains.items()})
    C = x.shape[1]
    mean, scale, constant = _core.compute_normalization(t, x)
    if reference_channel is None:
        std = np.std(x, axis=0)
        ref = int(np.argmax(std))
    elif isinstance(reference_channel, str):
        if reference_channel not in names:
            raise LearningError(f"reference_channel {reference_channel!r} is not one of {names}")
        ref = names.index(reference_channel)
    else:
        ref = int(reference_channel)
        if not 0 <= ref < C:
            raise LearningError(f"reference_channel {ref} out of range for {C} channels")

    options = dict(method=method, dt=dt, integrator=integrator, band=list(map(float, band)), gains=g,
                   reference_channel=names[ref], record_interval=record_interval)
    started = _time.perf_counter()
    if method_options and method not in ("afs", "fourier"):
        raise LearningError(f"unknown options {sorted(method_options)} for method {method!r}")
    if method == "pool":
        result = _learn_pool(t, x, names, mean, scale, ref, options, oscillators, initial_frequencies,
                             learn_time, progress, source)
    elif method == "rsl":
        options.update(initial_oscillators=int(initial_oscillators), max_oscillators=int(max_oscillators),
                       max_rounds=int(max_rounds), tolerance=float(tolerance),
                       round_periods=float(round_periods), seed=int(seed))
        if reference_channel is None:
            options["reference_channel"] = None
        result = _learn_rsl(t, x, names, None if reference_channel is None else ref, options, progress, source)
    elif method == "afs":
        from .baselines import learn_afs
        result = learn_afs(t, x, names, mean, scale, ref, options, initial_frequencies, learn_time, progress,
                           source, **method_options)
    elif method == "fourier":
        from .baselines import learn_fourier
        result = learn_fourier(t, x, names, options, progress, source, **method_options)
    else:
        raise LearningError(f"unknown method {method!r}; use 'rsl', 'pool', 'afs' or 'fourier'")
    return LearnResult(result[0], result[1], result[2], options, _time.perf_counter() - started)


def _learn_pool(t, x, names, mean, scale, ref, options, oscillators, initial_frequencies, learn_time,
                progress, source):
    C = x.shape[1]
    n = int(oscillators)
    if n < 1:
        raise LearningError(f"oscillators must be >= 1, got {oscillators}")
    if initial_frequencies is None:
        w = np.tile(spread_frequencies(n, options["band"]), (C, 1))
    else:
        w = np.asarray(initial_frequencies, dtype=float)
        if w.ndim == 1:
            w = np.tile(w, (C, 1))
        if w.shape != (C, n):
            if w.shape[0] == C and w.ndim == 2:
                n = w.shape[1]
            else:
                raise LearningError(f"initial_frequencies must have shape ({n},) or ({C}, {n}), got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise LearningError("initial_frequencies must be finite and > 0 rad/s")
    if not (np.isfinite(learn_time) and learn_time > 0):
        raise LearningError(f"learn_time must be > 0 s, got {learn_time!r}")
    options["integrator"] = resolve_integrator(options["integrator"], float(w.max()), options["dt"])
    _check_dt(options["dt"], float(w.max()), options["integrator"])
    options.update(oscillators=n, learn_time=float(learn_time), initial_frequencies=w.tolist())

    gains = _core.LearningGains(**options["gains"])
    learner = _core.Learner([n] * C, gains, _INTEGRATORS[options["integrator"]], ref)
    learner.set_normalization(mean, scale)
    learner.set_frequencies(w.reshape(-1))

    def report(done, total):
        if progress is not None:
            progress({"stage": "learn", "round": 0, "simulated": done, "total": total})
        return True

    try:
        h = learner.integrate(t, x, float(learn_time), float(options["dt"]), float(options["record_interval"]),
                              0.0, 0.0, report if progress else None, max(1.0, learn_time / 100))
    except ValueError as exc:
        raise LearningError(str(exc)) from None
    provenance = {"method": "pool", "options": options, "source": dict(source or {}),
                  "pcpg_version": _version()}
    pattern = Pattern(_core.make_pattern(learner, names, json.dumps(provenance), 0.0))
    channel = np.repeat(np.arange(C), n)
    history = LearnHistory(h.time, h.frequency, h.amplitude, h.phase, h.offset, channel)
    return pattern, history, []


def _learn_rsl(t, x, names, ref, options, progress, source):
    lo, hi = (float(b) for b in options["band"])
    if not (0 < lo < hi):
        raise LearningError(f"band must satisfy 0 < low < high (Hz), got {options['band']}")
    if options["initial_oscillators"] < 1 or options["max_oscillators"] < options["initial_oscillators"]:
        raise LearningError("need 1 <= initial_oscillators <= max_oscillators")
    if options["max_rounds"] < 1:
        raise LearningError("max_rounds must be >= 1")
    if not options["tolerance"] > 0:
        raise LearningError("tolerance must be > 0")
    _check_dt(options["dt"], 2 * 2 * np.pi * hi, "euler" if options["integrator"] == "auto" else options["integrator"])
    o = _core.RslOptions()
    o.band_low, o.band_high = 2 * np.pi * lo, 2 * np.pi * hi
    o.initial_oscillators = options["initial_oscillators"]
    o.max_oscillators = options["max_oscillators"]
    o.max_rounds = options["max_rounds"]
    o.tolerance = options["tolerance"]
    o.round_periods = options["round_periods"]
    o.dt = float(options["dt"])
    o.integrator = _INTEGRATORS["rk4" if options["integrator"] == "rk4" else "euler"]
    o.rk4_above_phase_step = AUTO_RK4_ABOVE if options["integrator"] == "auto" else float("inf")
    o.gains = _core.LearningGains(**options["gains"])
    o.seed = options["seed"]
    o.record_interval = float(options["record_interval"])
    o.reference_channel = -1 if ref is None else int(ref)

    callback = None
    if progress is not None:
        def callback(round_index, done, total, overall):
            progress({"stage": "learn", "round": int(round_index), "simulated": done, "total": total,
                      "overall": overall})
            return True

    provenance = {"method": "rsl", "options": options, "source": dict(source or {}), "pcpg_version": _version()}
    out = _core.learn_rsl(t, x, names, o, callback, json.dumps(provenance))
    if out.status == _core.Result.NO_RHYTHM:
        raise NoRhythmError(out.message)
    if out.status != _core.Result.OK:
        raise LearningError(out.message)
    pattern = Pattern(out.pattern)
    # The one round log: written by the core into the pattern's provenance (docs/methods.md).
    records = [dict(r) for r in pattern.provenance["rounds"]]
    rounds = out.rounds
    return pattern, _stitch_history(rounds, x.shape[1]), records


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


def _version() -> str:
    from . import __version__
    return __version__
