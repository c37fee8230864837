"""Helpers for the simulator tests: a drumming-like Pattern and a pattern/generator test double.

The test double (:class:`DoublePattern`, :class:`DoubleGenerator`) mirrors the interface of
``pcpg.Pattern`` / ``pcpg.PatternGenerator`` closely enough to drive the simulator while the core
is unavailable; :func:`make_pattern` uses the real ``pcpg.Pattern.from_components`` whenever it
exists, and the tests that need the real core ask for it with ``require_core=True``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

def has_dartpy() -> bool:
    try:
        import dartpy  # noqa: F401
    except ImportError:
        return False
    return True


needs_dart = pytest.mark.skipif(not has_dartpy(), reason="dartpy is not installed")

# The drumming pattern of the tests and benchmarks (both arms anti-phase, ~1.7 Hz): pcpg.testing.
from pcpg.testing import DRUM_COMPONENTS, DRUM_HZ, drum_components  # noqa: E402,F401


class DoublePattern:
    """Test double of ``pcpg.Pattern`` (only what the simulator reads)."""

    def __init__(self, fundamental, comps):
        self.fundamental = float(fundamental)
        self.period = 2 * math.pi / self.fundamental
        self.channel_names = tuple(comps)
        self.n_channels = len(comps)
        self.offsets = np.array([comps[n][0] for n in self.channel_names], float)
        self._c = [np.array(comps[n][1], float).reshape(-1, 3) for n in self.channel_names]

    @classmethod
    def from_components(cls, fundamental, comps, provenance=None):
        return cls(fundamental, comps)

    def components(self, i):
        return self._c[i].copy()

    def evaluate(self, phase):
        phase = np.asarray(phase, float)
        out = np.empty(phase.shape + (self.n_channels,))
        for i, c in enumerate(self._c):
            out[..., i] = self.offsets[i] + np.sum(
                c[:, 1] * np.sin(c[:, 0] * phase[..., None] + c[:, 2]), axis=-1)
        return out


class DoubleGenerator:
    """Test double of ``pcpg.PatternGenerator``: exact phase integration, scales applied at once."""

    def __init__(self, pattern, dt=0.001):
        self.pattern = pattern
        self.dt = float(dt)
        self._s = 1.0
        self._a = np.ones(pattern.n_channels)
        self._o = np.zeros(pattern.n_channels)
        self.reset()

    def reset(self):
        self._phase = 0.0
        self.time = 0.0
        self._update()

    def set_frequency_scale(self, s):
        self._s = float(s)

    def set_amplitude_scale(self, x):
        self._a = np.broadcast_to(np.asarray(x, float), (self.pattern.n_channels,)).copy()

    def set_offset(self, x):
        self._o = np.asarray(x, float).copy()

    @property
    def phase(self):
        return self._phase % (2 * math.pi)

    def _update(self):
        p = self.pattern
        w = p.fundamental * self._s
        pos = np.empty(p.n_channels)
        vel = np.empty(p.n_channels)
        acc = np.empty(p.n_channels)
        for i in range(p.n_channels):
            c = p.components(i)
            k, a, ph = c[:, 0], c[:, 1] * self._a[i], c[:, 2]
            arg = k * self._phase + ph
            pos[i] = p.offsets[i] + self._o[i] + np.sum(a * np.sin(arg))
            vel[i] = w * np.sum(a * k * np.cos(arg))
            acc[i] = -w * w * np.sum(a * k * k * np.sin(arg))
        self.position, self.velocity, self.acceleration = pos, vel, acc

    def step(self):
        self._phase += self.pattern.fundamental * self._s * self.dt
        self.time += self.dt
        self._update()


def core_available():
    try:
        import pcpg

        pcpg.Pattern.from_components
        pcpg.PatternGenerator
    except (ImportError, AttributeError):
        return False
    return True


def make_pattern(comps=None, hz=DRUM_HZ, require_core=True):
    """A Pattern from components, built with the real core (or the test double if allowed)."""
    comps = drum_components() if comps is None else comps
    if core_available():
        import pcpg

        return pcpg.Pattern.from_components(2 * math.pi * hz, comps)
    if require_core:
        import pytest

        pytest.skip("pcpg.Pattern / pcpg.PatternGenerator (the C++ core) are not built")
    return DoublePattern(2 * math.pi * hz, comps)


def generator_factory(pattern):
    """Return a callable (pattern, dt) -> generator fitting ``pattern``'s type."""
    if isinstance(pattern, DoublePattern):
        return DoubleGenerator
    import pcpg

    return pcpg.PatternGenerator
