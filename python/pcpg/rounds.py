"""The learning rounds as text: the table `pcpg learn` prints and the report shows.

It reads the one round log (``LearnResult.rounds``, the pattern's ``provenance["rounds"]``);
the round whose pattern is kept is marked from its ``best`` key (:func:`pcpg.learned.kept_round`).
"""

from __future__ import annotations

import math
import re
import shutil
import textwrap
from typing import Sequence

from .errors import one_line

__all__ = ["rounds_table", "short_decision"]


def _fmt_hz(w: float) -> str:
    return f"{w / (2 * math.pi):.3f} Hz"


def _finite(value) -> float | None:
    """``value`` as a finite float, or None (provenance is free-form: "bad", [], 1e999 ...)."""
    if isinstance(value, bool):
        return None
    try:
        value = float(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return value if math.isfinite(value) else None


def _oscillator_text(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, (list, tuple)):
        counts = [len(v) if isinstance(v, (list, tuple)) else int(_finite(v) or 0) for v in value]
        if not counts:
            return "0"
        lo, hi = min(counts), max(counts)
        per = f"{lo}" if lo == hi else f"{lo}-{hi}"
        return f"{sum(counts)} ({per}/joint)" if len(counts) > 1 else str(counts[0])
    return str(value)


#: Short forms of the learner's decisions (regular expression, replacement), for a table that
#: fits a terminal line; the legend under the table says what the short forms stand for.
_DECISION_SHORT = (
    (r"^next round: ?", "next: "),
    (r"the oscillators' ([\d.]+) Hz taken (\d+) times faster \([^)]*\)", r"\1 Hz x\2"),
    (r"the oscillators' ([\d.]+) Hz taken at the recording's estimate ([\d.]+) Hz \([^)]*\)", r"\1 Hz -> \2 Hz"),
    (r"first estimate of the fundamental ([\d.]+) Hz", r"estimate \1 Hz"),
    (r"fundamental moved to ([\d.]+) Hz", r"moved to \1 Hz"),
    (r"error [\d.]+ above tolerance", "above tol."),
    (r"error ([\d.]+) <= tolerance with a stable fundamental", r"within tol., stable"),
    (r"(\d+) oscillator\(s\) suggested where the residual holds energy", r"+\1 suggested"),
    (r"(\d+) oscillator\(s\) merged into another at the same frequency", r"\1 merged"),
    (r"(\d+) oscillator\(s\) restarted at their harmonic of the fundamental", r"\1 retuned"),
    (r"the beat is steady \(phase within ([\d.]+) rad of it\): back to the demonstration itself", "steady beat"),
    (r"tempo drifts \(phase up to ([\d.]+) rad off a steady beat\): demonstration resampled to its mean tempo",
     r"tempo drift \1 rad: resampled"),
    (r"loop spliced at a whole number of periods", "spliced"),
    (r"round budget spent \((\d+) rounds\)", r"budget of \1 rounds spent"),
    (r";\s*", ", "),
)
_ROUNDS_LEGEND = (
    "* the round whose pattern is kept: the final one (learned on the recording's last whole periods) when its "
    "fundamental confirms the round before it, whatever its errors, which are measured on that other signal; else "
    "the last round, or an earlier one of clearly smaller error whose fundamental is confirmed; oscillators: started -> kept; error: the rounds' own, RMS over one cycle / standard "
    "deviation against the mean of the last five periods (stops the rounds); loop error: the same against every "
    "period of the loop (picks the kept round on a steady beat); how the kept pattern moves against the person: "
    "the fidelity line")
_SHORT_LEGEND = (
    "; F Hz xK: the oscillators' fundamental taken K times faster (the recording repeats as well at the shorter "
    "period); F Hz -> E Hz: the oscillators' fundamental taken at the recording's estimate (it repeats better "
    "there); +N suggested: oscillators added where the residual holds energy; N retuned: restarted at their harmonic; "
    "spliced: the loop cut at whole periods; tol.: the tolerance (the decisions in full: pcpg inspect --verbose, "
    "and the report)")


def short_decision(decision: str) -> str:
    """A learner's decision in the short form of the rounds table (see :data:`_DECISION_SHORT`)."""
    text = str(decision).strip()
    for pattern, repl in _DECISION_SHORT:
        text = re.sub(pattern, repl, text)
    return text.rstrip(", ")


def rounds_table(rounds: Sequence[dict], width: int | None = None, full: bool = False) -> str:
    """The repeated suggestion rounds as a text table, a line per round, that fits ``width``
    columns (default: the terminal's): the decisions in short form (:func:`short_decision`),
    cut with "..." when still too long, and the legend once under the table. ``full``: the
    decisions as the learner wrote them, wrapped under their column (the report's table)."""
    head = ("round", "oscillators", "fundamental", "error", "loop error", "decision")
    last = len(head) - 1  # the decision

    def number(value):
        value = _finite(value)
        return f"{value:.4f}" if value is not None else "-"

    rows = []
    for i, r in enumerate(rounds):
        w = r.get("fundamental")
        osc = _oscillator_text(r.get("oscillators"))
        if "frequencies" in r:
            osc += f" -> {_oscillator_text(r['frequencies']).split(' ')[0]}"
        decision = one_line(r["decision"]) if r.get("decision") else ""
        rows.append((
            str(r.get("round", i)) + ("*" if r.get("best") is True else ""),
            osc,
            _fmt_hz(_finite(w)) if _finite(w) else "none",
            number(r.get("error")),
            number(r.get("loop_error")),
            decision if full else short_decision(decision),
        ))
    if width is None:
        width = shutil.get_terminal_size((100, 24)).columns

    def layout(head, rows):
        widths = [max(len(h), *(len(row[k]) for row in rows)) if rows else len(h) for k, h in enumerate(head)]
        return widths, sum(widths[:last]) + 2 * last

    widths, indent = layout(head, rows)
    if not full and width - indent - 1 < 24:  # a narrow terminal: short headers, oscillators as started -> kept
        head = ("#", "osc.", "fundamental", "error", "loop", "decision")
        rows = [(r[0], r[1].split(" ")[0] + (" -> " + r[1].split(" -> ")[1] if " -> " in r[1] else ""), *r[2:])
                for r in rows]
        widths, indent = layout(head, rows)
    lines = ["  ".join(h if k == last else h.rjust(widths[k]) for k, h in enumerate(head))]
    room = max(12, width - indent - 1)  # the last column of a terminal wraps: leave it free
    for row in rows:
        decision = row[last]
        if full:
            parts = textwrap.wrap(decision, max(40, room), break_long_words=False, break_on_hyphens=False) or [""]
        else:
            parts = [decision if len(decision) <= room else decision[:max(0, room - 3)].rstrip(" ,") + "..."]
        lines.append("  ".join(c if k == last else c.rjust(widths[k])
                               for k, c in enumerate((*row[:last], parts[0]))))
        lines.extend(" " * indent + more for more in parts[1:])
    legend = _ROUNDS_LEGEND if any(r.get("best") for r in rounds) else _ROUNDS_LEGEND.split("; ", 1)[1]
    lines.extend(textwrap.wrap(legend + ("" if full else _SHORT_LEGEND), max(40, width - 1)))
    return "\n".join(lines)
