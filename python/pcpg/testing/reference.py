"""``pcpg.testing.reference``: the NumPy reference of the learning dynamics, written
independently of the C++ core.

:class:`ReferencePool` is the executable specification of the oscillator-pool equations of
docs/design.md ("The oscillator pool"): the same state (x, y, w, a, p per oscillator, c per channel),
the same derivatives, the same Euler and RK4 steps, in the textbook form th_i = atan2(x_i, -y_i)
and sin(d_i - p_i) where the core uses an equivalent sin/cos expansion. It is used for two
things only: to check the core step by step (tests/test_core_dynamics.py) and as the speed
baseline of the core (benchmarks/bench_core.py). It is not a learner: no suggestion rounds, no
recording, no Pattern; use :func:`pcpg.learn` for that.
"""

from __future__ import annotations

import numpy as np

R_MIN = 1e-9
W_MIN = 1e-9


class ReferencePool:
    """One pool per channel, ``oscillators[c]`` oscillators in channel ``c``; ``gains`` a mapping
    with ``gamma``, ``mu``, ``epsilon``, ``eta``, ``tau``; the phases are relative to the first
    oscillator of ``reference_channel``.

    ``state`` holds the arrays ``x``, ``y``, ``w``, ``a``, ``p`` (one entry per oscillator) and
    ``c`` (one per channel); ``mean`` and ``scale`` (per channel) normalise the teaching signal
    as the core does (``(raw - mean) / scale``). Set them directly to start from a given state.
    """

    def __init__(self, oscillators, gains, reference_channel=0):
        self.channel = np.repeat(np.arange(len(oscillators)), oscillators)
        self.first = np.concatenate([[0], np.cumsum(oscillators)])
        self.ref = int(self.first[reference_channel])
        self.g = dict(gains)
        n = int(self.first[-1])
        self.state = dict(x=np.full(n, np.sqrt(self.g["mu"])), y=np.zeros(n), w=np.ones(n), a=np.zeros(n),
                          p=np.zeros(n), c=np.zeros(len(oscillators)))
        self.mean = np.zeros(len(oscillators))
        self.scale = np.ones(len(oscillators))

    def derivative(self, s, P):
        """The time derivatives of state ``s`` (a dict like :attr:`state`) under the normalised
        teaching signal ``P`` (one value per channel)."""
        g = self.g
        x, y, w, a, p, c = s["x"], s["y"], s["w"], s["a"], s["p"], s["c"]
        Q = c + np.bincount(self.channel, weights=a * x, minlength=len(c))
        F = P - Q
        Fi = F[self.channel]
        r2 = x * x + y * y
        r = np.maximum(np.sqrt(r2), R_MIN)
        th = np.arctan2(x, -y)
        th0 = th[self.ref]
        w0 = w[self.ref]
        if abs(w0) < W_MIN:
            w0 = -W_MIN if w0 < 0 else W_MIN
        d = (w / w0) * th0 - th
        coupling = np.sin(d - p)
        coupling[self.ref] = 0.0
        return dict(
            x=g["gamma"] * (g["mu"] - r2) * x - w * y + g["epsilon"] * Fi + g["tau"] * coupling,
            y=g["gamma"] * (g["mu"] - r2) * y + w * x,
            w=-g["epsilon"] * Fi * y / r,
            a=g["eta"] * x * Fi,
            p=coupling,
            c=g["eta"] * F,
        )

    def step(self, raw_begin, raw_mid, raw_end, dt, integrator="euler"):
        """Advance :attr:`state` by ``dt``: the raw teaching signal at the start, middle and end
        of the step (one value per channel; Euler reads only the start), ``integrator`` "euler"
        or "rk4". The phase offsets are wrapped to [-pi, pi] afterwards, as in the core."""
        s = self.state
        norm = lambda v: (np.asarray(v, float) - self.mean) / self.scale
        if integrator == "euler":
            k1 = self.derivative(s, norm(raw_begin))
            new = {k: s[k] + dt * k1[k] for k in s}
        else:
            Pb, Pm, Pe = norm(raw_begin), norm(raw_mid), norm(raw_end)
            k1 = self.derivative(s, Pb)
            k2 = self.derivative({k: s[k] + 0.5 * dt * k1[k] for k in s}, Pm)
            k3 = self.derivative({k: s[k] + 0.5 * dt * k2[k] for k in s}, Pm)
            k4 = self.derivative({k: s[k] + dt * k3[k] for k in s}, Pe)
            new = {k: s[k] + dt / 6.0 * (k1[k] + 2 * k2[k] + 2 * k3[k] + k4[k]) for k in s}
        new["p"] = new["p"] - 2 * np.pi * np.round(new["p"] / (2 * np.pi))
        self.state = new
