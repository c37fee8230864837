"""``pcpg.testing``: generated signals with a known answer, for the tests and the benchmarks.

A generated signal is a function of time whose period and shape are known exactly;
:func:`signal_error` judges a learned Pattern against that clean shape with the project's one
waveform error (:func:`pcpg.metrics.cycle_error`), so a test, a benchmark and the report of a
real recording (:func:`pcpg.metrics.waveform_error`) measure the same thing.
"""

from __future__ import annotations

import numpy as np

from .metrics import cycle_error

__all__ = ["harmonic_signal", "phase_of_fundamental", "signal_error"]


def harmonic_signal(w, harmonics, amplitudes, phases, offset=0.0):
    """``f(t) = offset + sum_k a_k sin(k w t + p_k)`` as a function of time (s)."""
    ks = [int(k) for k in harmonics]
    amps = [float(a) for a in amplitudes]
    phs = [float(p) for p in phases]

    def f(t):
        t = np.asarray(t, dtype=float)
        return offset + sum(a * np.sin(k * w * t + p) for k, a, p in zip(ks, amps, phs))

    return f


def signal_error(pattern, channel, reference, w_true, bins=512) -> float:
    """Waveform error of channel ``channel`` of ``pattern`` against one period of the generated
    signal ``reference`` (a function of time, fundamental ``w_true`` rad/s): one cycle against
    the clean cycle on ``bins`` phases, best circular shift, RMS over the reference's standard
    deviation (:func:`pcpg.metrics.cycle_error`)."""
    phase = 2 * np.pi * (np.arange(bins) + 0.5) / bins
    return cycle_error(pattern, reference(phase / w_true), channels=[channel])


def phase_of_fundamental(pattern, channel) -> float:
    """Phase (rad) of the k = 1 component of a channel (index or name)."""
    for k, a, p in pattern.components(channel):
        if int(k) == 1:
            return float(p)
    raise ValueError(f"channel {channel!r} has no fundamental component")
