"""The options of each learning method of :func:`pcpg.learn`: one frozen dataclass per method.

=================  ==================================================================
``RslOptions``     repeated suggestion learning (``method="rsl"``, the default)
``PoolOptions``    one fixed oscillator pool (``method="pool"``)
``AfsOptions``     the adaptive Fourier series baseline (``method="afs"``)
``FourierOptions`` the offline least-squares Fourier fit baseline (``method="fourier"``)
=================  ==================================================================

Where a method runs in the C++ core, its defaults are read from the core's own option structs
(``pcpg::RslOptions``, ``pcpg::AfsOptions``, ``pcpg::LearningGains``), so there is one source of
every default; ``pcpg learn --help`` is generated from these classes. Every value is checked
when the object is made, so a wrong option fails before any work starts, with its name::

    pcpg.learn(demo, options=pcpg.RslOptions(max_rounds=3))
    pcpg.learn(demo, method="fourier", options={"period": 0.8})   # a dict is checked the same way

An option of another method is an error, not ignored. Frequencies are in rad/s, bands in Hz,
times in s.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping

import numpy as np

from . import _core
from .errors import LearningError

__all__ = ["Gains", "RslOptions", "PoolOptions", "AfsOptions", "FourierOptions", "OPTIONS", "resolve_options",
           "DEFAULT_BAND_HZ", "LIMITS", "INTEGRATORS", "MIN_HAND_REPEAT"]

_RSL = _core.RslOptions()
_AFS = _core.AfsOptions()
_GAINS = _core.LearningGains()

#: Plausible band of the fundamental of human arm rhythms (Hz): the core's RSL default.
DEFAULT_BAND_HZ = (round(_RSL.band_low / (2 * math.pi), 12), round(_RSL.band_high / (2 * math.pi), 12))
#: A point recording's hands must repeat at least this well (:func:`pcpg.learning.hand_repetition`)
#: for rsl and the Fourier fit to learn it: the line the shared reference data draw, with the same
#: measure, between a take to learn and one without a usable rhythm.
MIN_HAND_REPEAT = 0.45
_HAND_HELP = ("a point recording's hands must repeat at least this well at the learned period, over the whole "
              "cleaned recording: the standard autocorrelation of the best hand (or wrist) coordinate relative "
              "to its shoulder, which counts the motion that does not repeat; 0 to 1, 0: not checked")


def _check_min_hand_repeat(options) -> None:
    _number("min_hand_repeat", options.min_hand_repeat, 0.0, 1.0)
    _set(options, "min_hand_repeat", float(options.min_hand_repeat))


_TRIM_HELP = ("learn only the rhythmic part of sampled signals: the rest, raise and lowering before and after "
              "the rhythm are cut as pcpg.load_demonstration's trim cuts them (pcpg.learning.rhythmic_segment; "
              "the kept part is reported as the result's options['segment']); a Demonstration from the loader "
              "is not trimmed again, the loader's trim decided; False: learn every sample")


def _check_trim(options) -> None:
    if not isinstance(options.trim, (bool, np.bool_)):
        raise LearningError(f"trim must be True or False, got {options.trim!r}")
    _set(options, "trim", bool(options.trim))


#: Integrators by name.
INTEGRATORS = {"euler": _core.Integrator.EULER, "rk4": _core.Integrator.RK4}
_INTEGRATOR_NAMES = {v: k for k, v in INTEGRATORS.items()}
#: Bounds of the options that set the size of the work (docs/limits.md lists them with the rest).
LIMITS = dict(dt=(1e-5, 0.05), oscillators=(1, 64), learn_time=(0.0, 1e5), max_rounds=(1, 100),
              round_periods=(1.0, 1e4), seed=(0, 2**32 - 1))


def _option(default, help: str, cli: str | None = None, metavar: str | None = None):
    """A field with its documentation; ``cli`` is how ``pcpg learn`` parses it (None: Python only)."""
    return field(default=default, metadata={"help": help, "cli": cli, "metavar": metavar})


# ---------------------------------------------------------------------------------------------
# checks
# ---------------------------------------------------------------------------------------------
def _number(name, value, lo, hi, integer=False, open_low=False):
    if isinstance(value, bool):
        raise LearningError(f"{name} must be a number, got {value!r}")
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


def _band(value):
    try:
        lo, hi = (float(b) for b in value)
    except (TypeError, ValueError):
        raise LearningError(f"band must be two frequencies (low, high) in Hz, got {value!r}") from None
    if not (0 < lo < hi and np.isfinite(hi)):
        raise LearningError(f"band must satisfy 0 < low < high (Hz), got {value!r}")
    return (lo, hi)


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


@dataclass(frozen=True, kw_only=True)
class Gains:
    """Learning gains of the Hopf oscillator pools (pcpg::LearningGains; the defaults are the core's)."""

    gamma: float = _GAINS.gamma  #: radial attraction of the limit cycle (1/s)
    mu: float = _GAINS.mu  #: squared radius of the limit cycle
    epsilon: float = _GAINS.epsilon  #: coupling of the error into x and into the frequency
    eta: float = _GAINS.eta  #: learning rate of amplitudes and offset (1/s)
    tau: float = _GAINS.tau  #: phase coupling to the reference oscillator (1/s)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise LearningError(f"gain {f.name} must be a number, got {value!r}") from None
            if not (np.isfinite(v) and v >= 0):
                raise LearningError(f"gain {f.name} must be finite and >= 0, got {value!r}")
            _set(self, f.name, v)

    @classmethod
    def coerce(cls, value) -> "Gains":
        if isinstance(value, Gains):
            return value
        if value is None:
            return cls()
        if not isinstance(value, Mapping):
            raise LearningError(f"gains must be a Gains or a dict of {_names(cls)}, got {value!r}")
        unknown = sorted(set(value) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise LearningError(f"unknown gains {unknown}; known: {_names(cls)}")
        return cls(**value)

    def to_core(self):
        return _core.LearningGains(**dataclasses.asdict(self))


def _names(cls) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


# ---------------------------------------------------------------------------------------------
# the methods
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class _Options:
    method: ClassVar[str] = ""
    band: tuple = _option(DEFAULT_BAND_HZ, "plausible band of the fundamental in Hz", "band", "LOW,HIGH")

    def __post_init__(self):
        _set(self, "band", _band(self.band))
        self._check()

    def _check(self):  # pragma: no cover - every method overrides it
        pass

    def to_dict(self) -> dict:
        """The options as plain values (JSON), as the pattern's provenance stores them."""
        out = {"method": self.method}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, Gains):
                v = dataclasses.asdict(v)
            elif isinstance(v, tuple):
                v = [list(r) if isinstance(r, tuple) else r for r in v]
            out[f.name] = v
        return out


@dataclass(frozen=True, kw_only=True)
class _Oscillators(_Options):
    """Options of every method that integrates oscillators."""

    dt: float = _option(_RSL.dt, "integration step (s), 1e-5 to 0.05", "float", "S")
    integrator: str = _option(
        _INTEGRATOR_NAMES[_RSL.integrator],
        "rk4: accurate on fast harmonics (at |w| dt ~ 0.1 Euler's phase error detunes weak harmonics, "
        "which then lock with a phase lag); auto: RK4 wherever the fastest oscillator turns more than "
        "0.05 rad per step, Euler elsewhere (about three times faster on joint motion); euler",
        "integrator")
    reference_channel: int | str | None = _option(
        None, "channel (name or index) of the reference oscillator; default chosen from the data "
              "(rsl: by the core; pool, afs: the channel of largest deviation)", "str", "JOINT")
    record_interval: float = _option(_RSL.record_interval, "simulated s between history records (>= dt)",
                                     "float", "S")

    def _check(self):
        _number("dt", self.dt, *LIMITS["dt"])
        _set(self, "dt", float(self.dt))
        _number("record_interval", self.record_interval, self.dt, 1e4)
        _set(self, "record_interval", float(self.record_interval))
        if self.integrator not in (*INTEGRATORS, "auto"):
            raise LearningError(f"integrator must be one of {sorted([*INTEGRATORS, 'auto'])}, got {self.integrator!r}")
        r = self.reference_channel
        if r is not None and not isinstance(r, str):
            _number("reference_channel", r, 0, 10**6, integer=True)
            _set(self, "reference_channel", int(r))


@dataclass(frozen=True, kw_only=True)
class RslOptions(_Oscillators):
    """Options of repeated suggestion learning (``method="rsl"``); defaults: the core's
    ``pcpg::RslOptions``."""

    method: ClassVar[str] = "rsl"
    initial_oscillators: int = _option(
        _RSL.initial_oscillators, "oscillators per channel in round 0 (at the harmonics of the recording's "
                                  "period estimate, up to the harmonic ceiling); 1 to 64", "int", "N")
    max_oscillators: int = _option(_RSL.max_oscillators, "oscillators per channel at most; 1 to 64", "int", "N")
    max_rounds: int = _option(_RSL.max_rounds, "budget of repeated-suggestion rounds (each learns for about "
                                               "round_periods periods); 1 to 100; once they stop, one final "
                                               "round learns the recording's last whole periods", "int", "N")
    tolerance: float = _option(_RSL.tolerance, "waveform error (RMS over standard deviation) under which the "
                                               "rounds may stop", "float", "X")
    round_periods: float = _option(_RSL.round_periods, "length of each round after the first, in estimated periods",
                                   "float", "N")
    seed: int = _option(_RSL.seed, "start phases of the round-0 oscillators (0 to 2^32 - 1); learning is "
                                   "deterministic for a seed", "int", "N")
    gains: Gains = _option(Gains(), "learning gains (a Gains or a dict of gamma, mu, epsilon, eta, tau)")
    min_hand_repeat: float = _option(MIN_HAND_REPEAT, _HAND_HELP, "float", "X")
    trim: bool = _option(True, _TRIM_HELP)

    def _check(self):
        super()._check()
        _set(self, "gains", Gains.coerce(self.gains))
        _check_min_hand_repeat(self)
        _check_trim(self)
        for name in ("initial_oscillators", "max_oscillators"):
            _number(name, getattr(self, name), *LIMITS["oscillators"], integer=True)
        if self.max_oscillators < self.initial_oscillators:
            raise LearningError(f"max_oscillators ({self.max_oscillators}) must be >= initial_oscillators "
                                f"({self.initial_oscillators})")
        _number("max_rounds", self.max_rounds, *LIMITS["max_rounds"], integer=True)
        _number("round_periods", self.round_periods, *LIMITS["round_periods"])
        _number("tolerance", self.tolerance, 0.0, 10.0, open_low=True)
        _number("seed", self.seed, *LIMITS["seed"], integer=True)
        for name in ("initial_oscillators", "max_oscillators", "max_rounds", "seed"):
            _set(self, name, int(getattr(self, name)))
        for name in ("tolerance", "round_periods"):
            _set(self, name, float(getattr(self, name)))


@dataclass(frozen=True, kw_only=True)
class PoolOptions(_Oscillators):
    """Options of one fixed oscillator pool per channel (``method="pool"``, Righetti & Ijspeert 2006)."""

    method: ClassVar[str] = "pool"
    oscillators: int = _option(4, "oscillators per channel; 1 to 64", "int", "N")
    initial_frequencies: tuple | None = _option(
        None, "start frequencies in rad/s, one per oscillator for every channel or one row per channel; "
              "default: spread geometrically over band")
    learn_time: float = _option(200.0, "simulated learning time in s; the recording is replayed as a loop",
                                "float", "S")
    gains: Gains = _option(Gains(), "learning gains (a Gains or a dict of gamma, mu, epsilon, eta, tau)")

    def _check(self):
        super()._check()
        _set(self, "gains", Gains.coerce(self.gains))
        _number("oscillators", self.oscillators, *LIMITS["oscillators"], integer=True)
        _set(self, "oscillators", int(self.oscillators))
        _number("learn_time", self.learn_time, *LIMITS["learn_time"], open_low=True)
        _set(self, "learn_time", float(self.learn_time))
        if self.initial_frequencies is not None:
            w = np.asarray(self.initial_frequencies, dtype=float)
            if w.ndim not in (1, 2) or w.size == 0:
                raise LearningError(f"initial_frequencies must be one row or one row per channel, got shape {w.shape}")
            if not np.all(np.isfinite(w)) or np.any(w <= 0):
                raise LearningError("initial_frequencies must be finite and > 0 rad/s")
            _set(self, "initial_frequencies",
                 tuple(map(float, w)) if w.ndim == 1 else tuple(tuple(map(float, r)) for r in w))


@dataclass(frozen=True, kw_only=True)
class AfsOptions(_Oscillators):
    """Options of the adaptive Fourier series baseline (``method="afs"``, Petric et al. 2011); the
    defaults of harmonics, coupling and learning_rate are the core's ``pcpg::AfsOptions``."""

    method: ClassVar[str] = "afs"
    harmonics: int = _option(_AFS.harmonics, "harmonics of the series (afs) or of the fit (fourier)", "int", "N")
    coupling: float = _option(_AFS.coupling, "K, the coupling of the error into phase and frequency", "float", "K")
    learning_rate: float = _option(_AFS.learning_rate, "eta, the learning rate of the coefficients (1/s)",
                                   "float", "ETA")
    initial_frequency: float | None = _option(
        None, "Omega at the start (rad/s); default 1 Hz, the tempo of a wave or a step (the geometric "
              "middle of band when band excludes it)", "float", "RAD_S")
    splice_fraction: float = _option(
        0.4, "the recording is replayed whole for this fraction of learn_time, then over a window of a whole "
             "number of the learned periods with the smallest seam; 1 keeps the whole recording", "float", "F")
    tail_fraction: float = _option(
        0.2, "the pattern is built from the state averaged over this last fraction of learn_time (0: the final "
             "state; at most the part after the splice)", "float", "F")
    learn_time: float = _option(200.0, "simulated learning time in s; the recording is replayed as a loop",
                                "float", "S")

    def _check(self):
        super()._check()
        _number("harmonics", self.harmonics, 1, 1000, integer=True)
        _set(self, "harmonics", int(self.harmonics))
        for name in ("coupling", "learning_rate"):
            _number(name, getattr(self, name), 0.0, 1e6)
            _set(self, name, float(getattr(self, name)))
        if self.initial_frequency is not None:
            _number("initial_frequency (rad/s)", self.initial_frequency, 0.0, 1e6, open_low=True)
            _set(self, "initial_frequency", float(self.initial_frequency))
        _number("splice_fraction", self.splice_fraction, 0.0, 1.0, open_low=True)
        tail = _number("tail_fraction", self.tail_fraction, 0.0, 1.0)
        if tail >= 1:
            raise LearningError(f"tail_fraction must lie in [0, 1), got {self.tail_fraction!r}")
        _number("learn_time", self.learn_time, *LIMITS["learn_time"], open_low=True)
        for name in ("splice_fraction", "tail_fraction", "learn_time"):
            _set(self, name, float(getattr(self, name)))


@dataclass(frozen=True, kw_only=True)
class FourierOptions(_Options):
    """Options of the offline least-squares Fourier fit baseline (``method="fourier"``)."""

    method: ClassVar[str] = "fourier"
    period: float | None = _option(None, "period (s); default estimated from the autocorrelation", "float", "S")
    harmonics: int = _option(10, "harmonics of the series (afs) or of the fit (fourier)", "int", "N")
    min_periodicity: float = _option(
        _RSL.min_periodicity, "an estimated period must repeat at least this well (0 to 1)", "float", "X")
    min_hand_repeat: float = _option(MIN_HAND_REPEAT, _HAND_HELP, "float", "X")
    trim: bool = _option(True, _TRIM_HELP)

    def _check(self):
        _check_min_hand_repeat(self)
        _check_trim(self)
        _number("harmonics", self.harmonics, 1, 1000, integer=True)
        _set(self, "harmonics", int(self.harmonics))
        if self.period is not None:
            _number("period", self.period, 0.0, 1e6, open_low=True)
            _set(self, "period", float(self.period))
        _number("min_periodicity", self.min_periodicity, 0.0, 1.0)
        _set(self, "min_periodicity", float(self.min_periodicity))


#: The options class of each method, in the order the CLI lists them.
OPTIONS: dict[str, type] = {c.method: c for c in (RslOptions, PoolOptions, AfsOptions, FourierOptions)}


def owners(name: str) -> list[str]:
    """The methods that have an option ``name``."""
    return [m for m, cls in OPTIONS.items() if name in _names(cls)]


def resolve_options(method: str | None, options: Any) -> "_Options":
    """The options object of ``method`` from ``options``: None (the defaults), an options object, or
    a dict of option names (checked like keyword arguments of the method's class). ``method`` None:
    the method of an options object, else ``"rsl"``."""
    if isinstance(options, _Options):
        if method is not None and method != options.method:
            use = OPTIONS[method].__name__ if method in OPTIONS else "the options of a known method"
            raise LearningError(f"method {method!r} was given {type(options).__name__}, the options of "
                                f"method {options.method!r}; use {use}")
        return options
    method = "rsl" if method is None else method
    if method not in OPTIONS:
        raise LearningError(f"unknown method {method!r}; use one of {', '.join(repr(m) for m in OPTIONS)}")
    cls = OPTIONS[method]
    if options is None:
        return cls()
    if not isinstance(options, Mapping):
        raise LearningError(f"options must be a {cls.__name__} or a dict, got {type(options).__name__}")
    known = _names(cls)
    for name in options:
        if name in known:
            continue
        elsewhere = owners(name)
        if elsewhere:
            raise LearningError(f"{name} is an option of method {' and '.join(repr(m) for m in elsewhere)}, "
                                f"not of {method!r}; the options of {method!r}: {', '.join(known)}")
        close = difflib.get_close_matches(str(name), known, n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise LearningError(f"unknown option {name!r} for method {method!r}{hint}; its options: {', '.join(known)}")
    return cls(**options)


def resolve_integrator(name: str, w_max: float, dt: float) -> str:
    """``"auto"`` -> ``"rk4"`` when the fastest oscillator (w_max, rad/s) turns more than
    AUTO_RK4_ABOVE rad per step of dt, else ``"euler"``; other names are returned as given."""
    if name != "auto":
        return name
    return "rk4" if w_max * dt > AUTO_RK4_ABOVE else "euler"


AUTO_RK4_ABOVE = 0.05  # rad per step; see the integrator option


def check_dt(dt: float, w_max: float, integrator: str) -> None:
    """dt must keep the fastest oscillator under the core's bound on |w| dt."""
    limit = _core.Learner.MAX_PHASE_STEP / w_max
    if dt > limit:
        raise LearningError(
            f"dt = {dt} s is too large for the highest frequency {w_max:.1f} rad/s "
            f"({integrator}); use dt <= {limit:.2g} s")
