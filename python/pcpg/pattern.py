"""The learned :class:`Pattern` and its real-time playback, :class:`PatternGenerator`.

Both are thin Python faces of the C++ core (``pcpg._core``): the file format, the evaluation and
the generator dynamics exist once, in C++, and Python and C++ programs read the same files.

A pattern describes every channel (joint) as a Fourier series in the phase ``phi`` of one shared
reference oscillator::

    Q_c(phi) = offset_c + sum_j amplitude_j * sin(harmonic_j * phi + phase_j)

and ``phi`` advances at the fundamental frequency ``w_0`` (rad/s).
"""

from __future__ import annotations

import contextlib
import json
import math
import numbers
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, NamedTuple, Sequence

import numpy as np

from . import _core
from .errors import OptionError, PatternError, PatternFileError, one_line

__all__ = ["Pattern", "PatternGenerator", "Trajectory", "Component", "Components", "MAX_PATTERN_BYTES"]

#: Most values one call returns: :meth:`PatternGenerator.run` records steps x (3 channels + 2),
#: :meth:`Pattern.evaluate` phases x channels (2 GiB of doubles). A longer request is refused
#: before anything is allocated (run in chunks, evaluate in slices).
MAX_OUTPUT_VALUES = 2**28
MAX_RUN_VALUES = MAX_OUTPUT_VALUES

#: Largest pattern file :meth:`Pattern.load` reads, in bytes (64 MiB; a learned pattern is a few kB).
MAX_PATTERN_BYTES = 64 * 1024 * 1024

#: Deepest nesting of a pattern's provenance (the core's limit, which every pattern file obeys).
MAX_JSON_DEPTH = 512


_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


def _json_depth(text: str) -> int:
    """How deeply the arrays and objects of the JSON ``text`` nest (counted without recursion, so
    that any depth can be measured)."""
    if "[" not in text and "{" not in text:
        return 0
    codes = np.frombuffer(_JSON_STRING.sub('""', text).encode("utf-8"), dtype=np.uint8)
    step = np.zeros(codes.size, dtype=np.int64)
    step[(codes == ord("[")) | (codes == ord("{"))] = 1
    step[(codes == ord("]")) | (codes == ord("}"))] = -1
    return int(np.cumsum(step).max(initial=0))


def _check_provenance(text: str) -> None:
    """PatternError when a provenance nests deeper than :data:`MAX_JSON_DEPTH` (the pattern
    file's limit; Python would need that many levels of recursion to read it back)."""
    depth = _json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise PatternError(f"provenance: nested {depth:,} levels deep; a pattern's provenance nests at most "
                           f"{MAX_JSON_DEPTH} levels")


def _channel_name(name) -> str:
    """A channel name as the core stores it: non-empty text that can be written as UTF-8."""
    name = str(name)
    if not name:
        raise ValueError("a channel name is empty")
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise ValueError(f"channel name {name!r} is not valid Unicode text (a lone surrogate); "
                         "a pattern file writes its names as UTF-8") from None
    return name


