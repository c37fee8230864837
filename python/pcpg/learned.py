"""What :func:`pcpg.learn` returns: :class:`LearnResult` and its :class:`LearnHistory`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .pattern import Pattern

__all__ = ["LearnResult", "LearnHistory", "kept_round"]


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
        The options used as plain values, defaults included (the method's options object's
        ``to_dict()``), with what learning resolved: the integrator ``"auto"`` chose, the
        reference channel's name, an estimated period. The pattern's provenance stores the same.
        For rsl and the Fourier fit, ``options["segment"]`` tells which part of the signals was
        learned (see :attr:`segment`).
    wall_time : float
        Seconds of computation.
    """

    pattern: Pattern
    history: LearnHistory
    rounds: list = field(default_factory=list)
    options: dict = field(default_factory=dict)
    wall_time: float = 0.0

    @property
    def segment(self) -> dict | None:
        """The part of the signals rsl and the Fourier fit learned (``options["segment"]``; None for
        pool and afs, which learn every sample): ``start_s`` and ``stop_s`` (the first and the last
        sample learned, in the signals' time), ``trimmed`` (whether learn cut anything),
        ``trimmed_start_s`` and ``trimmed_end_s`` (the seconds cut before and after), ``period`` and
        ``strength`` of the rhythm the cut was judged by, ``reason`` ("ok" when the rhythm's ends were
        found; else why nothing was cut), ``by`` ("learn"; "load_demonstration" for a Demonstration
        the loader made, which learn does not trim again; None with ``trim=False``) and ``message``,
        all of it in a sentence (:func:`pcpg.learning.rhythmic_segment`)."""
        seg = self.options.get("segment") if isinstance(self.options, dict) else None
        return seg if isinstance(seg, dict) else None

    def __repr__(self) -> str:
        seg = self.segment
        cut = ""
        if seg is not None and seg.get("trimmed"):
            cut = f", learned {float(seg['start_s']):.3g}-{float(seg['stop_s']):.3g} s"
        return (f"LearnResult({self.pattern!r}, rounds={len(self.rounds)}, "
                f"wall_time={self.wall_time:.2f} s{cut})")


def kept_round(rounds) -> dict | None:
    """The round whose pattern was kept: the one the core marked ``best`` (the round log,
    ``rsl-rounds/1``), else the last; None without rounds. Entries that are not objects are
    skipped (a pattern file's provenance is free-form)."""
    if not isinstance(rounds, (list, tuple)):
        return None
    dicts = [r for r in rounds if isinstance(r, dict)]
    for r in dicts:
        if r.get("best") is True:
            return r
    return dicts[-1] if dicts else None
