"""The ``pcpg`` command line: learn, inspect, play, simulate, and the built-in demo.

Every subcommand has ``--help``. Exit codes:

``0``  success
``1``  a problem the user can fix (a missing or unreadable recording, no rhythm found, a
       malformed pattern file, a value out of range): one line on stderr says what and where
       (``--verbose`` adds the traceback); an unexpected exception (a bug) is also one line,
       marked ``internal error``
``2``  wrong usage (unknown option, missing argument), reported by argparse

Progress goes to stderr (updated in place on a terminal, a few plain lines otherwise); results
(tables, summaries, where the files are) go to stdout. ``--quiet`` leaves only errors and the
output a command exists for (``inspect``). Every output file is written under a temporary name
and renamed when complete (:mod:`pcpg._files`), so a failed command leaves no partial output
behind; an output that is a device, a symbolic link, a FIFO or a directory is refused.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
import traceback
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence, TextIO

from .errors import one_line
from .rounds import _finite, rounds_table

__all__ = ["main", "build_parser", "Progress", "EXIT_OK", "EXIT_FAILURE", "EXIT_USAGE"]

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2
_PROG = "pcpg"


# ---------------------------------------------------------------------------------------------
# console output
# ---------------------------------------------------------------------------------------------
class Console:
    """Where messages go: ``info`` (stderr, not with --quiet), ``detail`` (stderr, --verbose only),
    ``result`` (stdout, not with --quiet), ``always`` (stdout)."""

    def __init__(self, verbosity: int = 0, out: TextIO | None = None, err: TextIO | None = None):
        self.verbosity = verbosity
        self.out = out if out is not None else sys.stdout
        self.err = err if err is not None else sys.stderr

    @property
    def quiet(self) -> bool:
        return self.verbosity < 0

    @property
    def verbose(self) -> bool:
        return self.verbosity > 0

    def info(self, message: str = "") -> None:
        if not self.quiet:
            print(message, file=self.err, flush=True)

    def detail(self, message: str) -> None:
        if self.verbose:
            print(message, file=self.err, flush=True)

    def result(self, message: str = "") -> None:
        if not self.quiet:
            print(message, file=self.out, flush=True)

    def always(self, message: str = "") -> None:
        print(message, file=self.out, flush=True)


def _is_tty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Progress:
    """A text progress bar over learning rounds and simulated time (no dependency).

    Call it with the learner's progress dicts (``stage``, ``round``, ``simulated``, ``total``
    and, for repeated suggestion learning, ``overall``). On a terminal the line is rewritten in
    place (``\\r``) at most ``rate`` times a second and each finished round keeps its own line;
    elsewhere (a log file, a pipe) one line is written per round.
    """

    def __init__(self, stream: TextIO | None = None, *, enabled: bool = True, tty: bool | None = None,
                 label: str = "learning", width: int = 24, rate: float = 10.0):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = _is_tty(self.stream) if tty is None else tty
        self.label = label
        self.width = width
        self.interval = 1.0 / rate
        self._round: int | None = None
        self._last: dict | None = None
        self._shown = 0.0
        self._len = 0
        self._started = time.perf_counter()

    def _line(self, info: dict, final: bool = False) -> str:
        done = float(info.get("simulated", 0.0))
        total = float(info.get("total", 0.0)) or 1.0
        frac = 1.0 if final else min(max(done / total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        shown = total if final else done
        text = (f"{self.label}  round {int(info.get('round', 0)):>2}  [{bar}] {100 * frac:3.0f} %  "
                f"{shown:7.1f} / {total:.1f} s simulated")
        if "overall" in info:
            overall = float(info["overall"]) + ((total - done) if final else 0.0)
            text += f"  ({overall:.0f} s in all)"
        text += f"  {time.perf_counter() - self._started:5.1f} s"
        return text

    def _write(self, text: str, newline: bool) -> None:
        if self.tty:
            pad = " " * max(0, self._len - len(text))
            self.stream.write("\r" + text + pad + ("\n" if newline else ""))
            self._len = 0 if newline else len(text)
        elif newline:
            self.stream.write(text + "\n")
        self.stream.flush()

    def __call__(self, info: dict) -> bool:
        if not self.enabled:
            return True
        rnd = int(info.get("round", 0))
        if self._round is not None and rnd != self._round and self._last is not None:
            self._write(self._line(self._last, final=True), newline=True)
        self._round = rnd
        self._last = dict(info)
        now = time.perf_counter()
        if self.tty and now - self._shown >= self.interval:
            self._shown = now
            self._write(self._line(info), newline=False)
        return True

    def close(self, ok: bool = True) -> None:
        """Finish the last line (as complete when ``ok``)."""
        if self.enabled and self._last is not None:
            if ok:
                self._write(self._line(self._last, final=True), newline=True)
            elif self.tty and self._len:
                self.stream.write("\n")
                self.stream.flush()
        self._last = None
        self._len = 0


# ---------------------------------------------------------------------------------------------
# atomic outputs
# ---------------------------------------------------------------------------------------------
@contextlib.contextmanager
def atomic_file(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` when the block succeeds,
    delete it when the block fails (:func:`pcpg._files.atomic_path`: a device, a symbolic link,
    a FIFO or a directory named as ``path`` is refused, never replaced)."""
    from ._files import atomic_path

    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        raise _UserError(f"{path}: is a directory; give a file name")
    with atomic_path(path) as tmp:
        yield tmp


#: Files by which an existing directory is recognised as an earlier pcpg output (and may be replaced).
_OUTPUT_MARKERS = ("report.html", "metrics.json")


def check_output_directory(path: str | os.PathLike) -> Path:
    """Raise (exit 1) unless ``path`` may become an output directory: new, empty, or an earlier
    pcpg output; never a file, the current or the home directory."""
    path = Path(path)
    if path.is_symlink():
        raise _UserError(f"{path}: is a symbolic link; give a new directory for the output")
    if path.exists() and not path.is_dir():
        raise _UserError(f"{path}: exists and is not a directory")
    if path.resolve() in (Path.cwd().resolve(), Path.home().resolve()):
        raise _UserError(f"{path}: give a new directory for the output, not the current or home directory")
    if path.is_dir() and any(path.iterdir()) and not any((path / m).exists() for m in _OUTPUT_MARKERS):
        raise _UserError(f"{path}: the directory exists and holds files that pcpg did not write "
                         f"(no {' or '.join(_OUTPUT_MARKERS)}); choose a new directory or remove it")
    return path


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a fresh temporary directory beside ``path``; when the block succeeds, it replaces
    ``path`` (an existing directory of that name is removed only then), otherwise it is removed.

    An existing ``path`` is replaced only when it is empty or an earlier pcpg output (it holds
    one of :data:`_OUTPUT_MARKERS`), never the current or the home directory."""
    from ._files import atomic_directory as _atomic_directory  # errors name path, not the hidden folder

    with _atomic_directory(check_output_directory(path)) as tmp:
        yield tmp


class _UserError(Exception):
    """A problem with the command's arguments or files (exit 1), raised by the command line."""


class _UsageError(_UserError):
    """A flag's value or a flag of another method (exit 2, as argparse's own usage errors)."""


# ---------------------------------------------------------------------------------------------
# shared pieces
# ---------------------------------------------------------------------------------------------
def _positive(kind: type = float, allow_zero: bool = False) -> Callable[[str], float]:
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            raise argparse.ArgumentTypeError(f"must be {'>= 0' if allow_zero else '> 0'}, got {text}")
        return value

    parse.__name__ = kind.__name__
    return parse


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be in [0, 2^63), got {text}")
    return value


def _band(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"give LOW,HIGH in Hz, e.g. 0.5,3 (got {text!r})") from None
    if not (0 < lo < hi and math.isfinite(hi)):
        raise argparse.ArgumentTypeError(f"need 0 < LOW < HIGH, got {text!r}")
    return lo, hi


