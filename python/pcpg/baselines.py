"""Baselines to compare repeated suggestion learning with, behind ``pcpg.learn(method=...)``.

``"afs"``
    An adaptive frequency phase oscillator with an adaptive Fourier series in its feedback loop
    (T. Petric, A. Gams, A. J. Ijspeert and L. Zlajpah, "On-line frequency adaptation and movement
    imitation for rhythmic robotic tasks", IJRR 30(14), 2011), run in the C++ core
    (``pcpg._core.AdaptiveFourier``)::

        phi'      = Omega - K e sin(phi)          Omega' = -K e sin(phi)
        e         = y_demo - sum_{k=0..M} (alpha_k cos(k phi) + beta_k sin(k phi))
        alpha_k'  = eta cos(k phi) e              beta_k' = eta sin(k phi) e

    One phase is shared by all channels; the reference channel's error drives it. It is online
    (one sample at a time, like the Hopf pools) and always represents the signal with one
    frequency and M harmonics of it.
``"fourier"``
    An offline least-squares Fourier fit: the period is estimated from the autocorrelation of the
    whole recording (or given, ``period=``), refined by least squares, and every channel is fitted
    with ``harmonics`` harmonics of it. It needs the whole recording at once and no simulated
    learning time: the non-adaptive reference.

Both return the same :class:`~pcpg.pattern.Pattern` as the oscillator methods. Frequencies are in
rad/s, times in s.
"""

from __future__ import annotations

import json
import math

import numpy as np

from . import _core
from .errors import LearningError, NoRhythmError
from ._version import __version__
from .learned import LearnHistory
from .options import DEFAULT_BAND_HZ, INTEGRATORS, AfsOptions, FourierOptions, check_dt, resolve_integrator
from .pattern import Pattern

__all__ = ["estimate_period", "fit_fourier", "learn_afs", "learn_fourier"]

# ---------------------------------------------------------------------------------------------
# AFS
# ---------------------------------------------------------------------------------------------
def _afs_splice_options():
    """The AFS's window: the core's splice (``pcpg::splice_loop``, the learner's) with the AFS's
    own search, lengths within 1 % of n periods, judged by the seam alone (no prior towards n
    periods, no preference for the longer of n and n - 1)."""
    options = _core.SpliceOptions()
    options.range, options.prior_scale, options.coverage_power = 0.01, math.inf, 0.0
    return options


_AFS_SPLICE = _afs_splice_options()


