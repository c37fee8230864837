"""pytest-only helpers of the hostile-input tests: the command line in this process, the check
that an error is one line of pcpg's own, and a small recording that learns."""

from __future__ import annotations

import numpy as np

import pcpg
from pcpg.cli import main


def cli(capsys, *args):
    """Run ``pcpg -q ARGS`` in this process (progress off: stderr holds only errors); (exit code,
    stdout, stderr)."""
    capsys.readouterr()
    code = main(["-q", *(str(a) for a in args)])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, err, *needles):
    assert code == 1, err
    assert "Traceback" not in err and "internal error" not in err, err
    lines = [s for s in err.splitlines() if s.strip()]
    assert len(lines) == 1, err
    for n in needles:
        assert n in lines[0], lines[0]


def wave_csv(path, f_hz=1.1, seconds=12.0, rate=30.0):
    """An angle table of two right-arm joints waving at ``f_hz``; returns ``path``."""
    t = np.arange(0.0, seconds, 1 / rate)
    a = np.stack([0.3 * np.sin(2 * np.pi * f_hz * t) - 1.0, 0.2 * np.sin(2 * np.pi * f_hz * t + 1.0) + 0.3], axis=1)
    pcpg.Demonstration(t, a, ("RShoulderPitch", "RShoulderRoll")).save_csv(path)
    return path