def _format_arg(text: str) -> str:
    """A --format name: one of the formats or an alias (resolved by the loader, like format=)."""
    from .formats import FORMAT_ALIASES, FORMATS

    if text.lower() not in FORMATS and text.lower() not in FORMAT_ALIASES:
        raise argparse.ArgumentTypeError(f"unknown format {text!r}; known: {', '.join(FORMATS)} "
                                         f"(aliases: {', '.join(FORMAT_ALIASES)})")
    return text.lower()


def _joint_list(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError("give joint names separated by commas, e.g. LShoulderPitch,LElbowRoll")
    return names


def _expand_joints(wanted: Sequence[str], available: Sequence[str]) -> list[str]:
    """Joint names, where a name without its side (``ElbowRoll``) stands for both sides present."""
    out: list[str] = []
    for name in wanted:
        if name in available:
            matches = [name]
        else:
            matches = [a for a in available if a[1:] == name and a[0] in "LR"]
        if not matches:
            raise _UserError(f"--joints: no joint {name!r} in the demonstration; it has {', '.join(available)}")
        out += [m for m in matches if m not in out]
    return out


def _check_output_file(path: Path) -> None:
    """Refuse (before any work) an output that is a device, a symbolic link, a FIFO, a directory."""
    from ._files import check_output_file

    check_output_file(path)


#: How a learning option of :mod:`pcpg.options` is parsed on the command line (its ``cli`` metadata).
_OPTION_TYPES = {"int": int, "float": float, "str": str, "band": _band}


def _learning_fields() -> dict:
    """Every learning option with a flag: name -> (dataclass field, the methods that have it), in
    the order of pcpg.options.OPTIONS."""
    import dataclasses

    from .options import OPTIONS

    out: dict = {}
    for method, cls in OPTIONS.items():
        for f in dataclasses.fields(cls):
            if f.metadata.get("cli"):
                out.setdefault(f.name, (f, []))[1].append(method)
    return out


def _shown(value) -> str:
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def add_learning_arguments(p) -> None:
    """``--method`` and one flag per learning option of :mod:`pcpg.options` (``pcpg learn`` and
    ``learn-batch``): help, metavar and defaults come from the options classes."""
    if isinstance(p, _NotBuilt):  # a command that is not about to run: no need for the options
        return
    from .options import OPTIONS

    g = p.add_argument_group(
        "learning (pcpg.options; each flag names the methods it applies to, another method refuses it; "
        "gains and initial_frequencies are set from Python)")
    g.add_argument("--method", choices=tuple(OPTIONS), default="rsl",
                   help="rsl: repeated suggestion learning (default); pool: one fixed oscillator pool "
                        "(Righetti & Ijspeert 2006); afs: adaptive Fourier series baseline (Petric et al. 2011); "
                        "fourier: offline least-squares Fourier fit baseline")
    for name, (f, methods) in _learning_fields().items():
        kind = f.metadata["cli"]
        defaults = {m: getattr(OPTIONS[m](), name) for m in methods}
        if all(v is None for v in defaults.values()):
            default = ""
        elif len({_shown(v) for v in defaults.values()}) == 1:
            default = f" (default: {_shown(next(iter(defaults.values())))})"
        else:
            default = " (default: " + ", ".join(f"{m} {_shown(v)}" for m, v in defaults.items()) + ")"
        where = "all methods" if len(methods) == len(OPTIONS) else ", ".join(methods)
        kw = dict(choices=("rk4", "auto", "euler")) if kind == "integrator" else dict(type=_OPTION_TYPES[kind])
        g.add_argument("--" + name.replace("_", "-"), dest=f"learn_{name}", default=None,
                       metavar=f.metadata.get("metavar"), help=f"{where}: {f.metadata['help']}{default}", **kw)


def learning_options(args):
    """The options object of ``args.method`` from the learning flags given (pcpg.options checks the
    values); a flag of another method is refused."""
    import re

    from .errors import LearningError
    from .options import resolve_options

    fields = _learning_fields()
    given = {name: getattr(args, f"learn_{name}") for name in fields if getattr(args, f"learn_{name}", None) is not None}
    if str(given.get("reference_channel", "")).isdigit():  # an index rather than a joint name
        given["reference_channel"] = int(given["reference_channel"])
    for name in given:
        if args.method not in fields[name][1]:
            owners = " or ".join(f"--method {m}" for m in fields[name][1])
            raise _UsageError(f"--{name.replace('_', '-')} applies to {owners}, not to --method {args.method}")
    try:
        return resolve_options(args.method, given)
    except LearningError as exc:
        text = re.sub(r"\b(" + "|".join(given) + r")\b", lambda m: "--" + m.group(1).replace("_", "-"), str(exc))
        raise _UsageError(text) from None


#: The loader options ``pcpg learn`` and ``learn-batch`` offer as flags (keyword of
#: :func:`pcpg.load_demonstration` -> flag); messages that name the keyword name the flag instead.
LOADER_FLAGS = {"format": "--format", "arms": "--arms", "mirror": "--mirror", "frame_rate": "--frame-rate",
                "up_axis": "--up-axis", "units": "--units", "min_confidence": "--min-confidence",
                "angle_units": "--angle-units", "time_units": "--time-units", "joint_map": "--joint-map"}


def cli_message(message: str) -> str:
    """A loader's message for the command line: ``frame_rate=`` becomes ``--frame-rate``; an option
    without a flag (``joint_map=``) is marked as one of the Python interface."""
    import re

    from .errors import LOADER_OPTIONS

    def flag(m):
        name, eq = m.group(1), m.group(2)
        if name in LOADER_FLAGS:
            return LOADER_FLAGS[name] + ("" if eq == "=" else eq)
        return f"{name}= of pcpg.load_demonstration (Python; no flag)" if eq == "=" else m.group(0)

    return re.sub(r"\b(" + "|".join(LOADER_OPTIONS) + r")(=|\b(?= must))", flag, str(message))


def add_loader_arguments(p: argparse.ArgumentParser) -> None:
    """The loader options every command that reads recordings offers (besides --format, --arms,
    --mirror): see :func:`pcpg.load_demonstration` and docs/formats.md."""
    g = p.add_argument_group("reading the recording (see docs/formats.md)")
    g.add_argument("--frame-rate", type=_positive(), metavar="HZ",
                   help="frame rate of a file without timestamps (MSR: 15 by default), or a BVH Frame Time override")
    g.add_argument("--up-axis", metavar="AXIS", help="vertical axis of the file (y, +z, -y ...) when it has neither "
                                                     "hips nor spine (default: y up)")
    g.add_argument("--units", choices=("m", "cm", "mm"), help="position unit (default: detected from the shoulder width)")
    g.add_argument("--min-confidence", type=_fraction, metavar="X",
                   help="a point tracked with a lower confidence counts as missing (default: 0.5)")
    g.add_argument("--angle-units", choices=("rad", "deg"), help="unit of an angle table (default: rad)")
    g.add_argument("--time-units", choices=("s", "ms", "us"), help="unit of the timestamps (default: detected)")
    g.add_argument("--joint-map", type=_joint_map, metavar="NAME=POINT,...|FILE.json",
                   help="file joint names -> pcpg's points (LShoulder, LElbow, LWrist, ..., Hips, Spine) for names the "
                        "name table does not know, e.g. SHOU_L=LShoulder,SHOU_R=RShoulder; or a JSON object in a file")


def loader_options(args) -> dict:
    """Keyword options of :func:`pcpg.load_demonstration` from the flags of :func:`add_loader_arguments`."""
    out = {}
    for name in ("frame_rate", "up_axis", "units", "min_confidence", "angle_units", "time_units", "joint_map"):
        value = getattr(args, name, None)
        if value is not None:
            out[name] = value
    return out


def _joint_map(text: str) -> dict:
    """``NAME=POINT,NAME=POINT`` or the path of a JSON object of the same; the points are checked
    by the loader (its message names the entry)."""
    from ._files import loads_json, read_bytes

    if text.lower().endswith(".json"):
        try:  # a regular file of at most 1 MiB (a FIFO would block), JSON of any depth refused cleanly
            value = loads_json(read_bytes(text, "joint map", max_bytes=2**20).decode("utf-8"))
        except OSError as exc:  # read_bytes's own messages name the file
            raise argparse.ArgumentTypeError(f"cannot read {text}: {exc.strerror}" if exc.strerror else str(exc)) from None
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{text} is not JSON: {exc}") from None
        if not isinstance(value, dict):
            raise argparse.ArgumentTypeError(f"{text} must hold a JSON object of file name -> point")
        return value
    out = {}
    for item in text.split(","):
        name, eq, point = item.partition("=")
        if not eq or not name.strip() or not point.strip():
            raise argparse.ArgumentTypeError(f"{item!r} is not NAME=POINT (e.g. SHOU_L=LShoulder)")
        out[name.strip()] = point.strip()
    return out


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must lie in [0, 1], got {text}")
    return value


def _load_pattern(path: str):
    from .pattern import Pattern

    return Pattern.load(path)


def _rounds_of(provenance) -> list[dict]:
    """The learning rounds of a provenance, only those that are objects; [] for anything else."""
    rounds = provenance.get("rounds") if isinstance(provenance, dict) else None
    return [r for r in rounds if isinstance(r, dict)] if isinstance(rounds, list) else []


def _learn(demo, options, console: Console):
    """Run pcpg.learn on a Demonstration with its options (pcpg.options) and a progress bar; return
    the LearnResult."""
    from .learning import learn

    progress = Progress(console.err, enabled=not console.quiet)
    ok = False
    try:
        result = learn(demo, options=options, progress=progress)
        ok = True
    finally:
        progress.close(ok)
    return result


def _describe_demo(demo) -> str:
    fmt = demo.source.get("format", "?")
    return (f"{demo.n_frames} frames, {demo.duration:.1f} s at {demo.sample_rate:.1f} Hz ({fmt}), "
            f"{len(demo.joint_names)} joints: {', '.join(demo.joint_names)}")


def _held(demo, names: Sequence[str]) -> tuple[list[str], str]:
    """The joints of ``names`` that are constant in ``demo`` and ``LWristYaw, RWristYaw held at 0``
    (the angle they hold, deg); ([], "") when none is."""
    import numpy as np

    from .report import held_joints

    held = [n for n in held_joints(demo) if n in names]
    if not held:
        return [], ""
    values = {n: float(np.degrees(demo.angles[0, demo.joint_names.index(n)])) for n in held}
    if all(abs(v) < 0.05 for v in values.values()):
        return held, f"{', '.join(held)} held at 0"
    return held, ", ".join(f"{n} held at {v:.1f}\u00b0" for n, v in values.items())


def _learn_summary(result, demo=None) -> str:
    """The one line of a learned pattern: joints learned (and held), fundamental, components,
    rounds, simulated and wall time. How faithful it is comes on the next line
    (:func:`pcpg.fidelity.headline`)."""
    from .report import simulated_learning_time

    p = result.pattern
    comps = sum(len(p.components(i)) for i in range(p.n_channels))
    held, held_text = _held(demo, p.channel_names) if demo is not None else ([], "")
    n = p.n_channels - len(held)
    text = (f"learned {n} joint{'s' if n != 1 else ''}" + (f" ({held_text})" if held_text else "")
            + f": fundamental {p.fundamental:.4f} rad/s ({p.frequency_hz:.3f} Hz, "
            f"period {p.period:.3f} s), {comps} components")
    if result.rounds:
        text += f", {len(result.rounds)} rounds"
    sim_t = simulated_learning_time(result)
    if sim_t:
        text += f", {sim_t:.0f} s of simulated learning"
    return text + f", {result.wall_time:.1f} s"


def _fidelity_lines(result, demo, console: Console, indent: str = "") -> None:
    """The fidelity line of a learned pattern against its demonstration and the warnings a user
    can act on (:mod:`pcpg.fidelity`), the same figures the report shows."""
    from . import fidelity

    judged = fidelity.judge(result.pattern, demo)
    if judged is None:
        return
    console.result(f"{indent}fidelity: {fidelity.headline(judged)}")
    for line in fidelity.warnings(judged, result.pattern.channel_names, demo.cleaning):
        console.info(f"{indent}warning: {line}")


# ---------------------------------------------------------------------------------------------
# subcommands
# ---------------------------------------------------------------------------------------------
def cmd_learn(args, console: Console) -> int:
    from .loaders import load_demonstration

    t0 = time.perf_counter()
    options = learning_options(args)  # before any work
    out = Path(args.output)
    if out.is_dir():
        raise _UserError(f"-o {out}: is a directory; give a file name such as {out / 'pattern.json'}")
    if not out.parent.is_dir() and str(out.parent):
        raise _UserError(f"-o {out}: the directory {out.parent} does not exist")
    _check_output_file(out)
    report_dir = check_output_directory(args.report) if args.report else None
    demo = load_demonstration(args.recording, format=args.format, arms=args.arms, mirror=args.mirror,
                              **loader_options(args))
    if args.joints:
        demo = demo.select(_expand_joints(args.joints, demo.joint_names))
    console.info(f"{args.recording}: {_describe_demo(demo)}")
    from .cleaning import summary_lines

    for line in summary_lines(demo.cleaning, demo.joint_names):  # what cleaning cut, filled, clipped
        console.info("  " + line)
    console.detail(f"cleaning: {json.dumps(demo.cleaning, default=str)}")
    from .errors import LearningError

    try:
        result = _learn(demo, options, console)
    except LearningError as exc:
        # A hint names only what would work: the Fourier fit refuses what rsl refuses for too few
        # periods or no rhythm (the same checks), and the AFS baseline, which checks nothing, would
        # write a pattern of a rhythm that is not there.
        hint = " (on the command line: --min-hand-repeat 0)" if getattr(exc, "hand_repeat", None) is not None else ""
        if report_dir is not None:  # the report explains the demonstration and why it was not learned
            _failure_report(report_dir, demo, f"{exc}{hint}", args, console)
        message = str(exc)
        if not message.startswith(f"{args.recording}: ") and not message.startswith(f"{demo.source.get('path')}: "):
            message = f"{args.recording}: {message}"
        raise type(exc)(f"{message}{hint}") from None
    console.detail(f"options: {json.dumps(result.options, default=str)}")
    result, feasible, fitted = _feasible(result, args.fit_limits)
    collision = feasible.report.self_collision if feasible is not None else None
    html = None
    with atomic_file(out) as tmp:  # the pattern and the report are written both, or neither
        result.pattern.save(tmp)
        if report_dir is not None:
            from . import report as _report

            with atomic_directory(report_dir) as tmp_dir:
                html = _report.write_report(tmp_dir, demonstration=demo, learn_result=result,
                                            title=f"pcpg: learning {Path(args.recording).name}",
                                            self_collision=collision)
    if result.rounds:
        console.result(rounds_table(result.rounds))
    console.result(_learn_summary(result, demo))
    _fidelity_lines(result, demo, console)
    from .retarget import retargeting_line  # what retargeting left: Cartesian error, joints at a limit

    if (line := retargeting_line(demo.cleaning, demo.joint_names)) is not None:
        console.result(line)
    hands = result.options.get("hand_repeat")
    if hands:  # how far the demonstration is from the hands rule
        from .learning import hand_repetition_text

        console.result(f"hands: {hand_repetition_text(hands)}; at least "
                       f"{100 * result.options['min_hand_repeat']:.0f} % is asked (--min-hand-repeat)")
    if fitted is not None:
        scaled = ", ".join(f"{n} x{v:.2f}" for n, v in fitted["scale"].items())
        console.info(f"fitted to NAO's limits (--fit-limits): {scaled} about the offsets; recorded in the "
                     f"pattern's provenance (fit_limits)")
    if feasible is not None:
        for line in feasible.lines("as fitted" if fitted is not None else "as learned"):
            (console.info if not feasible.ok else console.result)(line)
    console.result(f"wrote {out} ({time.perf_counter() - t0:.1f} s)")
    if html is not None:
        console.result(f"report: {report_dir / html.name}")
    return EXIT_OK


def _feasible(result, fit: bool):
    """pcpg run-nao's pre-flight check of a learned pattern (:func:`pcpg.preflight.feasibility`)
    and, with ``fit`` and a refusal, the pattern scaled into NAO's limits. Returns ``(result,
    feasibility, fit record)``: the result carries the fitted pattern; feasibility is None when
    the channels are not NAO arm joints or dartpy is missing (nothing to check with)."""
    import dataclasses

    from . import nao
    from .errors import SimulationError
    from .preflight import feasibility, fit_to_limits

    names = result.pattern.channel_names
    if not names or any(n not in nao.JOINT_NAMES for n in names):
        return result, None, None
    try:
        feasible = feasibility(result.pattern)
        if not fit or feasible.ok:
            return result, feasible, None
        pattern, record = fit_to_limits(result.pattern, feasible)
        return dataclasses.replace(result, pattern=pattern), feasibility(pattern), record
    except SimulationError:
        return result, None, None


def _failure_report(report_dir: Path, demo, reason: str, args, console: Console) -> None:
    """Write the report of a demonstration that could not be learned and say where it is. A failure
    to write it is told on stderr and does not hide the learning error."""
    from . import report as _report
    from .options import DEFAULT_BAND_HZ

    try:
        with atomic_directory(report_dir) as tmp_dir:
            html = _report.write_failure_report(tmp_dir, demonstration=demo, reason=reason,
                                                band=args.learn_band or DEFAULT_BAND_HZ, method=args.method,
                                                title=f"pcpg: learning {Path(args.recording).name} failed")
    except Exception as exc:  # noqa: BLE001 - the learning error is the one to report
        if console.verbose:
            traceback.print_exc(file=console.err)
        console.info(f"{_PROG} learn: the report could not be written: {type(exc).__name__}: {one_line(str(exc), 'failed')}")
        return
    console.result(f"report: {report_dir / html.name} (why learning failed)")


def pattern_summary(pattern, path: str | None = None) -> dict:
    """A JSON-friendly description of a pattern (what ``pcpg inspect --json`` prints)."""
    prov = pattern.provenance
    channels = []
    for i, name in enumerate(pattern.channel_names):
        comps = pattern.components(i)
        channels.append({
            "name": name,
            "offset": float(pattern.offsets[i]),
            "components": [{"harmonic": int(k), "amplitude": float(a), "phase_rad": float(ph)} for k, a, ph in comps],
        })
    if not isinstance(prov, dict):
        prov = {"description": prov}
    rounds = _rounds_of(prov)
    source = prov.get("source")
    from .learned import kept_round

    final_error = _finite(kept_round(rounds).get("error")) if rounds else None
    summary = {
        "path": path,
        "fundamental_rad_s": pattern.fundamental,
        "fundamental_hz": pattern.frequency_hz,
        "period_s": pattern.period,
        "max_harmonic": pattern.max_harmonic,
        "channels": channels,
        "provenance": {
            "method": prov.get("method"),
            "source": source,
            "pcpg_version": prov.get("pcpg_version"),
            "rounds": len(rounds),
            "best_round": prov.get("best_round"),
            "final_error": final_error,
        },
    }
    return summary


def cmd_inspect(args, console: Console) -> int:
    pattern = _load_pattern(args.pattern)
    s = pattern_summary(pattern, args.pattern)
    if args.json:
        if args.full:
            s["provenance"] = pattern.provenance
        console.always(json.dumps(s, indent=2, default=str))
        return EXIT_OK
    lines = [f"pattern      {args.pattern}",
             f"fundamental  {s['fundamental_rad_s']:.4f} rad/s = {s['fundamental_hz']:.4f} Hz",
             f"period       {s['period_s']:.4f} s",
             f"channels     {len(s['channels'])}, harmonics up to {s['max_harmonic']}",
             ""]
    from . import nao

    angles = all(c["name"] in nao.JOINT_NAMES for c in s["channels"])  # joint angles in rad: show deg
    conv, unit = (math.degrees, " deg") if angles else ((lambda v: v), "")
    name_w = max([len(c["name"]) for c in s["channels"]] + [7])
    lines.append(f"  {'channel'.ljust(name_w)}  {'offset' + unit:>11}  components (harmonic: amplitude{unit} "
                 f"@ phase deg)")
    for c in s["channels"]:
        comps = "  ".join(f"{x['harmonic']}: {conv(x['amplitude']):.3g} @ {math.degrees(x['phase_rad']):.0f}"
                          for x in c["components"]) or "(constant)"
        lines.append(f"  {c['name'].ljust(name_w)}  {conv(c['offset']):11.2f}  {comps}")
    p = s["provenance"]
    src = p["source"] or {}
    lines.append("")
    lines.append(f"learned by   {one_line(p['method'] or 'unknown', 'failed')}"
                 + (f" (pcpg {one_line(p['pcpg_version'], 'failed')})" if p["pcpg_version"] else ""))
    if isinstance(src, dict) and src:
        where = src.get("path") or src.get("name") or "?"
        fmt = f" ({one_line(src['format'], 'failed')})" if src.get("format") else ""
        lines.append(f"from         {one_line(where, 'failed')}{fmt}")
    elif src:  # free-form: "recorded by hand"
        lines.append(f"from         {one_line(src, 'failed')}")
    if p["rounds"]:
        err = p["final_error"]
        kept = f", pattern from round {p['best_round']}" if p["best_round"] is not None else ""
        lines.append(f"rounds       {p['rounds']}{kept}"
                     + (f", its waveform error {float(err):.4f}" if err is not None else "")
                     + ("" if console.verbose else "  (--verbose: the table of rounds)"))
        if console.verbose:
            lines.append("")
            prov = pattern.provenance
            lines.append(rounds_table(_rounds_of(prov), full=True))
    console.always("\n".join(lines))
    return EXIT_OK


#: Most samples ``pcpg play`` writes (2000 s at 1 kHz: about 1 GB of CSV for ten joints).
MAX_PLAY_SAMPLES = 2_000_000
#: Bounds of ``pcpg play --dt`` (s), ``--speed`` and ``--amplitude``.
MIN_PLAY_DT, MAX_PLAY_DT = 1e-6, 1.0
MAX_PLAY_SPEED = 100.0
MAX_PLAY_AMPLITUDE = 100.0


def _play(pattern, duration: float, speed: float, amplitude: float, dt: float):
    import numpy as np

    from .pattern import PatternGenerator

    if not MIN_PLAY_DT <= dt <= MAX_PLAY_DT:
        raise _UserError(f"--dt {dt:g}: must be in [{MIN_PLAY_DT:g}, {MAX_PLAY_DT:g}] s")
    if not 0 <= speed <= MAX_PLAY_SPEED:
        raise _UserError(f"--speed {speed:g}: must be in [0, {MAX_PLAY_SPEED:g}]")
    if not 0 <= amplitude <= MAX_PLAY_AMPLITUDE:
        raise _UserError(f"--amplitude {amplitude:g}: must be in [0, {MAX_PLAY_AMPLITUDE:g}]")
    n = duration / dt
    if not n <= MAX_PLAY_SAMPLES:
        raise _UserError(f"--duration {duration:g} at --dt {dt:g} is {n:.3g} samples; at most {MAX_PLAY_SAMPLES:,} "
                         f"(e.g. --duration {MAX_PLAY_SAMPLES * dt:g})")
    if int(round(n)) < 1:
        raise _UserError(f"--duration {duration:g} is shorter than one step of --dt {dt:g}")
    w_max = pattern.fundamental * max(1, pattern.max_harmonic)  # the fastest harmonic (rad/s)
    from . import _core

    step = _core.PatternGenerator.MAX_PHASE_STEP  # rad: the most a harmonic may turn in one step
    if speed * w_max * dt > step:
        raise _UserError(
            f"--speed {speed:g} at --dt {dt:g}: the pattern's highest harmonic ({pattern.max_harmonic} x "
            f"{pattern.frequency_hz:.3g} Hz) would turn {speed * w_max * dt:.2g} rad per step, more than the "
            f"{step:g} rad the generator follows; use --speed {math.floor(100 * step / (w_max * dt)) / 100:g} or "
            f"less, or --dt {step / (speed * w_max):.2g} or less")
    try:
        gen = PatternGenerator(pattern, dt)
        gen.set_frequency_scale(speed)
        gen.set_amplitude_scale(amplitude)
    except ValueError as exc:
        raise _UserError(f"--dt {dt:g}, --speed {speed:g}: {exc}") from None
    start = (gen.time, gen.position.copy(), gen.velocity.copy(), gen.acceleration.copy(), gen.phase)
    traj = gen.run(int(round(n)))
    from .pattern import Trajectory

    traj = Trajectory(np.r_[start[0], traj.time], np.vstack([start[1], traj.position]),  # from t = 0
                      np.vstack([start[2], traj.velocity]), np.vstack([start[3], traj.acceleration]),
                      np.r_[start[4], traj.phase], traj.channel_names)
    if not all(np.isfinite(a).all() for a in (traj.position, traj.velocity, traj.acceleration)):
        raise _UserError("the played trajectory is not finite (the pattern's offsets or amplitudes are too large "
                         "for this --amplitude); nothing written")
    return traj


def limit_warnings(pattern, speed: float = 1.0, amplitude: float = 1.0, *, velocity: bool = True,
                   clipped: str = "") -> list[str]:
    """What NAO's limits say about playing ``pattern`` at ``speed`` and ``amplitude``, one sentence
    per joint that passes one: the position limit (which joint, how far, at which amplitude) and,
    with ``velocity``, the velocity limit (how fast, the speed that stays within it). ``clipped``:
    what then happens to the command, appended to the position sentences."""
    import numpy as np

    from . import nao
    from .sim.metrics import pattern_path

    phases = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)
    q, dq, _ = pattern_path(pattern, phases, amplitude)
    out = []
    for i, name in enumerate(pattern.channel_names):
        if name not in nao.JOINT_NAMES:
            continue
        j = nao.joint(name)
        hi, lo = float(q[:, i].max()), float(q[:, i].min())
        for value, limit, past in ((hi, j.upper, hi - j.upper), (lo, j.lower, j.lower - lo)):
            if past > 1e-6:
                out.append(f"at amplitude x{amplitude:g} {name} reaches {math.degrees(value):.1f}\u00b0, "
                           f"{math.degrees(past):.1f}\u00b0 past NAO's {'upper' if limit == j.upper else 'lower'} "
                           f"limit of {math.degrees(limit):.1f}\u00b0" + (f" ({clipped})" if clipped else ""))
        peak = float(np.max(np.abs(pattern.fundamental * dq[:, i])))
        if velocity and peak > 0 and speed * peak > j.velocity * (1 + 1e-9):
            out.append(f"speed x{speed:g} is beyond NAO's velocity limit on {name}: "
                       f"{math.degrees(speed * peak):.0f}\u00b0/s of {math.degrees(j.velocity):.0f}\u00b0/s "
                       f"(feasible up to x{j.velocity / peak:.2f})")
    return out