class Pattern:
    """Immutable learned model: fundamental frequency and per-channel Fourier components.

    Build one with :func:`pcpg.learn`, :meth:`Pattern.load` or :meth:`Pattern.from_components`.
    """

    __slots__ = ("_core", "_names", "_offsets", "_components", "_provenance")

    def __init__(self, core: _core.Pattern):
        if not isinstance(core, _core.Pattern):
            raise TypeError("use Pattern.from_components, Pattern.load or pcpg.learn to make a Pattern")
        _check_provenance(core.provenance)
        self._core = core
        chans = [core.channel(i) for i in range(core.channels)]
        self._names = tuple(c[0] for c in chans)
        self._offsets = np.array([c[1] for c in chans], dtype=float)
        self._offsets.flags.writeable = False
        self._components = tuple(c[2] for c in chans)
        for c in self._components:
            c.flags.writeable = False
        self._provenance = None

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_components(
        cls,
        fundamental: float,
        channels: Mapping[str, tuple[float, Sequence[Sequence[float]]]],
        provenance: Mapping | None = None,
    ) -> "Pattern":
        """Make a pattern from ``{name: (offset, [(harmonic, amplitude, phase), ...])}``.

        Parameters
        ----------
        fundamental : float
            Frequency of the reference oscillator, rad/s (> 0).
        channels : mapping
            Channel name -> (offset, components); harmonics are integers >= 1, amplitudes >= 0,
            phases in rad.
        provenance : mapping, optional
            JSON-serialisable description of where the pattern comes from.
        """
        try:
            items = []
            for name, (offset, comps) in channels.items():
                items.append((_channel_name(name), float(offset), [tuple(float(v) for v in k) for k in comps]))
            try:
                text = json.dumps(dict(provenance or {}), allow_nan=False)
            except RecursionError:
                raise ValueError(f"provenance: nested deeper than Python can write as JSON; a pattern's "
                                 f"provenance nests at most {MAX_JSON_DEPTH} levels") from None
            _check_provenance(text)
            core = _core.Pattern(float(fundamental), items, text)
        except (ValueError, TypeError, AttributeError, OverflowError) as exc:
            raise PatternError(f"invalid pattern: {one_line(exc, type(exc).__name__)}") from None
        return cls(core)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Pattern":
        """Read a pattern file; :class:`~pcpg.errors.PatternFileError` names the file and field."""
        from ._files import check_input_file, input_path

        path = input_path(path, "Pattern.load")
        if not os.path.exists(path):
            raise PatternFileError(f"{path}: no such pattern file")
        # a FIFO would block and /dev/zero read until memory runs out: regular files of a bounded size
        check_input_file(path, "pattern", max_bytes=MAX_PATTERN_BYTES, error=PatternFileError)
        try:
            return cls(_core.Pattern.load(path))
        except PatternError as exc:  # a provenance nested too deeply (kept as text by the core)
            raise PatternFileError(f"{path}: {exc}") from None
        except _core.CoreError as exc:
            kind = file_kind(path)  # a recording or an inspect --json given as a pattern: say so
            if kind is not None:
                raise PatternFileError(f"{path}: {kind}") from None
            raise PatternFileError(_version_message(exc.detail, path)) from None

    @classmethod
    def from_json(cls, text: str) -> "Pattern":
        """Parse the JSON text of a pattern file."""
        if isinstance(text, (bytes, bytearray)):
            try:
                text = bytes(text).decode("utf-8")
            except UnicodeDecodeError:
                raise PatternFileError("pattern: not UTF-8 text") from None
        if not isinstance(text, str):
            raise PatternFileError(f"pattern: expected the JSON text of a pattern file, got {type(text).__name__}")
        try:
            return cls(_core.Pattern.from_json(text))
        except PatternError as exc:
            raise PatternFileError(f"pattern: {exc}") from None
        except ValueError as exc:
            raise PatternFileError(_version_message(str(exc), None, text)) from None

    def save(self, path: str | os.PathLike) -> Path:
        """Write the pattern file atomically (nothing half-written on failure); returns the path.

        Raises :class:`~pcpg.errors.OutputFileError` when ``path`` is a device, a symbolic link,
        a FIFO or a directory (it is never replaced), its folder is missing or the disk is full.
        """
        from . import _files

        return _files.write_text(Path(path), self.to_json() + "\n")

    def to_json(self, indent: int = 2) -> str:
        return self._core.to_json(indent)

    # -- the model ----------------------------------------------------------------------
    @property
    def fundamental(self) -> float:
        """Fundamental frequency w_0 in rad/s."""
        return self._core.fundamental

    @property
    def period(self) -> float:
        """Period 2 pi / w_0 in seconds."""
        return self._core.period

    @property
    def frequency_hz(self) -> float:
        return self._core.fundamental / (2.0 * np.pi)

    @property
    def channel_names(self) -> tuple[str, ...]:
        return self._names

    @property
    def n_channels(self) -> int:
        return len(self._names)

    @property
    def offsets(self) -> np.ndarray:
        """Offsets, shape (C,)."""
        return self._offsets

    def components(self, channel: int | str) -> np.ndarray:
        """Components of a channel (index or name), shape (K, 3): harmonic, amplitude, phase.

        An array (slice it, transpose it, compute with it); iterated row by row it gives
        :class:`Component` tuples whose harmonic is an ``int``:
        ``for k, amplitude, phase in pattern.components("LElbowRoll")``."""
        rows = self._components[self._index(channel)].view(Components)
        rows._rows = True
        return rows

    def amplitudes(self, channel: int | str) -> np.ndarray:
        """Amplitude per harmonic 1..max_harmonic for a channel, shape (max_harmonic,)."""
        out = np.zeros(max(1, self.max_harmonic))
        for k, a, _ in self.components(channel):
            out[int(k) - 1] = a
        return out

    @property
    def max_harmonic(self) -> int:
        return self._core.max_harmonic

    @property
    def provenance(self) -> dict:
        """Where the pattern comes from: source, options, learning log (a fresh dict)."""
        return json.loads(self._core.provenance)

    def evaluate(self, phase) -> np.ndarray:
        """Q(phi) for phases in rad; shape ``np.shape(phase) + (C,)``.

        Raises :class:`~pcpg.errors.PatternError` for a phase that is not finite and for more
        than :data:`MAX_OUTPUT_VALUES` values in all (evaluate in slices); ``TypeError`` when
        ``phase`` is not numbers."""
        return self._evaluate(phase, "phase")

    def _evaluate(self, phase, what: str) -> np.ndarray:
        try:
            phase = np.asarray(phase, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{what} must be numbers (a number or an array of them): {one_line(exc)}") from None
        self._check_size(phase.size, what)
        finite = np.isfinite(phase)
        if not finite.all():
            where = np.unravel_index(int(np.argmin(finite)), phase.shape) if phase.ndim else ()
            at = f" at index {tuple(int(i) for i in where) if len(where) != 1 else int(where[0])}" if where else ""
            raise PatternError(f"{what}{at} is {float(phase[where]) if where else float(phase)!r}: "
                               "it must be finite (rad)")
        flat = np.ascontiguousarray(phase.reshape(-1))
        return self._core.evaluate(flat).reshape(phase.shape + (self.n_channels,))

    def sample(self, times, phase0: float = 0.0) -> np.ndarray:
        """Q at times t (s) for phi = phase0 + w_0 t; shape ``np.shape(times) + (C,)``
        (errors as :meth:`evaluate`'s, naming ``times``)."""
        try:
            times = np.asarray(times, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"times must be numbers (a number or an array of them): {one_line(exc)}") from None
        self._check_size(times.size, "times")  # before the phases are computed
        with np.errstate(over="ignore", invalid="ignore"):
            return self._evaluate(phase0 + self.fundamental * times, "times (as phases)")

    def _check_size(self, n: int, what: str) -> None:
        """PatternError when ``n`` phases would return more than :data:`MAX_OUTPUT_VALUES` values
        (checked before the input is copied and the core's output allocated)."""
        values = n * self.n_channels
        if values > MAX_OUTPUT_VALUES:
            raise PatternError(f"{what}: {n:,} values x {self.n_channels} channels would return "
                               f"{values * 8 / 2**30:.1f} GiB; at most {MAX_OUTPUT_VALUES * 8 / 2**30:.0f} GiB "
                               "per call: evaluate in slices")

    def _index(self, channel: int | str) -> int:
        """The index of a channel given by name or index; PatternError naming it when there is
        no such channel, TypeError when ``channel`` is neither a str nor an integer."""
        if isinstance(channel, str):
            try:
                return self._names.index(channel)
            except ValueError:
                raise PatternError(f"channel {channel!r}: no such channel; channels: {', '.join(self._names)}") from None
        if isinstance(channel, (bool, np.bool_)) or not isinstance(channel, numbers.Integral):
            raise TypeError(f"channel must be a name (str) or an index (int), got {type(channel).__name__}")
        if not -self.n_channels <= channel < self.n_channels:
            raise PatternError(f"channel {int(channel)}: no such channel index; the pattern has {self.n_channels} "
                               f"channel{'s' if self.n_channels != 1 else ''} (0 .. {self.n_channels - 1})")
        return int(channel) % self.n_channels

    def __eq__(self, other) -> bool:
        if not isinstance(other, Pattern):
            return NotImplemented
        return self.to_json() == other.to_json()

    def __hash__(self) -> int:
        return hash(self.to_json(-1))

    def __repr__(self) -> str:
        comps = sum(len(c) for c in self._components)
        names = ", ".join(self._names[:4]) + (", ..." if self.n_channels > 4 else "")
        return (
            f"Pattern(fundamental={self.fundamental:.4f} rad/s ({self.frequency_hz:.3f} Hz, period "
            f"{self.period:.3f} s), channels=[{names}] ({self.n_channels}), components={comps})"
        )


def _json_kind(data) -> str | None:
    """``"pattern"``, ``"inspect"`` (the output of ``pcpg inspect --json``) or None for parsed JSON."""
    if not isinstance(data, dict):
        return None
    if "fundamental_rad_s" in data and "channels" in data and "provenance" in data:
        return "inspect"
    if "channels" in data and ("format" in data or "fundamental" in data):
        return "pattern"
    return None


def file_kind(path) -> str | None:
    """Why the file at ``path`` is not a pattern, when it is something pcpg knows: a recording
    (``this is a recording (kinect), not a pattern (learn it first: pcpg learn FILE)``) or the
    output of ``pcpg inspect --json``; None otherwise (the pattern reader's message then stands)."""
    from ._files import loads_json, read_bytes

    try:
        data = read_bytes(path, "pattern", max_bytes=MAX_PATTERN_BYTES, error=PatternFileError)
        text = data.decode("utf-8")
    except (PatternFileError, UnicodeDecodeError):
        return None
    try:
        doc = loads_json(text)  # a depth Python cannot parse is a ValueError here, never a RecursionError
        kind = _json_kind(doc)
    except ValueError:
        kind = None
    else:
        if kind == "inspect":
            described = doc.get("path")
            return ("this is the output of pcpg inspect --json (a description of a pattern, not a pattern); give "
                    "the pattern file itself" + (f", {described}" if isinstance(described, str) else ""))
        return None
    from .errors import DemonstrationError
    from .loaders import detect_format

    try:
        fmt = detect_format(path, text)
    except DemonstrationError:
        return None
    return f"this is a recording ({fmt}), not a pattern (learn it first: pcpg learn {path})"


def _version_message(message: str, path=None, text: str | None = None) -> str:
    """The core reads a version such as 1e30 (a JSON float) as "expected an integer": say what it is."""
    if "version: expected an integer" not in message:
        return message
    from ._files import loads_json

    try:
        if text is None:
            with open(path, "rb") as fh:
                text = fh.read(MAX_PATTERN_BYTES).decode("utf-8")
        version = loads_json(text).get("version")
    except (OSError, ValueError, AttributeError):
        return message
    if isinstance(version, float) and version.is_integer() and version > 1:
        where = message.split("version:")[0]
        return (f"{where}version: the file has format version {version:g}, this pcpg reads up to version 1 "
                "(upgrade pcpg to read it)")
    return message


class Component(NamedTuple):
    """One harmonic of a channel: ``amplitude * sin(harmonic * phi + phase)``."""

    harmonic: int
    amplitude: float
    phase: float


class Components(np.ndarray):
    """What :meth:`Pattern.components` returns: the (K, 3) array of a channel's components, whose
    rows, when iterated, are :class:`Component` tuples (the harmonic an ``int``). Slices,
    transposes and results of arithmetic behave as plain float arrays (they iterate as arrays)."""

    def __array_finalize__(self, obj):
        self._rows = False

    def __iter__(self):
        if getattr(self, "_rows", False):
            return iter([Component(int(k), float(a), float(p)) for k, a, p in np.asarray(self)])
        return super().__iter__()


@dataclass(frozen=True)
class Trajectory:
    """Output of :meth:`PatternGenerator.run`. Arrays of shape (n,) or (n, C)."""

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    phase: np.ndarray
    channel_names: tuple[str, ...]

    def save_csv(self, path: str | os.PathLike) -> Path:
        """Write time, phase and position/velocity/acceleration per channel as CSV (atomically)."""
        path = Path(path)
        header = ["time", "phase"]
        cols = [self.time[:, None], self.phase[:, None]]
        for label, arr in (("", self.position), (".velocity", self.velocity), (".acceleration", self.acceleration)):
            header += [n + label for n in self.channel_names]
            cols.append(arr)
        data = np.hstack(cols)
        from . import _files

        return _files.write_with(path, lambda fh: np.savetxt(fh, data, delimiter=",", header=",".join(header),
                                                             comments="", fmt="%.10g"))


@contextlib.contextmanager
def _core_errors(operation: str, error: type = OptionError):
    """The one place a failed call into the core (``pcpg._core.CoreError``, a ValueError)
    becomes a :class:`~pcpg.errors.PcpgError` (``error``) that says which call failed."""
    try:
        yield
    except _core.CoreError as exc:
        detail = getattr(exc, "detail", "") or str(exc)
        raise error(f"{operation}: {one_line(detail, 'failed')}") from None


def _finite_number(name: str, value, operation: str) -> float:
    """``value`` as a finite float; TypeError when it is not a number, OptionError naming it when
    it is not finite."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{operation}: {name} must be a number, got {type(value).__name__}")
    x = float(value)
    if not math.isfinite(x):
        raise OptionError(f"{operation}: {name} must be finite, got {value!r}")
    return x


def _step_count(n) -> int:
    """A count of steps: a whole number >= 0 (``10`` or ``10.0``, never ``10.7``)."""
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"n_steps must be a whole number of steps, got {type(n).__name__}")
    if isinstance(n, (numbers.Integral, np.integer)):
        count = int(n)
    else:
        x = float(n)
        if not (math.isfinite(x) and x.is_integer()):
            raise OptionError(f"n_steps must be a whole number of steps, got {n!r} (round it first)")
        count = int(x)
    if count < 0:
        raise OptionError(f"n_steps must be >= 0, got {count}")
    return count


class PatternGenerator:
    """Real-time playback of a :class:`Pattern` as a limit cycle (C++ ``pcpg::PatternGenerator``).

    Parameters
    ----------
    pattern : Pattern
    dt : float
        Fixed step in seconds.
    gamma : float, optional
        Radial attraction of the cycle (1/s): a perturbed radius returns at the rate 2 gamma.
    frequency_response, amplitude_response : float, optional
        Rates (1/s) of the critically damped filters that commands pass through. Defaults of all
        three: the core's ``pcpg::GeneratorOptions`` (8, 4 and 5).

    Notes
    -----
    Commands (:meth:`set_frequency_scale`, :meth:`set_amplitude_scale`, :meth:`set_offset`)
    set filter targets; the outputs follow them smoothly. Outputs after each :meth:`step`:
    :attr:`position`, :attr:`velocity`, :attr:`acceleration` (shape (C,)) and :attr:`phase`.
    """

    def __init__(self, pattern: Pattern, dt: float = 0.001, *, gamma: float | None = None,
                 frequency_response: float | None = None, amplitude_response: float | None = None):
        if not isinstance(pattern, Pattern):
            raise TypeError(f"PatternGenerator needs a pcpg.Pattern, got {type(pattern).__name__}")
        try:
            ok = bool(np.isfinite(dt) and dt > 0)
        except TypeError:
            ok = False
        if not ok:
            raise OptionError(f"dt must be a finite time > 0 s, got {dt!r}")
        # the core refuses a dt at which the highest harmonic would alias (with the dt that works)
        self.pattern = pattern
        try:
            given = dict(gamma=gamma, frequency_response=frequency_response, amplitude_response=amplitude_response)
            self._core = _core.PatternGenerator(pattern._core, dt, **{k: float(v) for k, v in given.items()
                                                                      if v is not None})
        except (ValueError, RuntimeError) as exc:
            raise OptionError(str(exc)) from None

    @property
    def dt(self) -> float:
        return self._core.dt

    @property
    def channel_names(self) -> tuple[str, ...]:
        return self.pattern.channel_names

    def set_frequency_scale(self, scale: float) -> None:
        """Target speed relative to the learned one (>= 0; 0 stops the cycle)."""
        try:
            self._core.set_frequency_scale(float(scale))
        except (ValueError, RuntimeError) as exc:
            raise OptionError(str(exc)) from None

    def set_amplitude_scale(self, scale) -> None:
        """Target amplitude scale, one scalar for all channels or shape (C,) (>= 0)."""
        scale = np.asarray(scale, dtype=float)
        try:
            if scale.ndim == 0:
                self._core.set_amplitude_scale(float(scale))
            else:
                self._per_channel(scale, self._core.set_channel_amplitude_scale, "amplitude scale",
                                  0.0, _core.PatternGenerator.MAX_AMPLITUDE_SCALE)
        except (ValueError, RuntimeError) as exc:
            raise OptionError(str(exc)) from None

    def set_offset(self, offset) -> None:
        """Target offset added to the pattern's, scalar or shape (C,), channel units."""
        try:
            offset = np.asarray(offset, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"offset must be a number or one number per channel: {one_line(exc)}") from None
        if offset.ndim and offset.shape != (self.pattern.n_channels,):
            raise OptionError(f"offset needs one value per channel, shape ({self.pattern.n_channels},), got shape "
                              f"{offset.shape}; nothing changed")
        offset = np.broadcast_to(offset, (self.pattern.n_channels,))
        try:
            limit = _core.PatternGenerator.MAX_OFFSET
            self._per_channel(offset, self._core.set_offset, "offset", -limit, limit)
        except (ValueError, RuntimeError) as exc:
            raise OptionError(str(exc)) from None

    def _per_channel(self, values: np.ndarray, setter, what: str, low: float, high: float) -> None:
        """Set one value per channel, all or nothing: the core checks one channel at a time, so
        every value is checked first against the core's bounds [low, high]."""
        if values.shape != (self.pattern.n_channels,):
            raise ValueError(f"{what} needs shape ({self.pattern.n_channels},), got {values.shape}")
        bad = ~(np.isfinite(values) & (values >= low) & (values <= high))
        if bad.any():
            c = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{what} of channel {self.pattern.channel_names[c]!r} is {float(values[c]):g}: it must be "
                             f"finite and in {low:g} .. {high:g}; nothing changed")
        for c, v in enumerate(values):
            setter(c, float(v))

    def perturb(self, phase: float = 0.0, radius: float = 0.0) -> None:
        """Push the oscillator: phase += phase (rad), radius += radius (1 on the cycle; the
        radius stays >= 0). Both must be finite (OptionError naming the argument otherwise)."""
        phase = _finite_number("phase", phase, "perturb")
        radius = _finite_number("radius", radius, "perturb")
        with _core_errors("perturb"):
            self._core.perturb(phase, radius)

    def reset(self, phase: float = 0.0, radius: float = 1.0) -> None:
        """Back to (phase, radius) with neutral commands; radius < 1 starts softly. ``phase``
        finite, ``radius`` finite and >= 0 (OptionError naming the argument otherwise)."""
        phase = _finite_number("phase", phase, "reset")
        radius = _finite_number("radius", radius, "reset")
        if radius < 0:
            raise OptionError(f"reset: radius must be >= 0 (1 is on the cycle), got {radius!r}")
        with _core_errors("reset"):
            self._core.reset(phase, radius)

    def step(self, frequency_scale: float | None = None, amplitude_scale=None, offset=None) -> np.ndarray:
        """Apply any given commands, advance one dt, and return the position, shape (C,)."""
        if frequency_scale is not None:
            self.set_frequency_scale(frequency_scale)
        if amplitude_scale is not None:
            self.set_amplitude_scale(amplitude_scale)
        if offset is not None:
            self.set_offset(offset)
        self._core.step()
        return self._core.position

    def run(self, n_steps: int) -> Trajectory:
        """Advance n_steps with the current commands; arrays of shape (n_steps, C).

        ``n_steps`` is a whole number >= 0 (an ``int``, or a float such as ``10.0`` that is
        one); :class:`~pcpg.errors.OptionError` for a negative, fractional or too large count
        (more than :data:`MAX_OUTPUT_VALUES` values: run in chunks), ``TypeError`` for what is not
        a number."""
        n_steps = _step_count(n_steps)
        values = n_steps * (3 * self.pattern.n_channels + 2)
        if values > MAX_RUN_VALUES:  # would end in bad_alloc / MemoryError
            raise OptionError(f"n_steps: run({n_steps}) would record {values * 8 / 2**30:.1f} GiB; at most "
                              f"{MAX_RUN_VALUES * 8 / 2**30:.0f} GiB per call: run in chunks, or step()")
        with _core_errors("run"):
            t, q, qd, qdd, phase = self._core.run(n_steps)
        return Trajectory(t, q, qd, qdd, phase, self.pattern.channel_names)

    @property
    def position(self) -> np.ndarray:
        return self._core.position

    @property
    def velocity(self) -> np.ndarray:
        return self._core.velocity

    @property
    def acceleration(self) -> np.ndarray:
        return self._core.acceleration

    @property
    def phase(self) -> float:
        """Reference phase in [0, 2 pi)."""
        return self._core.phase

    @property
    def radius(self) -> float:
        return self._core.radius

    @property
    def frequency(self) -> float:
        """Current angular frequency of the cycle, rad/s."""
        return self._core.frequency

    @property
    def time(self) -> float:
        return self._core.time

    def __repr__(self) -> str:
        return (f"PatternGenerator(channels={self.pattern.n_channels}, dt={self.dt}, t={self.time:.3f} s, "
                f"phase={self.phase:.3f}, frequency={self.frequency:.3f} rad/s)")
