"""Learn a whole folder of recordings at once, in parallel, with Dask distributed.

:func:`learn_batch` finds every recording under a directory, learns each one on a Dask cluster —
a :class:`distributed.LocalCluster` of worker processes on this machine by default, or an existing
scheduler given by its address — and writes one pattern file per recording plus a summary
(``summary.json``, ``summary.csv``) and a manifest into the output directory.

* One recording that fails (unreadable, no rhythm, too short...) never stops the others; it is
  reported with its reason.
* Reruns are resumable: a recording whose pattern file already holds the same source content
  (sha256 of the file) and the same options in its provenance is skipped, and so is a recording
  that failed for a reason in the data (recorded in ``manifest.json``) with the same content and
  options. Failures of the machinery (a worker that died) are retried.
* Recordings with identical content are learned once; the others are reported as duplicates
  of the first (in sorted path order) and point to its pattern.
* Workers receive the recording's bytes and return the pattern's JSON text, so a remote cluster
  needs no shared file system; only this process reads and writes files.

The command line face (in :mod:`pcpg.cli`) is ``pcpg learn-batch DIR -o OUTDIR [--workers N] [--scheduler ADDRESS]``
(:func:`add_parser`, :func:`run`).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import logging
import os
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence, TextIO

from .errors import one_line

__all__ = ["learn_batch", "BatchReport", "BatchItem", "RECORDING_SUFFIXES"]

#: File name endings taken as recordings when no ``pattern`` is given (case-insensitive).
RECORDING_SUFFIXES = (".txt", ".csv", ".tsv", ".bvh", ".trc", ".c3d", ".skeleton", ".dat")
MANIFEST = "manifest.json"
SUMMARY_JSON = "summary.json"
SUMMARY_CSV = "summary.csv"
_PATTERN_SUFFIX = ".pattern.json"
_MANIFEST_VERSION = 1

# Statuses of a recording in a report.
LEARNED, UP_TO_DATE, DUPLICATE, FAILED = "learned", "up to date", "duplicate", "failed"


@dataclass
class BatchItem:
    """What happened to one recording.

    Attributes
    ----------
    recording : str
        Path relative to the input directory.
    status : str
        ``"learned"`` (this run), ``"up to date"`` (pattern of an earlier run reused),
        ``"duplicate"`` (same content as ``duplicate_of``) or ``"failed"``.
    reason : str
        Why it failed (empty otherwise).
    retry : bool
        For a failure: whether a rerun tries again (False when the data is at fault).
    pattern : str or None
        Pattern file relative to the output directory.
    fidelity_error, fidelity_ratio, faithful, warning
        How the robot moves against the person, cycle by cycle (:func:`pcpg.metrics.cycle_fidelity`,
        as ``pcpg learn`` shows it): the error, its ratio to the person's own cycle-to-cycle
        variation, whether the pattern is faithful, and the warnings (:func:`pcpg.fidelity.warnings`,
        "; "-joined) when it is not. None when the recording holds less than one period.
    """

    recording: str
    status: str
    sha256: str
    reason: str = ""
    retry: bool = False
    pattern: str | None = None
    duplicate_of: str | None = None
    fundamental_hz: float | None = None
    joints: int | None = None
    components: int | None = None
    fidelity_error: float | None = None
    fidelity_ratio: float | None = None
    faithful: bool | None = None
    warning: str = ""
    learn_time_s: float | None = None
    frames: int | None = None


#: The figures of a learned recording, in the manifest, the summary and the items.
_FIGURES = ("fundamental_hz", "joints", "components", "fidelity_error", "fidelity_ratio", "faithful", "warning")


@dataclass
class BatchReport:
    """Result of :func:`learn_batch`.

    Attributes
    ----------
    items : list of BatchItem
        One per recording, in sorted path order.
    ignored : list of str
        Files under the directory that are not recordings (by their suffix).
    computed : int
        Recordings sent to the workers in this run (0 when everything was up to date).
    wall_time : float
        Seconds for the whole batch, cluster start included.
    """

    directory: str
    output_dir: str
    items: list[BatchItem]
    ignored: list[str] = field(default_factory=list)
    computed: int = 0
    wall_time: float = 0.0
    workers: int = 0
    scheduler: str = ""
    options: dict = field(default_factory=dict)

    def _count(self, status: str) -> int:
        return sum(1 for i in self.items if i.status == status)

    @property
    def learned(self) -> int:
        return self._count(LEARNED)

    @property
    def up_to_date(self) -> int:
        return self._count(UP_TO_DATE)

    @property
    def duplicates(self) -> int:
        return self._count(DUPLICATE)

    @property
    def failed(self) -> list[BatchItem]:
        return [i for i in self.items if i.status == FAILED]

    @property
    def ok(self) -> bool:
        """True when no recording failed."""
        return not self.failed

    @property
    def throughput(self) -> float:
        """Recordings computed per minute of wall time."""
        return 60.0 * self.computed / self.wall_time if self.wall_time > 0 else 0.0

    def totals(self) -> dict:
        return {"recordings": len(self.items), "learned": self.learned, "up_to_date": self.up_to_date,
                "duplicates": self.duplicates, "failed": len(self.failed), "ignored": len(self.ignored),
                "computed": self.computed}

    def table(self) -> str:
        """The summary table as text."""
        head = ["recording", "status", "Hz", "joints", "comps", "fidelity", "x var.", "time s", "note"]
        rows = []
        for i in self.items:
            note = i.reason if i.status == FAILED else (f"= {i.duplicate_of}" if i.duplicate_of else "")
            if i.status != FAILED and i.warning:
                note = (note + "; " if note else "") + i.warning
            rows.append([i.recording, i.status, _fmt(i.fundamental_hz, "{:.3f}"), _fmt(i.joints, "{}"),
                         _fmt(i.components, "{}"), _fmt(i.fidelity_error, "{:.3f}"), _fmt(i.fidelity_ratio, "{:.2f}"),
                         _fmt(i.learn_time_s, "{:.1f}"), one_line(note)[:100]])
        widths = [max(len(h), *(len(r[k]) for r in rows)) if rows else len(h) for k, h in enumerate(head)]
        left = {0, 1, 8}
        fmt = lambda cells: "  ".join(c.ljust(widths[k]) if k in left else c.rjust(widths[k])
                                      for k, c in enumerate(cells)).rstrip()
        t = self.totals()
        lines = [fmt(head)] + [fmt(r) for r in rows]
        lines.append(f"{t['recordings']} recordings: {t['learned']} learned, {t['up_to_date']} up to date, "
                     f"{t['duplicates']} duplicates, {t['failed']} failed; {t['ignored']} other files ignored; "
                     f"{self.wall_time:.1f} s")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {"directory": self.directory, "output_dir": self.output_dir, "totals": self.totals(),
                "wall_time": self.wall_time, "workers": self.workers, "scheduler": self.scheduler,
                "throughput_per_minute": self.throughput, "options": self.options,
                "items": [asdict(i) for i in self.items], "ignored": list(self.ignored)}


def _fmt(value, spec: str) -> str:
    return "" if value is None else spec.format(value)


# ---------------------------------------------------------------------------------------------
# the work of one recording (runs in a worker process)
# ---------------------------------------------------------------------------------------------
class _TimedOut(Exception):
    """Raised from the learner's progress callback when a recording's time limit has passed."""


def learn_recording(name: str, data: bytes, load_options: dict, learn_options: dict, source: dict,
                    timeout: float | None = None) -> dict:
    """Load a recording from its bytes and learn it; return a dict with ``status`` and either the
    pattern's JSON text and figures, or the failure ``reason`` and whether to ``retry``.

    Runs on a Dask worker: it touches no file but a private temporary copy of the recording.
    With ``timeout`` (seconds), learning stops at the first progress report after the limit and
    the recording is reported as failed (``timed_out``).
    """
    from .errors import PcpgError
    from .learning import learn
    from .loaders import load_demonstration

    started = time.perf_counter()

    def progress(info):
        if timeout is not None and time.perf_counter() - started > timeout:
            raise _TimedOut()
        return True

    try:
        with tempfile.TemporaryDirectory(prefix="pcpg-batch-") as tmp:
            path = os.path.join(tmp, os.path.basename(name) or "recording")
            with open(path, "wb") as fh:
                fh.write(data)
            demo = load_demonstration(path, **load_options)
        src = dict(source, format=demo.source.get("format"), frames=demo.n_frames)
        options = {k: v for k, v in learn_options.items() if k != "method"}
        result = learn(demo, method=learn_options["method"], options=options, source=src,
                       progress=progress if timeout is not None else None)
    except _TimedOut:
        return _timed_out(timeout, time.perf_counter() - started)
    except PcpgError as exc:
        reason = str(exc).replace(path, name) if "path" in locals() else str(exc)
        return {"status": FAILED, "reason": one_line(reason), "retry": False,
                "learn_time_s": time.perf_counter() - started}
    except Exception as exc:  # a bug or the machine, not the data: retried on the next run
        return {"status": FAILED, "reason": f"{type(exc).__name__}: {one_line(exc)}", "retry": True,
                "learn_time_s": time.perf_counter() - started}
    if timeout is not None and time.perf_counter() - started > timeout:  # a method without progress reports
        return _timed_out(timeout, time.perf_counter() - started)
    p = result.pattern
    return {"status": LEARNED, "pattern_json": p.to_json(), **_figures(p), **_fidelity(p, demo),
            "learn_time_s": time.perf_counter() - started, "frames": demo.n_frames}


def _fidelity(p, demo) -> dict:
    """The cycle fidelity of a pattern against the demonstration it was learned from, as pcpg learn
    shows it (:mod:`pcpg.fidelity`)."""
    from . import fidelity

    judged = fidelity.judge(p, demo)
    if judged is None:
        return {"fidelity_error": None, "fidelity_ratio": None, "faithful": None, "warning": ""}
    return {"fidelity_error": _number(judged.error), "fidelity_ratio": _number(judged.ratio),
            "faithful": bool(judged.faithful),
            "warning": "; ".join(fidelity.warnings(judged, p.channel_names, demo.cleaning))}


def _timed_out(timeout: float, spent: float | None = None) -> dict:
    return {"status": FAILED, "reason": f"timed out: not learned within the time limit of {timeout:g} s (--timeout)",
            "retry": False, "timed_out": float(timeout), "learn_time_s": spent}


def _number(value) -> float | None:
    """A finite float, or None for anything else (free-form provenance, a bad manifest)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if value == value and abs(value) != float("inf") else None