def cmd_play(args, console: Console) -> int:
    pattern = _load_pattern(args.pattern)
    out = Path(args.output)
    if out.is_dir() and not out.is_symlink():
        raise _UserError(f"-o {out}: is a directory; give a file name such as {out / 'trajectory.csv'}")
    _check_output_file(out)
    traj = _play(pattern, args.duration, args.speed, args.amplitude, args.dt)
    traj.save_csv(out)  # atomic: a temporary file renamed when complete
    for line in limit_warnings(pattern, args.speed, args.amplitude, clipped="the CSV holds it unclipped"):
        console.result(f"warning: {line}")
    console.result(f"wrote {out}: {traj.time.size} samples (t = 0 to {traj.time[-1]:g} s) of {pattern.n_channels} joints "
                   f"(position, velocity, acceleration), {args.duration:g} s at {1 / args.dt:g} Hz, "
                   f"speed x{args.speed:g}, amplitude x{args.amplitude:g}")
    return EXIT_OK


def _simulation_summary(metrics: dict) -> list[str]:
    fastest = metrics.get("max_speed_factor")
    feasible = (f"pattern feasible up to speed x{fastest:.2f} "
                f"({metrics['limited_by']}, {metrics.get(metrics['limited_by'] + '_limiting_joint', '?')})"
                if fastest is not None else "no speed limit (the pattern does not move the joints)")
    lines = [f"tracking     worst RMS error {metrics['rms_error_deg_worst']:.2f} deg, "
             f"worst max error {metrics['max_error_deg_worst']:.2f} deg",
             f"limits       {feasible}; "
             f"torque saturated {100 * metrics['saturation_share_any']:.1f} % of the time"]
    drum = metrics.get("drum")
    if drum:
        jit = drum.get("timing_jitter_s")
        lines.append(f"drum         {drum['hits']} hits of {drum['expected_hits']} expected "
                     f"({drum['missed']} missed, {drum['extra']} extra)"
                     + (f", timing jitter {1000 * jit:.1f} ms" if jit is not None and math.isfinite(jit) else ""))
    if metrics.get("beyond_max_speed"):
        lim = metrics.get("limited_by", "?")
        what = {"velocity": "the joints' speed is capped: expect them to lag the command",
                "effort": "expect saturated torques and lagging joints"}.get(lim, "expect lagging joints")
        lines.append(f"warning      speed x{metrics['speed']:g} is beyond NAO's {lim} limit for this pattern "
                     f"(feasible up to x{metrics['max_speed_factor']:.2f}, "
                     f"{metrics.get(lim + '_limiting_joint', '?')}): {what}")
    sc = metrics.get("self_collision")
    if sc and sc.get("checked"):
        from .preflight import collision_lines

        found = collision_lines(sc, "")
        lines.append("self-contact " + ("none" if not found else "; ".join(found[:3])
                                         + (f" (+{len(found) - 3} more pairs)" if len(found) > 3 else "")))
    pre = metrics.get("preflight")
    if pre:
        lines.append("pre-flight   passed (limits and self-collision, as pcpg run-nao checks them)" if pre["ok"] else
                     f"pre-flight   {len(pre['problems'])} problem{'s' if len(pre['problems']) != 1 else ''}: "
                     "pcpg run-nao would refuse this pattern at this speed and amplitude")
        lines += [f"               {p}" for p in pre["problems"]]
    rtf = metrics.get("real_time_factor")
    lines.append(f"speed        simulated {metrics['duration_s']:.1f} s in {metrics['wall_time_s']:.1f} s"
                 + (f" (x{rtf:.1f} real time)" if rtf is not None else ""))
    return lines


