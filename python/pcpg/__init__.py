"""pcpg: learn rhythmic robot skills from a human demonstration with programmable CPGs.

The pipeline: a recording -> :class:`Demonstration` -> :func:`learn` -> :class:`Pattern` ->
:class:`PatternGenerator` -> joint commands -> :func:`simulate` on a NAO in DART.
"""

from __future__ import annotations

from . import _core
from ._version import __version__
from .errors import (
    BatchError,
    DemonstrationError,
    InputFileError,
    LearningError,
    NoRhythmError,
    OutputFileError,
    PatternError,
    PatternFileError,
    PcpgError,
    SimulationError,
)
from .batch import BatchReport, learn_batch
from .builtin_demo import default_demonstration, write_default_recording
from .demonstration import Demonstration
from .learned import LearnHistory, LearnResult
from .learning import learn
from .loaders import load_demonstration
from .options import AfsOptions, FourierOptions, Gains, PoolOptions, RslOptions
from .pattern import Pattern, PatternGenerator, Trajectory
from .retarget import retarget_arms
from .sim import Impulse, SimulationResult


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