def _figures(p) -> dict:
    """The summary figures of a pattern itself: fundamental in Hz, joints, components."""
    return {"fundamental_hz": p.frequency_hz, "joints": p.n_channels,
            "components": int(sum(len(p.components(c)) for c in range(p.n_channels)))}


def _figures_from_file(path: Path) -> dict:
    """The summary figures of an existing pattern file (for a pattern reused from an earlier run)."""
    from .errors import PcpgError
    from .pattern import Pattern

    try:
        p = Pattern.load(path)
        prov = p.provenance
    except (PcpgError, OSError, ValueError):
        return {}
    out = _figures(p)  # the fidelity needs the recording: it comes from the manifest
    src = prov.get("source") if isinstance(prov, dict) else None
    if isinstance(src, dict) and isinstance(src.get("frames"), int) and not isinstance(src.get("frames"), bool):
        out["frames"] = src["frames"]
    return out


# ---------------------------------------------------------------------------------------------
# files, hashes, manifest
# ---------------------------------------------------------------------------------------------
def _sha256(path: Path) -> tuple[str, bytes]:
    from ._files import read_bytes

    from .errors import InputFileError

    data = read_bytes(path, "recording", error=InputFileError)  # regular files of a bounded size only
    return hashlib.sha256(data).hexdigest(), data