def _save_simulation(result, directory: Path, gif_frames: int = 250) -> dict:
    from .sim import render

    paths = result.save(directory, gif=False, stills=3, plots=True)
    paths["gif"] = render.animate(result, directory / "robot.gif", max_frames=gif_frames)
    return paths


def _simulate(pattern, duration, scene, speed, amplitude):
    from .sim import simulate

    return simulate(pattern, duration, scene=scene, speed=speed, amplitude=amplitude)


def cmd_simulate(args, console: Console) -> int:
    from . import report as _report

    pattern = _load_pattern(args.pattern)
    scene = None if args.scene == "none" else args.scene
    out = check_output_directory(args.output)
    console.info(f"simulating {args.duration:g} s of {args.pattern} on NAO (scene: {args.scene}, "
                 f"speed x{args.speed:g}, amplitude x{args.amplitude:g}) ...")
    result = _simulate(pattern, args.duration, scene, args.speed, args.amplitude)
    from .preflight import check as _preflight  # what pcpg run-nao would check, at this speed and amplitude

    result.metrics["preflight"] = _preflight(pattern, args.speed, args.amplitude, drumsticks=scene == "drum").to_dict()
    with atomic_directory(out) as tmp:
        _save_simulation(result, tmp, gif_frames=60 if args.quick else 250)
        if not args.no_report:
            what = "NAO drumming" if result.pad is not None else "NAO playing"
            _report.write_report(tmp, pattern=pattern, simulation=result,
                                 title=f"pcpg simulation: {what} {Path(args.pattern).name}",
                                 self_collision=result.metrics["preflight"]["self_collision"])
    for line in _simulation_summary(result.metrics):
        console.result(line)
    for line in limit_warnings(pattern, args.speed, args.amplitude, velocity=False,
                               clipped="the simulation clips the command at the limit"):
        console.result(f"warning      {line}")
    console.result(f"wrote {out}/" + ("" if args.no_report else f"  (report: {out / 'report.html'})"))
    return EXIT_OK