def learn_afs(t, x, names, mean, scale, ref, opts: AfsOptions, record: dict, progress, source):
    """The ``method="afs"`` branch of :func:`pcpg.learn`; returns (pattern, history, rounds).

    ``opts`` (:class:`pcpg.options.AfsOptions`) documents every option; ``record`` (the options as
    plain values) receives what is resolved here and goes into the pattern's provenance.
    """
    C = x.shape[1]
    m = opts.harmonics
    w0 = opts.initial_frequency
    if w0 is None:
        lo, hi = opts.band
        w0 = 2 * np.pi * (1.0 if lo <= 1.0 <= hi else math.sqrt(lo * hi))
    learn_time, split, tail_fraction, dt = opts.learn_time, opts.splice_fraction, opts.tail_fraction, opts.dt
    # the fastest term of the series turns at m w0 (the phase oscillator itself at w0)
    integrator = resolve_integrator(opts.integrator, m * w0, dt)
    check_dt(dt, 2 * w0, integrator)
    record.update(integrator=integrator, initial_frequency=w0)

    core_options = _core.AfsOptions()
    core_options.harmonics, core_options.coupling, core_options.learning_rate = m, opts.coupling, opts.learning_rate
    core_options.integrator, core_options.reference_channel = INTEGRATORS[integrator], int(ref)
    afs = _core.AdaptiveFourier(C, core_options)
    afs.set_normalization(mean, scale)
    afs.set_start(w0, 0.0)
    record_interval = opts.record_interval
    histories = []
    done = 0.0
    full = float(t[-1] - t[0])

    def run(duration, start, length, stage, offset=0.0):
        def report(d, total):
            if progress is not None:
                progress({"stage": "learn", "round": stage, "simulated": d, "total": total, "overall": done + d})
            return True
        try:
            h = afs.integrate(t, x, float(duration), dt, record_interval, start, length if length < full else 0.0,
                              report if progress else None, min(duration, max(1.0, duration / 100)), offset)
        except _core.CoreError as exc:
            raise LearningError(exc.detail) from None
        histories.append(h)
        return h

    # 1. the whole recording as a loop
    h = run(split * learn_time, 0.0, full, 0)
    done = split * learn_time
    loop = [0.0, full]
    if split < 1:
        # 2. a window of whole learned periods with the smallest seam
        tail = h.frequency[h.time >= 0.75 * h.time[-1], 0] if h.time.size else np.array([afs.frequency])
        w_est = float(np.mean(tail)) if tail.size else afs.frequency
        # Spliced only when the recording holds three learned periods: on a shorter one a period
        # learned wrong in stage 1 (0.87 s of a 0.63 s wave on a 2.6 s Kinect take) would be locked
        # into a two-period loop, while the whole recording lets the AFS recover.
        if w_est > 0 and 3 * 2 * np.pi / w_est <= full:
            window = _core.splice_loop(t, x, mean, scale, 2 * np.pi / w_est, (t.size - 1) / full, _AFS_SPLICE)
            if window.found:
                loop = [window.start, window.length]
    # 3. the rest on that loop; over the last tail_fraction the state is averaged (the frequency
    # and the coefficients jitter with noise in the signal; the phase is locked, so the
    # coefficients, which live in the oscillator's phase, average to the waveform)
    rest = learn_time - done
    tail_time = min(rest, tail_fraction * learn_time)
    if rest - tail_time > 0:
        run(rest - tail_time, loop[0], loop[1], 1)
    offset = rest - tail_time
    if tail_time > 0:
        chunk = min(tail_time, max(dt, 0.25))
        n = max(1, int(round(tail_time / chunk)))
        sums = [0.0, np.zeros((C, m + 1)), np.zeros((C, m + 1))]
        freq = []
        for _ in range(n):
            hh = run(tail_time / n, loop[0], loop[1], 2 if split < 1 else 1, offset)
            offset += tail_time / n
            sums[1] += afs.alpha
            sums[2] += afs.beta
            freq.append(hh.frequency[1:, 0] if hh.time.size > 1 else np.array([afs.frequency]))
        w_mean = float(np.mean(np.concatenate(freq)))
        if w_mean > 0:
            afs.set_state(afs.phase, w_mean, sums[1] / n, sums[2] / n)
    record["loop"] = loop
    provenance = {"method": "afs", "options": record, "source": dict(source or {}), "pcpg_version": __version__}
    try:
        core = _core.make_afs_pattern(afs, names, json.dumps(provenance), 0.0)
    except ValueError as exc:
        raise LearningError(f"AFS did not converge: {exc}") from None
    return Pattern(core), _stitch([(h, 0.0) for h in histories], C), []


def _stitch(histories, channels) -> LearnHistory:
    parts = [(h, offset) for h, offset in histories if h.time.size]
    if not parts:
        e = np.zeros((0, channels))
        return LearnHistory(np.zeros(0), e, e, e, e, np.arange(channels))
    # The AFS keeps its own clock; a later part starts with the record the previous one ended with.
    skip = [0] + [1] * (len(parts) - 1)
    time = np.concatenate([h.time[s:] for (h, _), s in zip(parts, skip)])
    cat = {k: np.concatenate([getattr(h, k)[s:] for (h, _), s in zip(parts, skip)])
           for k in ("frequency", "amplitude", "phase", "offset")}
    return LearnHistory(time, cat["frequency"], cat["amplitude"], cat["phase"], cat["offset"], np.arange(channels))


# ---------------------------------------------------------------------------------------------
# Least-squares Fourier fit
# ---------------------------------------------------------------------------------------------
def _design(t, w, harmonics):
    k = np.arange(1, harmonics + 1)
    arg = np.outer(t, k * w)
    return np.hstack([np.ones((t.size, 1)), np.cos(arg), np.sin(arg)])


def _residual(t, z, w, harmonics):
    """Sum of squared residuals of the least-squares fit and its coefficients, shape (2K+1, C).
    Normal equations (the basis is well conditioned over whole periods; an SVD per trial frequency
    would cost 100 times more)."""
    a = _design(t, w, harmonics)
    gram = a.T @ a
    gram[np.diag_indices_from(gram)] += 1e-12 * np.trace(gram) / gram.shape[0]
    coef = np.linalg.solve(gram, a.T @ z)
    r = z - a @ coef
    return float(np.sum(r * r)), coef


def _harmonics_for(w, rate, harmonics):
    nyquist = np.pi * rate  # rad/s
    return int(max(1, min(harmonics, math.floor(0.9 * nyquist / w))))