def _find(directory: Path, output_dir: Path, pattern: str | None) -> tuple[list[Path], list[Path]]:
    out = output_dir.resolve()
    found, ignored = [], []
    for p in sorted(directory.glob(pattern or "**/*")):
        if p.is_dir():  # folders are searched; everything else is a recording or ignored, and listed:
            continue    # a FIFO, a device or a broken link among the recordings fails with its reason
        rel = p.relative_to(directory)
        if any(part.startswith(".") for part in rel.parts):
            continue
        rp = p.resolve()
        if rp == out or out in rp.parents:
            continue
        if pattern is None and not p.name.lower().endswith(RECORDING_SUFFIXES):
            ignored.append(rel)
            continue
        found.append(rel)
    return found, ignored


def _pattern_names(recordings: Sequence[Path]) -> dict[Path, Path]:
    """Pattern file per recording: ``<path without suffix>.pattern.json``, or with the suffix kept
    when two recordings differ only in it."""
    stems: dict[Path, int] = {}
    for r in recordings:
        stems[r.with_suffix("")] = stems.get(r.with_suffix(""), 0) + 1
    out = {}
    for r in recordings:
        base = r.with_suffix("") if stems[r.with_suffix("")] == 1 else r
        out[r] = base.with_name(base.name + _PATTERN_SUFFIX)
    return out