def cmd_run_nao(args, console: Console) -> int:
    from . import nao_runner

    pattern = _load_pattern(args.pattern)
    if args.url is None and args.dry_run is None:
        raise _UsageError("give --url tcp://HOST:9559 (the robot) or --dry-run PLAN.json (the plan, no robot)")
    for out in (args.dry_run, args.log):
        if out is not None:
            _check_output_file(Path(out))
    opts = nao_runner.RunOptions(
        mode=args.mode, periods=args.periods, speed=args.speed, amplitude=args.amplitude,
        max_speed=args.max_speed, max_amplitude=args.max_amplitude, rate=args.rate,
        move_fraction=args.move_fraction, force=args.force, drumsticks=not args.no_sticks,
        control=args.control, duration=args.duration, keys=args.keys)
    def warn(message: str) -> None:  # the pre-flight problems show even with --quiet
        print(message, file=console.err, flush=True)

    if args.dry_run is not None:
        summary = nao_runner.plan(pattern, opts, console.info, warn)
        summary.update(pattern=args.pattern, url=args.url, dry_run=True)
        nao_runner.write_json(args.dry_run, summary)
        console.result(f"wrote the plan {args.dry_run}: {len(summary['calls'])} ALMotion calls over "
                       f"{summary['calls'][-1]['t'] + summary['calls'][-1].get('duration_s', 0.0):.1f} s "
                       f"({args.mode} mode); nothing was connected")
        return EXIT_OK
    opts.validate()
    if args.keys:
        nao_runner.check_keys()
    console.info(f"connecting to {args.url} ...")
    motion = nao_runner.QiMotion(args.url)
    try:
        summary = nao_runner.run(pattern, motion, opts, console.info, warn=warn)
    finally:
        if args.log is not None:
            nao_runner.write_json(args.log, {"pattern": args.pattern, "url": args.url, "mode": args.mode,
                                             "calls": motion.calls})
    if summary["stopped"]:
        console.result(f"{summary['stopped']}: ramped down and returned to the start pose")
        return 130 if summary["interrupted"] else EXIT_OK
    console.result(f"done: {args.mode} run of {args.pattern} on {args.url}, back at the start pose")
    return EXIT_OK


