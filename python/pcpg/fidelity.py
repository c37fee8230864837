"""How faithfully a learned pattern moves as the person did, in the words every part shows.

:func:`pcpg.metrics.cycle_fidelity` judges a pattern cycle by cycle against a recording (its
definition is in docs/methods.md, "Cycle-by-cycle fidelity"). This module applies it to a
pattern and the :class:`~pcpg.Demonstration` it was learned from, and words the result once, so
that ``pcpg learn``, the report and ``pcpg learn-batch``'s summary show the same figures:

- :func:`judge`: the measure of a pattern against its demonstration (None when the recording
  holds less than one whole period);
- :func:`headline`: the one line of the figure (error, the person's own variation, their ratio,
  cycles, tempo and drift);
- :func:`warnings`: one line per problem a user can act on (a joint that lost its motion, one
  that overshoots, motion invented on a still joint, a poor fit), each with its likely cause;
- :func:`summary`: the JSON-ready figures (batch summary, benchmarks).
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from .metrics import MAX_FIDELITY_RATIO as MAX_RATIO  # a poor fit beyond this times the person's variation ...
from .metrics import RATIO_CYCLES as MIN_CYCLES_FOR_RATIO  # ... judged with this many cycles or more

__all__ = ["judge", "headline", "warnings", "summary", "DRIFT_RAD", "LIMIT_SHARE"]

#: A drift of the person's cycle starts beyond this (rad) from a steady beat is named as a cause.
DRIFT_RAD = 1.0
#: A joint at one of NAO's limits in more than this share of the frames is named as a cause.
LIMIT_SHARE = 0.1


def judge(pattern, demonstration):
    """:func:`pcpg.metrics.cycle_fidelity` of ``pattern`` against the joints of
    ``demonstration`` it drives; None when the recording is shorter than one period of the
    pattern or a channel is missing from the demonstration."""
    from .errors import LearningError
    from .metrics import cycle_fidelity

    names = list(demonstration.joint_names)
    try:
        idx = [names.index(n) for n in pattern.channel_names]
    except ValueError:
        return None
    try:
        return cycle_fidelity(pattern, demonstration.time, demonstration.angles[:, idx])
    except LearningError:
        return None


def _deg(x: float) -> str:
    return f"{math.degrees(float(x)):.0f}\u00b0"


def headline(fid) -> str:
    """``the pattern's cycle against each of the person's 9 cycles: error 0.123, the person's own
    variation 0.100 (1.23x; at most 1.5x is faithful); the person's period 0.486 s, drift 0.3 rad``"""
    text = f"the pattern's cycle against each of the person's {fid.cycles} cycle{'s' if fid.cycles != 1 else ''}: " \
           f"error {fid.error:.3f}"
    if math.isfinite(fid.variation):
        text += f", the person's own variation {fid.variation:.3f}"
        if math.isfinite(fid.ratio):
            judged = fid.cycles >= MIN_CYCLES_FOR_RATIO
            text += (f" ({fid.ratio:.2f}x; at most {MAX_RATIO:g}x is faithful)" if judged else
                     f" ({fid.ratio:.2f}x, not judged under {MIN_CYCLES_FOR_RATIO} cycles)")
    text += f"; the person's period {fid.period:.3f} s"
    if math.isfinite(fid.drift):
        text += f", drift {fid.drift:.2f} rad from a steady beat"
    return text


def _causes(fid, name: str | None, cleaning: Mapping | None) -> list[str]:
    """The likely causes of a problem with joint ``name`` (None: of the whole pattern)."""
    why = []
    at_limit = ((cleaning or {}).get("at_limit") or {}).get(name)
    if at_limit is not None and float(at_limit) > LIMIT_SHARE:
        why.append(f"at NAO's limit in {100 * float(at_limit):.0f} % of the frames")
    if fid.cycles < MIN_CYCLES_FOR_RATIO:
        why.append(f"only {fid.cycles} whole cycle{'s' if fid.cycles != 1 else ''} to learn from")
    if math.isfinite(fid.drift) and fid.drift > DRIFT_RAD:
        why.append(f"the tempo drifts ({fid.drift:.1f} rad from a steady beat)")
    return why


def warnings(fid, names: Sequence[str], cleaning: Mapping | None = None) -> list[str]:
    """One line per problem a user can act on, worst first; ``names``: the pattern's channels;
    ``cleaning``: the demonstration's cleaning record (for the joints at a limit)."""
    out = []

    def line(text: str, c: int | None = None) -> str:
        why = _causes(fid, None if c is None else names[c], cleaning)
        return text + (f" ({'; '.join(why)})" if why else "")

    for c in fid.lost:
        out.append(line(f"{names[c]} keeps {100 * fid.amplitude_ratio[c]:.0f} % of the person's motion "
                        f"({_deg(fid.pattern_amplitude[c])} of {_deg(fid.person_amplitude[c])} per cycle), although "
                        f"it carries the rhythm (repeats {fid.periodicity[c]:.2f} one period later)", c))
    for c in fid.overshoot:
        out.append(line(f"{names[c]} moves {fid.amplitude_ratio[c]:.2f} times as far as the person "
                        f"({_deg(fid.pattern_amplitude[c])} against {_deg(fid.person_amplitude[c])} per cycle)", c))
    for c in fid.invented:
        out.append(line(f"{names[c]} swings {_deg(fid.pattern_amplitude[c])} per cycle where the person moved it "
                        f"{_deg(fid.person_amplitude[c])}: motion the person did not make", c))
    if fid.cycles >= MIN_CYCLES_FOR_RATIO and math.isfinite(fid.ratio) and fid.ratio > MAX_RATIO:
        out.append(line(f"a poor fit: the pattern's cycle is {fid.ratio:.2f} times as far from the person's "
                        f"cycles as they are from each other (at most {MAX_RATIO:g}x is faithful)"))
    return out


def _f(v) -> float | None:
    return float(v) if math.isfinite(float(v)) else None


def _floats(a) -> list:
    return [_f(v) for v in np.asarray(a, float)]


def summary(fid, names: Sequence[str]) -> dict:
    """The figures as JSON-ready data (non-finite values as None)."""
    f = _f
    return {
        "error": f(fid.error), "variation": f(fid.variation), "ratio": f(fid.ratio), "cycles": int(fid.cycles),
        "period_s": f(fid.period), "drift_rad": f(fid.drift), "faithful": bool(fid.faithful),
        "joints": {n: {"error": e, "rms_rad": r, "amplitude_ratio": a, "phase_lag_rad": p}
                   for n, e, r, a, p in zip(names, _floats(fid.channel_error), _floats(fid.channel_rms),
                                            _floats(fid.amplitude_ratio), _floats(fid.phase_lag))},
        "carriers": [names[c] for c in fid.carriers], "lost": [names[c] for c in fid.lost],
        "overshoot": [names[c] for c in fid.overshoot], "invented": [names[c] for c in fid.invented],
    }