def _options_key(load_options: dict, learn_options: dict) -> str:
    from ._version import __version__

    text = json.dumps({"load": load_options, "learn": learn_options, "pcpg": __version__}, sort_keys=True,
                      default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _read_json(path: Path) -> Any:
    from ._files import loads_json

    try:
        return loads_json(path.read_text())
    except (OSError, ValueError):  # a UnicodeDecodeError and JSON too deep to read included
        return None


def _write_atomic(path: Path, text: str) -> None:
    from ._files import write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, text)


def _pattern_up_to_date(path: Path, sha: str, key: str) -> dict | None:
    """The provenance source of an existing pattern file when it matches content and options."""
    doc = _read_json(path)
    if not isinstance(doc, dict):
        return None
    prov = doc.get("provenance")
    if isinstance(prov, str):
        from ._files import loads_json

        with contextlib.suppress(ValueError):
            prov = loads_json(prov)
    src = prov.get("source", {}) if isinstance(prov, dict) else {}
    if isinstance(src, dict) and src.get("sha256") == sha and src.get("batch_options") == key:
        return src
    return None


# ---------------------------------------------------------------------------------------------
# progress
# ---------------------------------------------------------------------------------------------
class _Bar:
    """Progress over recordings: rewritten in place on a terminal, one line per recording elsewhere."""

    def __init__(self, total: int, stream: TextIO | None, width: int = 24):
        self.total, self.stream, self.width = total, stream, width
        self.done = self.failed = 0
        self.started = time.perf_counter()
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self._len = 0

    def update(self, item: BatchItem) -> None:
        self.done += 1
        self.failed += item.status == FAILED
        if self.stream is None:
            return
        frac = self.done / max(1, self.total)
        bar = "#" * int(round(frac * self.width)) + "-" * (self.width - int(round(frac * self.width)))
        line = (f"learn-batch  [{bar}] {self.done}/{self.total} recordings"
                f"{f', {self.failed} failed' if self.failed else ''}  {time.perf_counter() - self.started:.1f} s")
        if self.tty:
            self.stream.write("\r" + line + " " * max(0, self._len - len(line)))
            self._len = len(line)
        else:
            what = item.reason if item.status == FAILED else (
                f"{item.fundamental_hz:.3f} Hz" if item.fundamental_hz is not None else "")
            self.stream.write(f"{line}  {item.recording}: {item.status}{': ' + one_line(what)[:80] if what else ''}\n")
        self.stream.flush()

    def close(self) -> None:
        if self.stream is not None and self.tty and self._len:
            self.stream.write("\n")
            self.stream.flush()