def cmd_demo(args, console: Console) -> int:
    from . import report as _report
    from .builtin_demo import write_default_recording
    from .loaders import load_demonstration

    t_start = time.perf_counter()
    out = check_output_directory(args.output)
    duration = args.duration if args.duration is not None else (4.0 if args.quick else 10.0)
    from .sim.simulate import MAX_STEPS

    if duration > MAX_STEPS * 0.001:  # checked before learning: the simulation at 1 kHz would refuse it
        raise _UserError(f"--duration {duration:g}: at most {MAX_STEPS * 0.001:g} s (the simulation runs at 1 kHz)")
    timings = {}
    steps = 5

    def step(k, text):
        console.info(f"[{k}/{steps}] {text}")

    with atomic_directory(out) as tmp:
        t = time.perf_counter()
        rec = tmp / "drumming.kinect.txt"
        meta = write_default_recording(rec, seed=args.seed)
        demo = load_demonstration(rec, format="kinect")
        demo = type(demo)(demo.time, demo.angles, demo.joint_names,
                          dict(demo.source, path=str(out / rec.name), generated=meta), demo.cleaning)
        timings["load"] = time.perf_counter() - t
        step(1, f"recording: generated a Kinect drumming recording ({meta['frames']} frames at 30 fps, "
                f"{meta['frequency_hz']:.3f} Hz, {meta['lost_frames']} frames lost) -> {out / rec.name}")
        # WristYaw is not observable from skeleton points (held at 0): learn the joints that move
        moving = [n for i, n in enumerate(demo.joint_names) if float(demo.angles[:, i].std()) > 1e-6]
        learned_demo = demo.select(moving)
        held = [n for n in demo.joint_names if n not in moving]
        step(2, f"cleaned and retargeted onto NAO's arms: {demo.n_frames} frames, {demo.duration:.1f} s at "
                f"{demo.sample_rate:.1f} Hz; {len(moving)} joints move"
                + (f" ({', '.join(held)} held: a skeleton cannot see it)" if held else ""))
        from .cleaning import summary_lines

        for line in summary_lines(demo.cleaning, demo.joint_names):  # what cleaning cut and filled
            console.info("      " + line)
        t = time.perf_counter()
        step(3, "learning (repeated suggestion) ...")
        result = _learn(learned_demo, None, console)
        timings["learn"] = time.perf_counter() - t
        result.pattern.save(tmp / "pattern.json")
        if result.rounds:
            console.info(rounds_table(result.rounds))
        console.info("      " + _learn_summary(result, learned_demo))
        _fidelity_lines(result, learned_demo, Console(console.verbosity, out=console.err, err=console.err), "      ")
        t = time.perf_counter()
        traj = _play(result.pattern, duration, 1.0, 1.0, 0.001)
        traj.save_csv(tmp / "trajectory.csv")
        timings["play"] = time.perf_counter() - t
        step(4, f"played the pattern for {duration:g} s at 1 kHz -> {out / 'trajectory.csv'}")
        t = time.perf_counter()
        step(5, f"simulating {duration:g} s on NAO with the drum ...")
        sim = _simulate(result.pattern, duration, "drum", 1.0, 1.0)
        timings["simulate"] = time.perf_counter() - t
        for line in _simulation_summary(sim.metrics):
            console.info("      " + line)
        t = time.perf_counter()
        console.info("      saving the simulation (metrics, plots, GIF) ...")
        _save_simulation(sim, tmp / "simulation", gif_frames=100 if args.quick else 250)
        timings["saving the simulation"] = time.perf_counter() - t
        console.info("      drawing the report ...")
        t = time.perf_counter()
        timings["total before the report"] = time.perf_counter() - t_start
        html = _report.write_report(
            tmp, demonstration=demo, learn_result=result, pattern=result.pattern, simulation=sim,
            simulation_dir="simulation", recording=rec.name, generated=meta, timings=timings,
            commands=[f"pcpg learn {rec.name} --joints {','.join(moving)} -o pattern.json",
                      "pcpg inspect pattern.json",
                      f"pcpg play pattern.json --duration {duration:g} -o trajectory.csv",
                      f"pcpg simulate pattern.json --scene drum --duration {duration:g} -o simulation"],
            title="pcpg demo: NAO learns to drum from a (generated) Kinect recording")
    console.result(f"report: {out / html.name}  ({time.perf_counter() - t_start:.0f} s)")
    console.info(f"open {(out / html.name).resolve().as_uri()} in a browser")
    return EXIT_OK


# ---------------------------------------------------------------------------------------------
# parser
# ---------------------------------------------------------------------------------------------
_EPILOG = """\
examples:
  pcpg demo                                   the whole pipeline on the built-in drumming demonstration
  pcpg learn wave.txt --arms right -o wave.json
  pcpg inspect wave.json
  pcpg play wave.json --speed 1.5 -o wave.csv
  pcpg simulate wave.json --scene none -o wave-sim/
  pcpg learn-batch recordings/ -o patterns/     every recording of a folder, in parallel

exit codes: 0 success, 1 a problem with the input (the message says which), 2 wrong usage.
"""


def _version_text() -> str:
    try:
        from ._version import __version__
    except ImportError:  # the C++ core is missing; the version still is known
        __version__ = "unknown"
    return f"{_PROG} {__version__}"


