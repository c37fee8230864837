"""Generated test signals and the waveform error of DESIGN.md."""

from __future__ import annotations

import numpy as np


def harmonic_signal(w, harmonics, amplitudes, phases, offset=0.0):
    def f(t):
        t = np.asarray(t, dtype=float)
        return offset + sum(a * np.sin(k * w * t + p) for k, a, p in zip(harmonics, amplitudes, phases))
    return f


def best_shift_rms(cycle, ref):
    """min over s of RMS(cycle(phase + s) - ref) for ref sampled on n phases over one period:
    the best of the n grid shifts, refined between its neighbours by golden-section search (a
    shift quantised to 1/n period alone would cost up to k pi / n of a k-th harmonic)."""
    n = len(ref)
    phase = np.linspace(0.0, 2 * np.pi, n, endpoint=False)

    def rms(s):
        return float(np.sqrt(np.mean((cycle(phase + s) - ref) ** 2)))

    grid = cycle(phase)
    j = int(np.argmin([np.sqrt(np.mean((np.roll(grid, -m) - ref) ** 2)) for m in range(n)]))
    lo, hi = 2 * np.pi * (j - 1) / n, 2 * np.pi * (j + 1) / n
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = rms(a), rms(b)
    for _ in range(60):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = rms(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = rms(b)
    return min(rms(0.5 * (lo + hi)), rms(2 * np.pi * j / n))


def waveform_error(pattern, channel, reference, w_true, n=512):
    """One cycle of the pattern against one period of the reference on the same phase grid, best
    circular shift (continuous), RMS over the reference's standard deviation."""
    phase = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ref = reference(phase / w_true)
    return best_shift_rms(lambda ph: pattern.evaluate(ph)[:, channel], ref) / np.std(ref)


def phase_of_fundamental(pattern, channel):
    """Phase (rad) of the k = 1 component of a channel."""
    for k, a, p in pattern.components(channel):
        if int(k) == 1:
            return p
    raise AssertionError(f"channel {channel} has no fundamental component")