# ---------------------------------------------------------------------------------------------
# the batch
# ---------------------------------------------------------------------------------------------
@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | None):
    """A Dask client: on an existing scheduler, or on a LocalCluster of worker processes that is
    closed (workers and scheduler) when the block ends."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - depends on the installation
        from .errors import PcpgError

        raise PcpgError("learn_batch needs Dask distributed: pip install 'dask[distributed]'") from exc
    if scheduler:
        with Client(scheduler, timeout="20s") as client:
            yield client, len(client.scheduler_info().get("workers", {})), str(scheduler)
        return
    n = int(workers) if workers else max(1, min(os.cpu_count() or 1, 8))
    # No dashboard, and the scheduler's HTTP routes on a free port (not 8787, which another
    # cluster on this machine may hold: that would warn).
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                      scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client, n, "local"


def max_workers() -> int:
    """The most worker processes a local cluster may have: the number of CPUs. Each worker is a
    process of its own that learns one recording at a time on one CPU; more would only share the
    CPUs and the memory (and start slowly)."""
    return max(1, os.cpu_count() or 1)


#: Default of ``timeout`` (seconds per recording): a ten-minute recording at 30 fps learns in well
#: under a minute; a recording that needs ten times more is reported as failed.
DEFAULT_TIMEOUT = 600.0
#: Largest ``timeout`` accepted (seconds): one day.
MAX_TIMEOUT = 86400.0


def check_output_folder(directory: Path, output_dir: Path) -> None:
    """Raise :class:`~pcpg.errors.BatchError` unless ``output_dir`` may receive a batch's outputs:
    new, empty, or holding the manifest of an earlier ``learn-batch`` (resumed); never the input
    folder or a folder that contains it."""
    from .errors import BatchError

    if output_dir.is_symlink():
        raise BatchError(f"{output_dir}: is a symbolic link; give a new folder for the outputs")
    if output_dir.exists() and not output_dir.is_dir():
        raise BatchError(f"{output_dir}: exists and is not a directory")
    src, out = directory.resolve(), output_dir.resolve()
    if out == src:
        raise BatchError(f"-o {output_dir} is the input folder {directory}: give a separate folder for the "
                         "patterns and the summary")
    if out in src.parents:
        raise BatchError(f"-o {output_dir} contains the input folder {directory}: give a separate folder for "
                         "the patterns and the summary")
    if output_dir.is_dir() and any(output_dir.iterdir()):
        manifest = output_dir / MANIFEST
        if not (manifest.is_file() and not manifest.is_symlink()):
            raise BatchError(f"{output_dir}: the folder holds files that learn-batch did not write (no {MANIFEST}); "
                             "choose a new or empty folder")
        if _manifest_entries(_read_json(manifest)) is None:
            raise BatchError(f"{manifest}: not a learn-batch manifest (expected an object with version "
                             f"{_MANIFEST_VERSION} and recordings); choose a new or empty folder")


def _manifest_entries(doc) -> dict | None:
    """The entries of a manifest document (recording -> dict), or None when it is not one."""
    if not isinstance(doc, dict) or doc.get("version") != _MANIFEST_VERSION:
        return None
    entries = doc.get("recordings", {})
    if not isinstance(entries, dict):
        return None
    return {str(k): v for k, v in entries.items() if isinstance(v, dict)}


def _entry_figures(entry: dict) -> dict:
    """Figures of a manifest entry, each a number of the right kind or None."""
    out = {}
    for k in ("fundamental_hz", "fidelity_error", "fidelity_ratio", "learn_time_s"):
        out[k] = _number(entry.get(k))
    out["faithful"] = entry.get("faithful") if isinstance(entry.get("faithful"), bool) else None
    out["warning"] = entry.get("warning") if isinstance(entry.get("warning"), str) else ""
    for k in ("joints", "components", "frames"):
        v = entry.get(k)
        out[k] = v if isinstance(v, int) and not isinstance(v, bool) and v >= 0 else None
    return out


def learn_batch(directory, output_dir, *, method: str | None = None, options: Any = None,
                workers: int | None = None, scheduler: str | None = None, pattern: str | None = None,
                load_options: dict | None = None, progress: TextIO | bool | None = True,
                timeout: float | None = DEFAULT_TIMEOUT) -> BatchReport:
    """Learn every recording under ``directory`` in parallel; write patterns and a summary.

    Parameters
    ----------
    directory : path-like
        Folder searched recursively. Without ``pattern``, files ending in one of
        :data:`RECORDING_SUFFIXES` are recordings (their format is detected by
        :func:`pcpg.load_demonstration`); other files are listed as ignored. Hidden files and the
        output directory are skipped. No recording at all is an error.
    output_dir : path-like
        Receives ``<recording path without suffix>.pattern.json`` per recording (same sub-folders),
        ``summary.json``, ``summary.csv`` and ``manifest.json``. Created when missing; an existing
        folder must be empty or hold the manifest of an earlier batch (which is resumed), and
        must not be or contain ``directory``.
    workers : int, optional
        Worker processes of the local cluster, from 1 to the number of CPUs (:func:`max_workers`;
        default: the number of CPUs, at most 8). Ignored with ``scheduler``, checked all the same.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) to use instead of a local cluster.
    pattern : str, optional
        Glob relative to ``directory`` (``"**/*.bvh"``); every matching file is a recording.
    load_options : dict, optional
        Keyword arguments of :func:`pcpg.load_demonstration` (``arms``, ``mirror``, ``format``...).
    progress : file, bool or None
        Where the progress bar goes: True for stderr, a stream, or False / None for none.
    timeout : float or None
        Seconds one recording may take (default :data:`DEFAULT_TIMEOUT`, at most
        :data:`MAX_TIMEOUT`; None: no limit). A recording over the limit is reported as failed
        ("timed out"); a rerun tries it again only with a larger limit.
    method, options
        As for :func:`pcpg.learn`: the method and its options (a :mod:`pcpg.options` object or a
        dict of its fields), checked before any work. They (every option, defaults included), the
        load options and the pcpg version make the options key stored in every pattern's
        provenance (``source.batch_options``) next to the recording's ``source.sha256``.

    Returns
    -------
    BatchReport

    Raises
    ------
    BatchError
        The folders overlap, the output folder holds other files, or no recording was found.
    PcpgError
        ``directory`` is missing or not a folder, ``timeout`` is out of range; ``workers`` out
        of range is an :class:`~pcpg.errors.OptionError` (a PcpgError).
    TypeError
        ``workers`` is not a whole number, ``progress`` neither a bool, None nor a stream.

    Notes
    -----
    The manifest is rewritten (atomically) after every finished recording, so a batch that is
    killed keeps what it finished, figures included, and a rerun resumes from there.

    The local cluster starts its workers as new processes (``spawn``): a script that calls
    ``learn_batch`` must do so under ``if __name__ == "__main__":``, or every worker runs the
    script again and fails to start.
    """
    started = time.perf_counter()
    directory = Path(directory)
    output_dir = Path(output_dir)
    from .errors import BatchError, InputFileError, OptionError, PcpgError

    from .options import resolve_options

    learn_options = resolve_options(method, options).to_dict()  # a wrong option fails before any work
    if not directory.is_dir():
        if os.path.lexists(directory):
            from ._files import file_kind

            raise PcpgError(f"{directory}: is {file_kind(os.lstat(directory).st_mode)}, not a folder of recordings "
                            "(pcpg learn reads a single recording)")
        raise PcpgError(f"{directory}: no such directory")
    if workers is not None:
        limit = max_workers()
        if isinstance(workers, bool) or not isinstance(workers, int) and not hasattr(workers, "__index__"):
            raise TypeError(f"workers must be a whole number of worker processes, got {type(workers).__name__}")
        if not 1 <= int(workers) <= limit:
            raise OptionError(f"workers must be from 1 to {limit} (the number of CPUs here: each worker is a process "
                            f"that learns one recording at a time on a CPU), got {int(workers)}")
        workers = int(workers)
    if not (progress is None or isinstance(progress, bool) or callable(getattr(progress, "write", None))):
        raise TypeError(f"progress must be True, False, None or a stream with write(), got {type(progress).__name__}")
    check_output_folder(directory, output_dir)
    if timeout is not None:
        timeout = _number(timeout)
        if timeout is None or not 0 < timeout <= MAX_TIMEOUT:
            raise PcpgError(f"timeout must be > 0 and <= {MAX_TIMEOUT:g} s (or None), got {timeout!r}")
    load_options = dict(load_options or {})
    try:
        key = _options_key(load_options, learn_options)
        json.dumps(load_options)
    except TypeError as exc:
        raise PcpgError(f"load options must be plain values (JSON): {exc}") from None
    stream = sys.stderr if progress is True else (progress or None)

    recordings, ignored = _find(directory, output_dir, pattern)
    if not recordings:
        what = f"no file matches --pattern {pattern!r}" if pattern else \
            f"no recordings (files ending in {', '.join(RECORDING_SUFFIXES)})"
        raise BatchError(f"{directory}: {what}" + (f"; {len(ignored)} other files" if ignored else ""))
    names = _pattern_names(recordings)
    manifest_path = output_dir / MANIFEST
    old_entries = _manifest_entries(_read_json(manifest_path)) or {}

    items: dict[Path, BatchItem] = {}
    extra_timeouts: dict[Path, float | None] = {}
    data: dict[Path, bytes] = {}
    first_of: dict[str, Path] = {}
    todo: list[Path] = []
    for rel in recordings:
        try:
            sha, content = _sha256(directory / rel)
        except InputFileError as exc:  # not a regular file, or too large: the data, not the machine
            items[rel] = BatchItem(str(rel), FAILED, "", reason=one_line(exc), retry=False)
            continue
        except OSError as exc:
            items[rel] = BatchItem(str(rel), FAILED, "", reason=f"cannot read: {exc.strerror or exc}", retry=True)
            continue
        if sha in first_of:
            items[rel] = BatchItem(str(rel), DUPLICATE, sha, duplicate_of=str(first_of[sha]))
            continue
        first_of[sha] = rel
        pattern_file = output_dir / names[rel]
        entry = old_entries.get(str(rel), {})
        src = _pattern_up_to_date(pattern_file, sha, key) if pattern_file.is_file() else None
        if src is not None:
            figures = _entry_figures(entry) if entry.get("sha256") == sha else {}
            if any(figures.get(k) is None for k in ("fundamental_hz", "joints", "components")):
                # an earlier run stopped before its manifest held this pattern: read the pattern
                figures = {**figures, **{k: v for k, v in _figures_from_file(pattern_file).items() if v is not None}}
            items[rel] = BatchItem(str(rel), UP_TO_DATE, sha, pattern=str(names[rel]),
                                   **{k: figures.get(k) for k in (*_FIGURES, "learn_time_s", "frames")
                                      if figures.get(k) is not None})
            continue
        timed_out = _number(entry.get("timed_out"))
        if (entry.get("status") == FAILED and not entry.get("retry", True) and entry.get("sha256") == sha
                and entry.get("options") == key
                and (timed_out is None or timeout is not None and timeout <= timed_out)):
            items[rel] = BatchItem(str(rel), FAILED, sha, reason=str(entry.get("reason", "")), retry=False)
            extra_timeouts[rel] = timed_out
            continue
        data[rel] = content
        todo.append(rel)

    bar = _Bar(len(recordings), stream)
    for rel in recordings:  # the ones settled without work count as done
        if rel not in todo and items[rel].status != DUPLICATE:
            bar.update(items[rel])
    n_workers, where = 0, ""
    output_dir.mkdir(parents=True, exist_ok=True)
    entries = dict(old_entries)  # the manifest as it grows: rewritten after every result
    for rel in recordings:
        if rel not in todo and items[rel].status != DUPLICATE:
            entries[str(rel)] = _entry(items[rel], key, extra_timeouts.get(rel))
    # before any pattern: a batch killed after its first pattern leaves a folder it may resume into
    _write_manifest(output_dir, entries)
    try:
        if todo:
            with _client(workers, scheduler) as (client, n_workers, where):
                futures = {}
                submitted = time.monotonic()
                for rel in todo:
                    source = {"path": str((directory / rel).resolve()), "recording": str(rel),
                              "sha256": hashlib.sha256(data[rel]).hexdigest(), "batch_options": key}
                    f = client.submit(learn_recording, str(rel), data[rel], load_options, learn_options, source,
                                      timeout, key=f"learn-{source['sha256'][:12]}-{key}", pure=False)
                    futures[f] = rel
                for f, out in _results(futures, timeout, max(1, n_workers), submitted):
                    rel = futures[f]
                    sha = hashlib.sha256(data[rel]).hexdigest()
                    items[rel] = _settle(rel, sha, out, output_dir / names[rel], str(names[rel]))
                    entries[str(rel)] = _entry(items[rel], key, _number(out.get("timed_out")))
                    _write_manifest(output_dir, entries)
                    bar.update(items[rel])
    finally:
        bar.close()
    for rel in recordings:  # duplicates follow their first recording
        it = items[rel]
        if it.status == DUPLICATE:
            first = items[Path(it.duplicate_of)]
            for k in ("pattern", *_FIGURES, "frames"):
                setattr(it, k, getattr(first, k))
            if first.status == FAILED:
                it.reason = f"as {it.duplicate_of}: {first.reason}"
            bar.update(it)

    report = BatchReport(str(directory), str(output_dir), [items[r] for r in recordings], [str(i) for i in ignored],
                         computed=len(todo), workers=n_workers, scheduler=where,
                         options={"load": load_options, "learn": learn_options, "key": key, "pattern": pattern,
                                  "timeout": timeout})
    report.wall_time = time.perf_counter() - started
    _write_manifest(output_dir, entries)
    _write_summary(report, output_dir)
    return report


def _results(futures: dict, timeout: float | None, n_workers: int, submitted: float):
    """Yield (future, result dict) as the tasks finish. A task that does not finish by its
    deadline (its place in the queue times ``timeout``, plus slack: the worker stops learning at
    the limit by itself, this is the backstop for a task that cannot be interrupted) is cancelled
    and reported as timed out."""
    from distributed import wait

    try:
        from distributed import TimeoutError as _DaskTimeout
    except ImportError:  # pragma: no cover - older or newer distributed
        _DaskTimeout = TimeoutError
    order = list(futures)
    deadline = {}
    if timeout is not None:
        for k, f in enumerate(order):
            deadline[f] = submitted + timeout * (k // n_workers + 1) * 1.5 + 30.0
    pending = set(order)
    while pending:
        left = None
        if deadline:
            left = max(0.0, min(deadline[f] for f in pending) - time.monotonic())
        done = set()
        if left is None or left > 0:
            try:
                done, _ = wait(pending, timeout=left, return_when="FIRST_COMPLETED")
            except (TimeoutError, _DaskTimeout):
                done = set()
        if not done:
            now = time.monotonic()
            for f in [f for f in pending if deadline.get(f, float("inf")) <= now]:
                pending.discard(f)
                f.cancel()
                yield f, _timed_out(timeout)
            continue
        for f in order:
            if f not in done:
                continue
            pending.discard(f)
            try:
                out = f.result()
            except Exception as exc:  # the worker died or the task could not run
                out = {"status": FAILED, "reason": f"{type(exc).__name__}: {one_line(exc)}", "retry": True}
            f.release()
            yield f, out


def _settle(rel: Path, sha: str, out: dict, pattern_file: Path, pattern_name: str) -> BatchItem:
    if out.get("status") != LEARNED:
        return BatchItem(str(rel), FAILED, sha, reason=out.get("reason", "unknown failure"),
                         retry=bool(out.get("retry", True)), learn_time_s=out.get("learn_time_s"))
    _write_atomic(pattern_file, out["pattern_json"])
    return BatchItem(str(rel), LEARNED, sha, pattern=pattern_name,
                     **{k: out.get(k) for k in (*_FIGURES, "learn_time_s", "frames") if out.get(k) is not None})


def _entry(item: BatchItem, key: str, timed_out: float | None = None) -> dict:
    entry = {"sha256": item.sha256, "options": key,
             **{k: v for k, v in asdict(item).items() if k not in ("recording", "sha256")}}
    if timed_out is not None:
        entry["timed_out"] = timed_out
    return entry


def _write_manifest(output_dir: Path, entries: dict) -> None:
    # Entries of recordings outside this run (another glob, other options) are kept.
    _write_atomic(output_dir / MANIFEST, json.dumps({"version": _MANIFEST_VERSION, "recordings": entries}, indent=1))


def _write_summary(report: BatchReport, output_dir: Path) -> None:
    _write_atomic(output_dir / SUMMARY_JSON, json.dumps(report.as_dict(), indent=1))
    buf = io.StringIO()
    cols = [f for f in BatchItem.__dataclass_fields__]
    w = csv.writer(buf)
    w.writerow(cols)
    for i in report.items:
        w.writerow(["" if getattr(i, c) is None else getattr(i, c) for c in cols])
    _write_atomic(output_dir / SUMMARY_CSV, buf.getvalue())