#: The subcommands, in the order of ``pcpg --help``.
COMMANDS = ("learn", "learn-batch", "inspect", "play", "simulate", "run-nao", "demo")
_BATCH_HELP = "learn every recording in a folder, in parallel (Dask)"


class _NotBuilt:
    """Stands in for the parser of a command that is not about to run: its arguments (and what
    they import: the learning options load numpy and the core) are not built."""

    def __getattr__(self, name):
        return lambda *args, **kwargs: self


def build_parser(command: str | None = "*") -> argparse.ArgumentParser:
    """The argparse parser of the ``pcpg`` command. ``command``: the subcommand whose arguments
    are built ("*": all of them; None: none, enough for ``--help`` and ``--version``); every
    subcommand is listed either way."""
    common = argparse.ArgumentParser(add_help=False)
    g = common.add_argument_group("output")
    g.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const=-1, default=argparse.SUPPRESS,
                   help="print only errors")
    g.add_argument("-v", "--verbose", dest="verbosity", action="store_const", const=1, default=argparse.SUPPRESS,
                   help="print more, and the traceback of an error")

    parser = argparse.ArgumentParser(
        prog=_PROG, parents=[common], formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Learn rhythmic robot skills from a human demonstration with adaptive Hopf oscillators, "
                    "play them back as a limit cycle, and run them on a simulated NAO.",
        epilog=_EPILOG)
    parser.add_argument("--version", action="version", version=_version_text())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    sub.required = True

    def add(name, help, description, func):
        if command not in ("*", name):
            sub.add_parser(name, help=help)
            return _NotBuilt()
        p = sub.add_parser(name, parents=[common], help=help, description=description,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(func=func)
        return p

    from .formats import FORMAT_ALIASES, FORMATS

    p = add("learn", "learn a pattern from a recording",
            "Load a recording, retarget it onto NAO's arms, learn its rhythm and write a pattern file.\n"
            f"Formats: {', '.join(FORMATS)} (detected when --format is not given; see docs/formats.md).",
            cmd_learn)
    p.add_argument("recording", metavar="RECORDING", help="the recording file")
    p.add_argument("--format", type=_format_arg, metavar="FORMAT",
                   help=f"recording format: {', '.join(FORMATS)} (or an alias: {', '.join(FORMAT_ALIASES)}); "
                        "default: detected")
    p.add_argument("--arms", choices=("left", "right", "both"), default="both", help="NAO arms to learn (default: both)")
    p.add_argument("--mirror", action="store_true", help="the robot mirrors the person (its left follows their right)")
    p.add_argument("--joints", type=_joint_list, metavar="J,...",
                   help="only these joints, e.g. LShoulderPitch,LElbowRoll; a name without L/R means both sides")
    add_learning_arguments(p)
    add_loader_arguments(p)
    p.add_argument("-o", "--output", default="pattern.json", metavar="PATTERN.json",
                   help="pattern file to write (default: pattern.json)")
    p.add_argument("--report", metavar="DIR",
                   help="also write an HTML report (demonstration vs pattern, period estimate, learning rounds) "
                        "into DIR; when learning fails, a report of the demonstration and why")
    p.add_argument("--fit-limits", action="store_true",
                   help="when pcpg run-nao's pre-flight check would refuse the pattern, scale the joints that "
                        "pass NAO's limits just into them (others kept; all of them if effort or self-collision "
                        "still fail) and record it in the pattern's provenance")

    if command in ("*", "learn-batch"):
        add_batch_parser(sub, parents=[common]).set_defaults(func=_run_batch)
    else:
        sub.add_parser("learn-batch", help=_BATCH_HELP)

    p = add("inspect", "describe a pattern file",
            "Print a pattern's fundamental frequency, period, channels, components and provenance.", cmd_inspect)
    p.add_argument("pattern", metavar="PATTERN.json")
    p.add_argument("--json", action="store_true",
                   help="machine-readable JSON on stdout: a description of the pattern, not a pattern file "
                        "(play and simulate refuse it, and say so)")
    p.add_argument("--full", action="store_true", help="with --json: the whole provenance (learning log)")

    p = add("play", "play a pattern into a trajectory CSV",
            "Run the pattern generator (the limit cycle) at a fixed step and write time, phase and the\n"
            "position, velocity and acceleration of every joint as CSV (rad, rad/s, rad/s^2).", cmd_play)
    p.add_argument("pattern", metavar="PATTERN.json")
    p.add_argument("--duration", type=_positive(), default=10.0, metavar="S", help="seconds to play (default: 10)")
    p.add_argument("--speed", type=_positive(float, allow_zero=True), default=1.0, metavar="X",
                   help="frequency scale (default: 1)")
    p.add_argument("--amplitude", type=_positive(float, allow_zero=True), default=1.0, metavar="X",
                   help="amplitude scale (default: 1)")
    p.add_argument("--dt", type=_positive(), default=0.001, metavar="S", help="step in seconds (default: 0.001)")
    p.add_argument("-o", "--output", default="trajectory.csv", metavar="TRAJECTORY.csv",
                   help="CSV file to write (default: trajectory.csv)")

    p = add("simulate", "run a pattern on the simulated NAO",
            "Play the pattern on NAO's arms in DART (1 kHz computed-torque servo) and write metrics,\n"
            "trajectories, plots, a GIF and report.html into a directory.", cmd_simulate)
    p.add_argument("pattern", metavar="PATTERN.json")
    p.add_argument("--scene", choices=("drum", "none"), default="none",
                   help="none: the arms alone in free space (default); drum: drumsticks and a pad placed "
                        "under the sticks' lowest points, hits measured")
    p.add_argument("--duration", type=_positive(), default=10.0, metavar="S", help="simulated seconds (default: 10)")
    p.add_argument("--speed", type=_positive(), default=1.0, metavar="X", help="frequency scale (default: 1)")
    p.add_argument("--amplitude", type=_positive(float, allow_zero=True), default=1.0, metavar="X",
                   help="amplitude scale (default: 1)")
    p.add_argument("--quick", action="store_true", help="a shorter GIF")
    p.add_argument("--no-report", action="store_true", help="no report.html")
    p.add_argument("-o", "--output", default="simulation", metavar="DIR", help="directory to write (default: simulation/)")

    p = add("run-nao", "run a pattern on a real NAO (NAOqi, needs pcpg[nao])",
            "Run the pattern on a NAO over NAOqi's messaging (the qi package: pip install 'pcpg[nao]'),\n"
            "after a pre-flight check of limits and self-collision (refused unless --force). See docs/nao.md.\n"
            "timeline: one angleInterpolation call with exact times; stream: the pattern generator at\n"
            "--rate, setAngles, speed and amplitude changed through --control. Ctrl-C ramps down and returns\n"
            "to the start pose.", cmd_run_nao)
    p.add_argument("pattern", metavar="PATTERN.json")
    p.add_argument("--url", metavar="tcp://HOST:9559", help="the robot's NAOqi address")
    p.add_argument("--mode", choices=("timeline", "stream"), default="timeline", help="default: timeline")
    p.add_argument("--periods", type=_positive(int), default=10, metavar="N",
                   help="cycles to play, the first ramping in and the last out (default: 10)")
    p.add_argument("--duration", type=_positive(), metavar="S", help="stream: seconds of rhythm instead of --periods")
    p.add_argument("--speed", type=_positive(), default=1.0, metavar="X", help="frequency scale (default: 1)")
    p.add_argument("--amplitude", type=_positive(), default=1.0, metavar="X", help="amplitude scale (default: 1)")
    p.add_argument("--max-speed", type=_positive(), metavar="X",
                   help="stream: the largest speed the control file may ask (checked; default: --speed)")
    p.add_argument("--max-amplitude", type=_positive(), metavar="X",
                   help="stream: the largest amplitude the control file may ask (checked; default: --amplitude)")
    p.add_argument("--rate", type=_positive(), default=50.0, metavar="HZ",
                   help="stream commands / timeline key frames per second (default: 50, ALMotion's cycle)")
    p.add_argument("--move-fraction", type=_positive(), default=0.1, metavar="F",
                   help="fraction of max speed for the move to the start pose (default: 0.1)")
    p.add_argument("--control", metavar="FILE",
                   help='stream: a JSON file read while running: {"speed": 1.2, "amplitude": 0.8, "stop": true}')
    p.add_argument("--keys", action="store_true",
                   help="stream: keys on the terminal: + / - speed, ] / [ amplitude, q stop")
    p.add_argument("--no-sticks", action="store_true", help="no drumsticks in the hands (self-collision check)")
    p.add_argument("--force", action="store_true", help="run even when the pre-flight check finds problems")
    p.add_argument("--dry-run", metavar="PLAN.json", help="write the plan (every call with its time); connect nothing")
    p.add_argument("--log", metavar="LOG.json", help="write every call sent to the robot, with its time")

    p = add("demo", "the whole pipeline on the built-in drumming demonstration",
            "Generate a Kinect recording of a person drumming, load it, retarget it onto NAO, learn it\n"
            "(repeated suggestion), play it, simulate NAO drumming, and write an HTML report.", cmd_demo)
    p.add_argument("-o", "--output", default="pcpg-demo", metavar="DIR", help="directory to write (default: pcpg-demo/)")
    p.add_argument("--duration", type=_positive(), default=None, metavar="S",
                   help="seconds of playback and simulation (default: 10, 4 with --quick)")
    p.add_argument("--quick", action="store_true", help="shorter simulation and GIF")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the generated recording (default: 0)")
    return parser


# ---------------------------------------------------------------------------------------------
# pcpg learn-batch (the command line face of pcpg.batch)
# ---------------------------------------------------------------------------------------------
def add_batch_parser(subparsers, parents: Iterable[argparse.ArgumentParser] = ()) -> argparse.ArgumentParser:
    """Add the ``learn-batch`` subcommand to an argparse subparsers object; return its parser.

    The parser's ``func`` default takes ``(args, console=None)`` and calls :func:`run_batch`.
    """
    from .batch import DEFAULT_TIMEOUT, MAX_TIMEOUT, RECORDING_SUFFIXES
    from .formats import FORMAT_ALIASES, FORMATS

    p = subparsers.add_parser(
        "learn-batch", parents=list(parents), formatter_class=argparse.RawDescriptionHelpFormatter,
        help=_BATCH_HELP,
        description="Learn every recording under DIR in parallel on a Dask cluster (local worker processes by\n"
                    "default, or --scheduler ADDRESS) and write one pattern per recording, summary.json,\n"
                    "summary.csv and manifest.json into OUTDIR. A failed recording does not stop the others;\n"
                    "a rerun skips recordings whose pattern is up to date (same content and options), and\n"
                    "duplicate recordings are learned once. Exit code 1 when any recording failed.")
    p.add_argument("directory", metavar="DIR", help="folder of recordings (searched recursively)")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="folder for patterns and the summary")
    p.add_argument("--workers", type=_positive(int), default=None, metavar="N",
                   help="local worker processes (default: the number of CPUs, at most 8)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--pattern", default=None, metavar="GLOB",
                   help=f"which files are recordings, e.g. '**/*.bvh' (default: files ending in "
                        f"{', '.join(RECORDING_SUFFIXES)})")
    p.add_argument("--format", type=_format_arg, metavar="FORMAT",
                   help=f"recording format: {', '.join(FORMATS)} (or an alias: {', '.join(FORMAT_ALIASES)}); "
                        "default: detected per file")
    p.add_argument("--arms", choices=("left", "right", "both"), default="both", help="NAO arms to learn (default: both)")
    p.add_argument("--mirror", action="store_true", help="the robot mirrors the person")
    add_learning_arguments(p)
    add_loader_arguments(p)
    p.add_argument("--timeout", type=_batch_timeout, default=DEFAULT_TIMEOUT, metavar="SECONDS",
                   help=f"time limit per recording; one that takes longer is reported as failed "
                        f"(default: {DEFAULT_TIMEOUT:g}, at most {MAX_TIMEOUT:g}; 0: no limit)")
    p.set_defaults(func=lambda args, console=None: run_batch(args))
    return p


