"""Exception types of pcpg.

Every error a user can fix derives from :class:`PcpgError`, so a caller (and the command line)
can tell them apart from programming errors.
"""

from __future__ import annotations

import re

__all__ = ["PcpgError", "DemonstrationError", "LearningError", "NoRhythmError", "PatternError", "PatternFileError", "SimulationError",
           "OutputFileError", "InputFileError", "BatchError", "OptionError", "RobotError"]


class PcpgError(Exception):
    """Base class of the errors that describe a problem with the user's input."""


#: Keyword options of :func:`pcpg.load_demonstration` that a loader's message may name, written
#: ``name=`` in the message (the command line rewrites them to its flags, ``--frame-rate``).
LOADER_OPTIONS = ("format", "arms", "mirror", "units", "up_axis", "frame_rate", "joint_map", "angle_units",
                  "time_units", "min_confidence", "max_gap", "lowpass_hz", "resample_rate", "trim", "clean")
_OPTION_MENTION = re.compile(r"\b(" + "|".join(LOADER_OPTIONS) + r")(=|\b(?= must))")


def one_line(message, empty: str = "") -> str:
    """A message's non-blank lines joined by "; " (for a table cell, a log line or a CSV field);
    ``empty`` when it has none."""
    lines = [s.strip() for s in str(message).splitlines() if s.strip()]
    return "; ".join(lines) if lines else empty


def options_named(message: str) -> list[str]:
    """The :data:`LOADER_OPTIONS` a message names (``frame_rate=``, ``min_confidence must ...``)."""
    return list(dict.fromkeys(m.group(1) for m in _OPTION_MENTION.finditer(str(message))))


class DemonstrationError(PcpgError, ValueError):
    """A recording could not be read or cleaned; the message names the file and, where known, the line.
    ``options``: the keyword options of :func:`pcpg.load_demonstration` it names (``["frame_rate"]``)."""

    def __init__(self, message: str, *, path=None, line: int | None = None):
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f", line {line}"
            where += ": "
        super().__init__(where + message)
        self.path = path
        self.line = line
        self.options = options_named(message)


class LearningError(PcpgError, ValueError):
    """The learner was given input it cannot learn from (shapes, NaN, too short, bad options)."""


class NoRhythmError(LearningError):
    """No periodic component was found in the signal.

    ``slower_period``: the period (s) at which the recording repeats clearly below the band, when
    the refusal names one (:func:`pcpg.learning.slower_than_the_band`), else None.
    ``hand_repeat``: the hands' repetition when they repeat too weakly (``min_hand_repeat``).
    """

    slower_period: float | None = None
    #: The hands' repetition (:func:`pcpg.learning.hand_repetition`) when it was too weak, else None.
    hand_repeat: dict | None = None


class PatternError(PcpgError, ValueError):
    """A Pattern cannot be made from the values given (empty channel name, harmonic 0, NaN...)."""


class PatternFileError(PatternError):
    """A Pattern file is missing, malformed, or from a newer version of pcpg."""


class SimulationError(PcpgError, RuntimeError):
    """The simulator is unavailable or was given something it cannot run."""


class OutputFileError(PcpgError):
    """An output file or folder cannot be written: it is a device, a symbolic link, a FIFO or a
    directory, its folder is missing, the disk is full. The message names the final path."""

    def __init__(self, message: str, *, path=None):
        super().__init__(message)
        self.path = path


class InputFileError(PcpgError, ValueError):
    """An input path is not a regular file (a FIFO, a device, a directory) or is too large."""


class BatchError(PcpgError):
    """A batch cannot run: its folders overlap, the output folder holds other files, nothing matched."""


class OptionError(PcpgError, ValueError):
    """An option is out of its documented range (the message names the option and the bound)."""


class RobotError(PcpgError, RuntimeError):
    """A robot run cannot start or went wrong: ``qi`` is missing, the robot is unreachable, the
    pre-flight check refused the pattern, the connection was lost (the message says what the
    robot was left doing)."""
