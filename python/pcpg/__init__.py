"""pcpg: learn rhythmic robot skills from a human demonstration with programmable CPGs.

The pipeline: a recording -> :class:`Demonstration` -> :func:`learn` -> :class:`Pattern` ->
:class:`PatternGenerator` -> joint commands -> :func:`simulate` on a NAO in DART.
"""

from __future__ import annotations

import importlib

from ._version import __version__

#: Where each public name lives. The package face is lazy (PEP 562): ``import pcpg`` loads
#: nothing but this table, and ``pcpg.learn`` imports the learner when it is first used, so a
#: command line start (``pcpg --version``) or ``import pcpg.pattern`` pays only for what it uses.
_WHERE = {
    "BatchError": "errors", "DemonstrationError": "errors", "InputFileError": "errors",
    "LearningError": "errors", "NoRhythmError": "errors", "OutputFileError": "errors",
    "PatternError": "errors", "PatternFileError": "errors", "PcpgError": "errors",
    "SimulationError": "errors",
    "BatchReport": "batch", "learn_batch": "batch",
    "default_demonstration": "builtin_demo", "write_default_recording": "builtin_demo",
    "Demonstration": "demonstration",
    "LearnHistory": "learned", "LearnResult": "learned",
    "learn": "learning",
    "load_demonstration": "loaders",
    "AfsOptions": "options", "FourierOptions": "options", "Gains": "options", "PoolOptions": "options",
    "RslOptions": "options",
    "Pattern": "pattern", "PatternGenerator": "pattern", "Trajectory": "pattern",
    "retarget_arms": "retarget",
    "Impulse": "sim", "SimulationResult": "sim",
}


def __getattr__(name: str):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'pcpg' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__():
    return sorted(set(globals()) | set(_WHERE))


__all__ = [
    "AfsOptions",
    "BatchReport",
    "FourierOptions",
    "Gains",
    "PoolOptions",
    "RslOptions",
    "Demonstration",
    "DemonstrationError",
    "default_demonstration",
    "load_demonstration",
    "retarget_arms",
    "simulate",
    "write_default_recording",
    "LearnHistory",
    "LearnResult",
    "LearningError",
    "NoRhythmError",
    "Pattern",
    "PatternError",
    "PatternFileError",
    "BatchError",
    "InputFileError",
    "OutputFileError",
    "PatternGenerator",
    "PcpgError",
    "SimulationError",
    "SimulationResult",
    "Impulse",
    "Trajectory",
    "learn",
    "learn_batch",
]


def simulate(pattern, duration, **options):
    """Execute a Pattern on the simulated NAO in DART; see :func:`pcpg.sim.simulate`.

    dartpy is imported only here, so ``import pcpg`` works where it is absent.
    """
    from .sim import simulate as _simulate

    return _simulate(pattern, duration, **options)