def _batch_timeout(text: str) -> float | None:
    from .batch import MAX_TIMEOUT

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if value == 0:
        return None
    if not 0 < value <= MAX_TIMEOUT:
        raise argparse.ArgumentTypeError(f"must be > 0 and <= {MAX_TIMEOUT:g} s (0: no limit), got {text}")
    return value


def run_batch(args) -> int:
    """Run ``pcpg learn-batch`` from parsed arguments; return the exit code (0: all recordings
    learned or up to date, 1: a recording failed or the batch could not run)."""
    from .batch import DEFAULT_TIMEOUT, SUMMARY_CSV, SUMMARY_JSON, learn_batch
    from .errors import PcpgError

    verbosity = getattr(args, "verbosity", 0)
    load = {"arms": args.arms, "mirror": bool(args.mirror)}
    if args.format:
        load["format"] = args.format
    load.update(loader_options(args))
    try:
        options = learning_options(args)
    except _UsageError as exc:
        print(f"pcpg learn-batch: error: {exc}", file=sys.stderr, flush=True)
        return EXIT_USAGE
    try:
        report = learn_batch(args.directory, args.output, workers=args.workers, scheduler=args.scheduler,
                             pattern=args.pattern, load_options=load, progress=verbosity >= 0 and sys.stderr,
                             timeout=getattr(args, "timeout", DEFAULT_TIMEOUT), options=options)
    except (PcpgError, OSError) as exc:
        print(f"pcpg learn-batch: error: {cli_message(one_line(exc, 'failed'))}", file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        print("\npcpg learn-batch: interrupted", file=sys.stderr, flush=True)
        return 130
    if verbosity >= 0:
        print(cli_message(report.table()), flush=True)  # the reasons name the flags
        print(f"wrote {Path(args.output) / SUMMARY_JSON} and {SUMMARY_CSV}", flush=True)
    return 0 if report.ok else 1


def _run_batch(args, console: Console) -> int:
    args.verbosity = console.verbosity
    return run_batch(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (the console script exits with it)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    named = next((a for a in argv if not a.startswith("-")), None)  # only -q / -v come before it
    parser = build_parser(named if named in COMMANDS else None)  # import only what the command needs
    if all(a in ("-q", "--quiet", "-v", "--verbose") for a in argv):
        parser.print_help(sys.stderr)  # no command: show what there is
        print(f"\n{_PROG}: error: give a command, e.g. '{_PROG} demo'", file=sys.stderr)
        return EXIT_USAGE
    args = parser.parse_args(argv)
    console = Console(getattr(args, "verbosity", 0))
    from .errors import PcpgError

    try:
        return args.func(args, console)
    except BrokenPipeError:  # the reader of stdout went away (``pcpg inspect p.json | head``)
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except OSError:
            pass
        return EXIT_FAILURE
    except (PcpgError, _UserError, OSError) as exc:
        if console.verbose:
            traceback.print_exc(file=console.err)
        message = str(exc) if not isinstance(exc, OSError) or not exc.filename else \
            f"{exc.filename}: {exc.strerror or exc}"
        kind = "" if isinstance(exc, (PcpgError, _UserError)) else f"{type(exc).__name__}: "
        if args.command in ("learn", "learn-batch"):
            message = cli_message(message)  # name the flags, not the Python keywords
        print(f"{_PROG} {args.command}: error: {kind}{one_line(message, 'failed')}", file=console.err, flush=True)
        return EXIT_USAGE if isinstance(exc, _UsageError) else EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"\n{_PROG} {args.command}: interrupted", file=console.err, flush=True)
        return 130
    except Exception as exc:  # a bug: still one line (and exit 1), the traceback with --verbose
        if console.verbose:
            traceback.print_exc(file=console.err)
        print(f"{_PROG} {args.command}: internal error: {type(exc).__name__}: {one_line(str(exc), 'failed')} "
              f"(a bug in pcpg; --verbose shows the traceback)", file=console.err, flush=True)
        return EXIT_FAILURE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
