"""pytest-only helpers of the hostile-input tests: the command line in this process, and the
check that an error is one line of pcpg's own."""

from __future__ import annotations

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
