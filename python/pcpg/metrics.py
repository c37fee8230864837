"""``pcpg.metrics``: measures of a demonstration shared by the learner, the loaders, the
baselines and the benchmarks.

:func:`estimate_period` is the period of a recording's rhythm read from the recording itself
(its autocorrelation), computed by the C++ core (``pcpg/metrics.hpp``): the same estimate starts
the first round of repeated suggestion learning, finds the rhythmic segment when a recording is
loaded, and seeds the Fourier baseline. :func:`repeat_error` is how far a recording is from
repeating itself one period later, sample by sample (also the core's): the loader averages it over
a sliding period to find the rhythmic segment, the learner over the whole signal (its periodicity).

:func:`waveform_error` is how well a learned Pattern reproduces one cycle of a recording
(docs/design.md, "Measuring how well a pattern was learned"); the real-recording benchmark judges
every method by it. :func:`cycle_error` is its core, one cycle of a pattern against a reference
cycle given on a phase grid: the tests and the benchmarks on generated signals use it with the
clean signal as the reference.

:func:`cycle_fidelity` judges a Pattern against a recording cycle by cycle, as gait analysis
judges strides (docs/methods.md, "Cycle-by-cycle fidelity"): each of the person's cycles is
located by the pattern's phase, time-normalised and compared with the pattern's cycle, and the
result is set against the person's own cycle-to-cycle variation. Unlike the waveform error, a
drifting tempo does not smear what the pattern is compared with. Computed by the C++ core
(``pcpg::cycle_fidelity``, ``pcpg/fidelity.hpp``); its thresholds are the module constants below,
read from the core's defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _core
from .errors import LearningError
from .options import DEFAULT_BAND_HZ  # the band the period is looked for in by default (Hz)

__all__ = ["CycleFidelity", "PeriodEstimate", "cycle_error", "cycle_fidelity", "estimate_period", "repeat_error",
           "waveform_error"]

# The thresholds of cycle_fidelity: the core's defaults (pcpg::FidelityOptions), defined there only.
_FIDELITY = _core.FidelityOptions()
FIDELITY_BINS: int = _FIDELITY.bins  # phases of a time-normalised cycle
FIDELITY_MAX_CYCLES: int = _FIDELITY.max_cycles  # at most the recording's last this many pattern periods are judged
MIN_CYCLE: float = _FIDELITY.min_cycle  # a cycle lasts at least this many pattern periods ...
MAX_CYCLE: float = _FIDELITY.max_cycle  # ... and at most this many
VARIATION_FLOOR: float = _FIDELITY.variation_floor  # ratio = error / max(variation, this)
STILL_AMPLITUDE: float = _FIDELITY.still_amplitude  # rad (5 degrees): a joint moving less is still
MIN_PERIODICITY: float = _FIDELITY.min_periodicity  # a moving joint repeating this well carries the rhythm
LOST_RATIO: float = _FIDELITY.lost_ratio  # a carrier kept below this share of its amplitude is lost
OVERSHOOT_RATIO: float = _FIDELITY.overshoot_ratio  # a carrier moved beyond this ratio overshoots
INVENTED_FACTOR: float = _FIDELITY.invented_factor  # a still joint moved by this times the person's is invented
MAX_FIDELITY_RATIO: float = _FIDELITY.max_ratio  # faithful: error within this times the person's variation ...
RATIO_CYCLES: int = _FIDELITY.ratio_cycles  # ... judged on recordings of this many cycles or more


@dataclass(frozen=True)
class PeriodEstimate:
    """What :func:`estimate_period` found.

    Attributes
    ----------
    found : bool
        A prominent peak of the combined autocorrelation lies in the band.
    period : float or None
        Seconds (None when not found).
    strength : float
        Combined autocorrelation at the period over the joints that carry it, in [-1, 1]
        (1: the motion repeats exactly one period later).
    share : float
        Share of the motion (variance) that repeats at the period, in [0, 1].
    cycles : float
        Periods the recording holds (duration / period); below 2 the recording is too short.
    duration : float
        Seconds.
    channel_periodicity : ndarray, shape (C,)
        Each channel's own autocorrelation at the period (0 for a constant channel).
    channel_weight : ndarray, shape (C,)
        How much each channel carries the rhythm: share of the motion times its periodicity
        squared, largest 1.
    carrier_channels : tuple of int
        The channels that carry the rhythm (weight >= 0.25), strongest first: the ones the
        learner's messages name.
    lags, acf : ndarray, shape (L,)
        The combined autocorrelation against lag (s), for plots, up to the longest lag examined
        (at most the band's longest period and three quarters of the recording). Also when no
        period is found (the joints then weighted by their motion alone, so the curve shows why);
        empty only when every channel is constant or the recording is too short for the band.
    reason : str
        Why nothing was found ("" when found).
    """

    found: bool
    period: float | None
    strength: float
    share: float
    cycles: float
    duration: float
    channel_periodicity: np.ndarray
    channel_weight: np.ndarray
    carrier_channels: tuple
    lags: np.ndarray
    acf: np.ndarray
    reason: str

    @property
    def frequency_hz(self) -> float | None:
        return None if self.period is None else 1.0 / self.period

    def carriers(self, names) -> list[str]:
        """Names of the channels that carry the rhythm (:attr:`carrier_channels`), strongest first."""
        return [str(names[i]) for i in self.carrier_channels]


def estimate_period(time, signals, band=DEFAULT_BAND_HZ) -> PeriodEstimate:
    """Period of the common rhythm of ``signals`` from their autocorrelation.

    Every moving channel's normalised autocorrelation is weighted by its share of the motion
    times the square of its own periodicity, so the joints that carry the rhythm decide it and a
    joint that drifts or jumps does not veto it. The period is the first prominent peak of that
    combination within ``band`` that reaches 85 % of the highest, refined by a parabola, looked
    for first among lags that leave two periods in the recording. See ``pcpg/metrics.hpp``.

    Parameters
    ----------
    time : array_like, shape (T,)
        Sample times (s), strictly increasing.
    signals : array_like, shape (T,) or (T, C)
    band : (float, float)
        Plausible band of the fundamental (Hz).

    Returns
    -------
    PeriodEstimate

    Raises
    ------
    LearningError
        When the samples are invalid (sizes, non-finite values, times not increasing) or the
        band is not 0 < low < high.
    """
    t = np.ascontiguousarray(time, dtype=float)
    x = np.asarray(signals, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if t.ndim != 1 or x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise LearningError(f"time (shape {t.shape}) and signals (shape {x.shape}) do not match")
    lo, hi = (float(b) for b in band)
    if not (0 < lo < hi and np.isfinite(hi)):
        raise LearningError(f"band must satisfy 0 < low < high (Hz), got {band}")
    options = _core.PeriodOptions()
    options.band_low = 2 * np.pi * lo
    options.band_high = 2 * np.pi * hi
    e = _core.estimate_period(t, np.ascontiguousarray(x), options)
    if not e.found and e.reason and not e.duration and t.size > 1:
        raise LearningError(e.reason)
    acf = np.asarray(e.acf, dtype=float)
    return PeriodEstimate(
        found=bool(e.found),
        period=float(e.period) if e.found else None,
        strength=float(e.strength),
        share=float(e.share),
        cycles=float(e.cycles),
        duration=float(e.duration),
        channel_periodicity=np.asarray(e.channel_periodicity, dtype=float),
        channel_weight=np.asarray(e.channel_weight, dtype=float),
        carrier_channels=tuple(int(c) for c in e.carriers),
        lags=np.arange(acf.size) * float(e.lag_step),
        acf=acf,
        reason=str(e.reason),
    )


def repeat_error(values, lag: int, weight, variance) -> np.ndarray:
    """How far ``values`` (T, C) on a uniform grid are from repeating ``lag`` samples later, per
    sample: ``e[t] = sum_c weight_c (x_c[t + lag] - x_c[t])**2 / (2 sum_c weight_c variance_c)``
    for t < T - lag, computed by the C++ core (``pcpg/metrics.hpp``; the learner's periodicity of
    a signal is 1 - the mean of e with the signal's own variances). About 0 in a steady rhythm,
    about 1 for unrelated motion of the given variances. Empty when ``lag`` is not in [1, T) or
    the weighted variances sum to 0."""
    x = np.ascontiguousarray(values, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    w = np.ascontiguousarray(weight, dtype=float).reshape(-1)
    v = np.ascontiguousarray(variance, dtype=float).reshape(-1)
    if x.ndim != 2 or w.size != x.shape[1] or v.size != x.shape[1]:
        raise LearningError(f"values (shape {x.shape}) need one weight and one variance per channel "
                            f"(got {w.size} and {v.size})")
    return np.asarray(_core.repeat_error(x, int(lag), w, v), dtype=float)


def waveform_error(pattern, time, signals, *, bins: int = 128) -> float:
    """Waveform error of a Pattern against a recording, over one cycle.

    The recording's whole periods (the last ``floor(duration / pattern.period)`` of them) are
    folded at the pattern's period and averaged into one reference cycle on a grid of ``bins``
    phases; the pattern's cycle is compared with it at the best circular shift (one shift for all
    channels, so their relative phases count). The result is the RMS difference over the RMS
    deviation of the reference cycle, summed over channels (so each joint counts by how much it
    moves, in the signals' own units); constant channels are left out. A frequency error does not
    enter it except through the fold: a wrong period smears the reference.

    Parameters
    ----------
    pattern : Pattern
        Its channels are the columns of ``signals``, in order.
    time : array_like, shape (T,)
    signals : array_like, shape (T,) or (T, C)

    Returns
    -------
    float
        0 for a perfect cycle; about 1 for a cycle unrelated to the recording.
    """
    t = np.asarray(time, dtype=float)
    x = np.asarray(signals, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.shape[1] != len(pattern.channel_names):
        raise LearningError(f"the pattern has {len(pattern.channel_names)} channels, the signals {x.shape[1]}")
    T = float(pattern.period)
    cycles = int(np.floor((t[-1] - t[0]) / T + 1e-9))
    if cycles < 1:
        raise LearningError(f"the recording ({t[-1] - t[0]:.3g} s) is shorter than one period ({T:.3g} s)")
    u = (np.arange(bins) + 0.5) / bins
    start = t[-1] - cycles * T
    when = start + (np.arange(cycles)[:, None] + u[None, :]) * T  # (cycles, bins)
    ref = np.stack([np.interp(when, t, x[:, c]).mean(axis=0) for c in range(x.shape[1])], axis=1)  # (bins, C)
    return cycle_error(pattern, ref)


def cycle_error(pattern, reference, channels=None) -> float:
    """One cycle of a Pattern against a reference cycle, at the best circular shift.

    ``reference`` holds the reference at the phases ``2 pi (i + 0.5) / bins``, i = 0 .. bins - 1
    of one period (shape (bins,) or (bins, C)), for the pattern's channels ``channels`` (default:
    all, in order). The pattern's cycle is compared with it at the best circular shift (one
    shift for all channels, found on a grid of 4 bins shifts and refined between the neighbours
    of the best), and the result is the RMS difference over the RMS deviation of the reference,
    summed over channels; constant reference channels are left out. For one channel this is
    RMS(pattern - reference) / std(reference). Computed by the C++ core (``pcpg::cycle_error``,
    ``pcpg/metrics.hpp``), the same function the learner scores its rounds with.
    """
    ref = np.asarray(reference, dtype=float)
    if ref.ndim == 1:
        ref = ref[:, None]
    cols = list(range(len(pattern.channel_names))) if channels is None else [int(c) for c in channels]
    if ref.ndim != 2 or ref.shape[1] != len(cols) or ref.shape[0] < 4:
        raise LearningError(f"the reference cycle must have shape (bins >= 4, {len(cols)}), got {ref.shape}")
    try:
        return float(_core.cycle_error(pattern._core, ref, cols).error)
    except _core.CoreError as exc:
        raise LearningError(f"cycle_error: {exc.detail}") from None


@dataclass(frozen=True)
class CycleFidelity:
    """What :func:`cycle_fidelity` found: the person's N cycles against the pattern's.

    Attributes
    ----------
    error : float
        RMS over the cycles and phases of the difference between each time-normalised cycle and
        the pattern's cycle, over the RMS deviation of the person's cycles, joints counting by
        how much they move: ``sqrt(sum_c mean (X - P)**2 / sum_c sigma_c**2)``. 0 perfect, about
        1 unrelated.
    variation : float
        The same figure for the person's cycles against their own mean aligned cycle (N - 1 in
        the mean): the floor no single cycle can beat. nan with fewer than 2 cycles.
    ratio : float
        ``error / max(variation, VARIATION_FLOOR)``; about 1 for a pattern as good as the person's
        own average cycle; nan with fewer than 2 cycles.
    cycles : int
        N, the cycles judged (at most the last ``FIDELITY_MAX_CYCLES`` pattern periods).
    boundaries : ndarray, shape (N + 1,)
        Cycle starts and the last cycle's end (s, on the recording's clock).
    period : float
        The person's mean period: the boundaries' span over N (s).
    drift : float
        Largest distance of a cycle start from a steady beat at ``period`` (rad).
    cycle_errors : ndarray, shape (N,)
        Each cycle's error, normalised as ``error``.
    channel_error : ndarray, shape (C,)
        Per joint: RMS difference over the RMS deviation of its cycles; nan for a constant joint.
    channel_variation : ndarray, shape (C,)
        Per joint: the person's cycles against their mean, normalised alike (nan for N < 2).
    channel_rms : ndarray, shape (C,)
        Per joint: RMS difference in the signals' own units (rad for joint angles).
    person_amplitude : ndarray, shape (C,)
        The peak-to-peak of the person's mean aligned cycle (``person_cycle``): the cycles are
        aligned one by one, so a drifting tempo does not shrink it, and noise, which every single
        cycle's peak-to-peak holds, averages out.
    pattern_amplitude : ndarray, shape (C,)
        The pattern cycle's peak-to-peak (at the same phases).
    amplitude_ratio : ndarray, shape (C,)
        ``pattern_amplitude / person_amplitude``; nan for a still joint.
    phase_lag : ndarray, shape (C,)
        The pattern's joint relative to the person's mean aligned cycle, rad in (-pi, pi]
        (positive: the pattern is late); nan for a still joint or one the pattern holds still.
    periodicity : ndarray, shape (C,)
        Each joint's normalised autocorrelation one mean period later (0 for a constant joint).
    carriers : tuple of int
        Joints that carry the rhythm: ``person_amplitude >= STILL_AMPLITUDE`` and
        ``periodicity >= MIN_PERIODICITY``.
    lost, overshoot : tuple of int
        Carriers whose amplitude ratio is below ``LOST_RATIO`` / above ``OVERSHOOT_RATIO``.
    invented : tuple of int
        Joints still in the person whose pattern amplitude is at least ``STILL_AMPLITUDE`` and
        more than ``INVENTED_FACTOR`` times the person's.
    person_cycle, pattern_cycle : ndarray, shape (bins, C)
        The mean aligned cycle and the pattern's cycle at the phases ``2 pi (i + 0.5) / bins``.
    channel_names : tuple of str
        The pattern's channel names (the columns).
    """

    error: float
    variation: float
    ratio: float
    cycles: int
    boundaries: np.ndarray
    period: float
    drift: float
    cycle_errors: np.ndarray = field(repr=False)
    channel_error: np.ndarray
    channel_variation: np.ndarray
    channel_rms: np.ndarray
    person_amplitude: np.ndarray
    pattern_amplitude: np.ndarray
    amplitude_ratio: np.ndarray
    phase_lag: np.ndarray
    periodicity: np.ndarray
    carriers: tuple
    lost: tuple
    overshoot: tuple
    invented: tuple
    person_cycle: np.ndarray = field(repr=False)
    pattern_cycle: np.ndarray = field(repr=False)
    channel_names: tuple = ()
    _faithful: bool = field(repr=False, default=False)

    @property
    def faithful(self) -> bool:
        """No joint lost, overshooting or invented and, with ``RATIO_CYCLES`` cycles or more,
        ``ratio <= MAX_FIDELITY_RATIO`` (the core's verdict)."""
        return self._faithful

    def names(self, indices) -> list[str]:
        """Channel names of ``indices`` (e.g. ``fidelity.names(fidelity.lost)``)."""
        return [self.channel_names[i] for i in indices]


def cycle_fidelity(pattern, time, signals, *, bins: int = FIDELITY_BINS) -> CycleFidelity:
    """Judge a Pattern against a recording cycle by cycle, against the person's own variation.

    The recording is cut into its cycles by the pattern's phase as it tracks the person: cycle
    boundaries are placed by dynamic programming (each cycle ``MIN_CYCLE`` to ``MAX_CYCLE``
    pattern periods long, a per-cycle time scale and shift) to minimise the mean squared
    difference between the time-normalised cycles and the pattern's cycle (one phase origin for
    all joints, so their relative phases count), then refined off the candidate grid. Each
    cycle is compared with the pattern's; the person's cycles are compared with their mean.
    Joints count by how much they move; constant joints are left out. At most the recording's
    last ``FIDELITY_MAX_CYCLES`` pattern periods are judged. See docs/methods.md and
    ``pcpg/fidelity.hpp``. Computed by the C++ core.

    Parameters
    ----------
    pattern : Pattern
        Its channels are the columns of ``signals``, in order.
    time : array_like, shape (T,)
        Sample times (s), strictly increasing.
    signals : array_like, shape (T,) or (T, C)
        Joint angles (rad; the amplitude thresholds are in rad).
    bins : int
        Phases of a time-normalised cycle (>= 4).

    Returns
    -------
    CycleFidelity

    Raises
    ------
    LearningError
        When the shapes do not match, the recording holds less than one period of the pattern,
        every joint is constant, or the samples are invalid.
    """
    t = np.ascontiguousarray(time, dtype=float)
    x = np.asarray(signals, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    names = tuple(pattern.channel_names)
    if t.ndim != 1 or x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise LearningError(f"time (shape {t.shape}) and signals (shape {x.shape}) do not match")
    if x.shape[1] != len(names):
        raise LearningError(f"the pattern has {len(names)} channels, the signals {x.shape[1]}")
    options = _core.FidelityOptions()
    options.bins = int(bins)
    try:
        r = _core.cycle_fidelity(pattern._core, t, np.ascontiguousarray(x), options)
    except _core.CoreError as exc:
        raise LearningError(f"cycle_fidelity: {exc.detail}") from None

    def arr(v):
        return np.asarray(v, dtype=float)

    return CycleFidelity(
        error=float(r.error), variation=float(r.variation), ratio=float(r.ratio), cycles=int(r.cycles),
        boundaries=arr(r.boundaries), period=float(r.period), drift=float(r.drift),
        cycle_errors=arr(r.cycle_errors), channel_error=arr(r.channel_error),
        channel_variation=arr(r.channel_variation), channel_rms=arr(r.channel_rms),
        person_amplitude=arr(r.person_amplitude), pattern_amplitude=arr(r.pattern_amplitude),
        amplitude_ratio=arr(r.amplitude_ratio), phase_lag=arr(r.phase_lag), periodicity=arr(r.periodicity),
        carriers=tuple(int(c) for c in r.carriers), lost=tuple(int(c) for c in r.lost),
        overshoot=tuple(int(c) for c in r.overshoot), invented=tuple(int(c) for c in r.invented),
        person_cycle=arr(r.person_cycle), pattern_cycle=arr(r.pattern_cycle), channel_names=names,
        _faithful=bool(r.faithful),
    )