def estimate_period(time, signals, band=DEFAULT_BAND_HZ, *, min_periodicity: float = 0.3):
    """Period (s) of a recording: the project's estimate, :func:`pcpg.metrics.estimate_period`.

    The same estimate starts repeated suggestion learning: an autocorrelation peak refined by the
    frequency whose least-squares Fourier fit of the whole recording leaves the smallest residual
    (``pcpg/metrics.hpp``). Here it is judged for the Fourier baseline.

    Parameters
    ----------
    time : array_like, shape (T,)
    signals : array_like, shape (T,) or (T, C)
    band : (float, float)
        Plausible band of the fundamental (Hz).

    Returns
    -------
    period : float
        Seconds.
    periodicity : float
        Strength of the estimate (combined autocorrelation at the period; 1: perfectly periodic).

    Raises
    ------
    NoRhythmError
        When nothing repeats, or the repetition is weaker than ``min_periodicity``.
    LearningError
        When the recording holds fewer than two periods of its strongest repetition.
    """
    from .metrics import estimate_period as _estimate

    t = np.asarray(time, dtype=float)
    x = np.asarray(signals, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    keep = np.std(x, axis=0) > 1e-12 * np.maximum(1.0, np.abs(x).max(axis=0))
    if not keep.any():
        raise NoRhythmError("no periodic component found: every channel is constant")
    x = x[:, keep]
    estimate = _estimate(t, x, band)
    if not estimate.found:
        raise NoRhythmError(f"no periodic component found: {estimate.reason}")
    if estimate.cycles < 2:
        raise LearningError(f"the recording ({estimate.duration:.2f} s) holds only {np.floor(estimate.cycles * 100) / 100:.2f} "
                            f"periods of its strongest repetition ({estimate.period:.3g} s); at least two are needed")
    if estimate.strength < min_periodicity:
        raise NoRhythmError(f"no periodic component found: the strongest repetition ({estimate.period:.3g} s) "
                            f"resembles itself one period later by only {100 * max(0.0, estimate.strength):.0f} % "
                            f"(< {100 * min_periodicity:.0f} %)")
    return float(estimate.period), float(estimate.strength)


def fit_fourier(time, signals, period: float, harmonics: int = 10):
    """Least-squares fit of ``harmonics`` harmonics of 2 pi / period to every channel.

    Returns
    -------
    offsets : ndarray, shape (C,)
    components : list of ndarray, shape (K, 3)
        Per channel: harmonic, amplitude, phase (rad) of ``amplitude sin(k w t + phase)``, t from
        the first sample.
    """
    t = np.asarray(time, dtype=float)
    x = np.asarray(signals, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    w = 2 * np.pi / float(period)
    rate = (t.size - 1) / (t[-1] - t[0])
    k = _harmonics_for(w, rate, int(harmonics))
    _, coef = _residual(t - t[0], x, w, k)
    offsets = coef[0]
    comps = []
    for c in range(x.shape[1]):
        a, b = coef[1:k + 1, c], coef[k + 1:, c]
        amp = np.hypot(a, b)
        comps.append(np.column_stack([np.arange(1, k + 1), amp, np.arctan2(a, b)]))
    return offsets, comps


def learn_fourier(t, x, names, opts: FourierOptions, record: dict, progress, source):
    """The ``method="fourier"`` branch of :func:`pcpg.learn`; returns (pattern, history, rounds).

    ``opts`` (:class:`pcpg.options.FourierOptions`): ``period`` (s; estimated with
    :func:`estimate_period` when None), ``harmonics`` (capped at 90 % of the Nyquist frequency),
    ``min_periodicity``; ``record`` receives the period used and goes into the provenance.
    """
    m = opts.harmonics
    periodicity = None
    if opts.period is None:
        if progress is not None:
            progress({"stage": "period", "round": 0, "simulated": 0.0, "total": 1.0})
        period, periodicity = estimate_period(t, x, opts.band, min_periodicity=opts.min_periodicity)
    else:
        period = opts.period
        if period > (t[-1] - t[0]):
            raise LearningError(f"period {period} s is longer than the recording ({t[-1] - t[0]:.2f} s)")
    offsets, comps = fit_fourier(t, x, period, m)
    record.update(period=float(period), periodicity=periodicity, estimated_period=opts.period is None)
    provenance = {"method": "fourier", "options": record, "source": dict(source or {}), "pcpg_version": __version__}
    channels = {n: (float(off), [tuple(row) for row in comp if row[1] > 0])
                for n, off, comp in zip(names, offsets, comps)}
    pattern = Pattern.from_components(2 * np.pi / period, channels, provenance)
    if progress is not None:
        progress({"stage": "fit", "round": 0, "simulated": 1.0, "total": 1.0})
    e = np.zeros((0, x.shape[1]))
    return pattern, LearnHistory(np.zeros(0), e, e, e, e, np.arange(x.shape[1])), []
