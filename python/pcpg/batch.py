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

The command line face is ``pcpg learn-batch DIR -o OUTDIR [--workers N] [--scheduler ADDRESS]``
(:func:`add_parser`, :func:`run`).
"""

from __future__ import annotations

import argparse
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
from typing import Any, Iterable, Sequence, TextIO

__all__ = ["learn_batch", "BatchReport", "BatchItem", "RECORDING_SUFFIXES", "add_parser", "run"]

#: File name endings taken as recordings when no ``pattern`` is given (case-insensitive).
RECORDING_SUFFIXES = (".txt", ".csv", ".tsv", ".bvh", ".skeleton", ".dat")
MANIFEST = "manifest.json"
SUMMARY_JSON = "summary.json"
SUMMARY_CSV = "summary.csv"
_PATTERN_SUFFIX = ".pattern.json"
_MANIFEST_VERSION = 1
_RESERVED = {"progress", "source"}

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
    error: float | None = None
    learn_time_s: float | None = None
    frames: int | None = None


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
        head = ["recording", "status", "Hz", "joints", "comps", "error", "time s", "note"]
        rows = []
        for i in self.items:
            note = i.reason if i.status == FAILED else (f"= {i.duplicate_of}" if i.duplicate_of else "")
            rows.append([i.recording, i.status, _fmt(i.fundamental_hz, "{:.3f}"), _fmt(i.joints, "{}"),
                         _fmt(i.components, "{}"), _fmt(i.error, "{:.3f}"), _fmt(i.learn_time_s, "{:.1f}"),
                         _one_line(note)[:100]])
        widths = [max(len(h), *(len(r[k]) for r in rows)) if rows else len(h) for k, h in enumerate(head)]
        left = {0, 1, 7}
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


def _one_line(text: str) -> str:
    return "; ".join(s.strip() for s in str(text).splitlines() if s.strip())


# ---------------------------------------------------------------------------------------------
# the work of one recording (runs in a worker process)
# ---------------------------------------------------------------------------------------------
def learn_recording(name: str, data: bytes, load_options: dict, learn_options: dict, source: dict) -> dict:
    """Load a recording from its bytes and learn it; return a dict with ``status`` and either the
    pattern's JSON text and figures, or the failure ``reason`` and whether to ``retry``.

    Runs on a Dask worker: it touches no file but a private temporary copy of the recording.
    """
    from .errors import PcpgError
    from .learning import learn
    from .loaders import load_demonstration

    started = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="pcpg-batch-") as tmp:
            path = os.path.join(tmp, os.path.basename(name) or "recording")
            with open(path, "wb") as fh:
                fh.write(data)
            demo = load_demonstration(path, **load_options)
        src = dict(source, format=demo.source.get("format"), frames=demo.n_frames)
        result = learn(demo.time, demo.angles, list(demo.joint_names), source=src, **learn_options)
    except PcpgError as exc:
        reason = str(exc).replace(path, name) if "path" in locals() else str(exc)
        return {"status": FAILED, "reason": _one_line(reason), "retry": False,
                "learn_time_s": time.perf_counter() - started}
    except Exception as exc:  # a bug or the machine, not the data: retried on the next run
        return {"status": FAILED, "reason": f"{type(exc).__name__}: {_one_line(exc)}", "retry": True,
                "learn_time_s": time.perf_counter() - started}
    p = result.pattern
    error = None
    if result.rounds:
        best = [r for r in result.rounds if r.get("best")] or result.rounds[-1:]
        error = float(best[0]["error"])
    return {"status": LEARNED, "pattern_json": p.to_json(), "fundamental_hz": p.frequency_hz,
            "joints": p.n_channels, "components": int(sum(len(p.components(c)) for c in range(p.n_channels))),
            "error": error, "learn_time_s": time.perf_counter() - started, "frames": demo.n_frames}


# ---------------------------------------------------------------------------------------------
# files, hashes, manifest
# ---------------------------------------------------------------------------------------------
def _sha256(path: Path) -> tuple[str, bytes]:
    data = path.read_bytes()
    return hashlib.sha256(data).hexdigest(), data


def _find(directory: Path, output_dir: Path, pattern: str | None) -> tuple[list[Path], list[Path]]:
    out = output_dir.resolve()
    found, ignored = [], []
    for p in sorted(directory.glob(pattern or "**/*")):
        if not p.is_file():
            continue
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
    from . import __version__

    text = json.dumps({"load": load_options, "learn": learn_options, "pcpg": __version__}, sort_keys=True,
                      default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _pattern_up_to_date(path: Path, sha: str, key: str) -> dict | None:
    """The provenance source of an existing pattern file when it matches content and options."""
    doc = _read_json(path)
    if not isinstance(doc, dict):
        return None
    prov = doc.get("provenance")
    if isinstance(prov, str):
        with contextlib.suppress(ValueError):
            prov = json.loads(prov)
    src = prov.get("source", {}) if isinstance(prov, dict) else {}
    if src.get("sha256") == sha and src.get("batch_options") == key:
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
            self.stream.write(f"{line}  {item.recording}: {item.status}{': ' + _one_line(what)[:80] if what else ''}\n")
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


def learn_batch(directory, output_dir, *, workers: int | None = None, scheduler: str | None = None,
                pattern: str | None = None, load_options: dict | None = None, progress: TextIO | bool | None = True,
                **learn_options) -> BatchReport:
    """Learn every recording under ``directory`` in parallel; write patterns and a summary.

    Parameters
    ----------
    directory : path-like
        Folder searched recursively. Without ``pattern``, files ending in one of
        :data:`RECORDING_SUFFIXES` are recordings (their format is detected by
        :func:`pcpg.load_demonstration`); other files are listed as ignored. Hidden files and the
        output directory are skipped.
    output_dir : path-like
        Receives ``<recording path without suffix>.pattern.json`` per recording (same sub-folders),
        ``summary.json``, ``summary.csv`` and ``manifest.json``. Created when missing.
    workers : int, optional
        Worker processes of the local cluster (default: the number of CPUs, at most 8). Ignored
        with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) to use instead of a local cluster.
    pattern : str, optional
        Glob relative to ``directory`` (``"**/*.bvh"``); every matching file is a recording.
    load_options : dict, optional
        Keyword arguments of :func:`pcpg.load_demonstration` (``arms``, ``mirror``, ``format``...).
    progress : file, bool or None
        Where the progress bar goes: True for stderr, a stream, or False / None for none.
    **learn_options
        Keyword arguments of :func:`pcpg.learn` (``method``, ``max_rounds``...). They, the load
        options and the pcpg version make the options key stored in every pattern's provenance
        (``source.batch_options``) next to the recording's ``source.sha256``.

    Returns
    -------
    BatchReport

    Notes
    -----
    The local cluster starts its workers as new processes (``spawn``): a script that calls
    ``learn_batch`` must do so under ``if __name__ == "__main__":``, or every worker runs the
    script again and fails to start.
    """
    started = time.perf_counter()
    directory = Path(directory)
    output_dir = Path(output_dir)
    from .errors import PcpgError

    if not directory.is_dir():
        raise PcpgError(f"{directory}: no such directory")
    if output_dir.exists() and not output_dir.is_dir():
        raise PcpgError(f"{output_dir}: exists and is not a directory")
    bad = _RESERVED & set(learn_options)
    if bad:
        raise PcpgError(f"learn_batch sets {', '.join(sorted(bad))} itself; do not pass it")
    load_options = dict(load_options or {})
    try:
        key = _options_key(load_options, learn_options)
        json.dumps(learn_options)
        json.dumps(load_options)
    except TypeError as exc:
        raise PcpgError(f"learn and load options must be plain values (JSON): {exc}") from None
    stream = sys.stderr if progress is True else (progress or None)

    recordings, ignored = _find(directory, output_dir, pattern)
    names = _pattern_names(recordings)
    manifest_path = output_dir / MANIFEST
    old = _read_json(manifest_path)
    old_entries = old.get("recordings", {}) if isinstance(old, dict) and old.get("version") == _MANIFEST_VERSION else {}

    items: dict[Path, BatchItem] = {}
    data: dict[Path, bytes] = {}
    first_of: dict[str, Path] = {}
    todo: list[Path] = []
    for rel in recordings:
        try:
            sha, content = _sha256(directory / rel)
        except OSError as exc:
            items[rel] = BatchItem(str(rel), FAILED, "", reason=f"cannot read: {exc.strerror or exc}", retry=True)
            continue
        if sha in first_of:
            items[rel] = BatchItem(str(rel), DUPLICATE, sha, duplicate_of=str(first_of[sha]))
            continue
        first_of[sha] = rel
        pattern_file = output_dir / names[rel]
        entry = old_entries.get(str(rel), {})
        src = _pattern_up_to_date(pattern_file, sha, key) if pattern_file.exists() else None
        if src is not None:
            items[rel] = BatchItem(str(rel), UP_TO_DATE, sha, pattern=str(names[rel]),
                                   **{k: entry.get(k) for k in ("fundamental_hz", "joints", "components", "error",
                                                                "learn_time_s", "frames")})
            continue
        if (entry.get("status") == FAILED and not entry.get("retry", True) and entry.get("sha256") == sha
                and entry.get("options") == key):
            items[rel] = BatchItem(str(rel), FAILED, sha, reason=entry.get("reason", ""), retry=False)
            continue
        data[rel] = content
        todo.append(rel)

    bar = _Bar(len(recordings), stream)
    for rel in recordings:  # the ones settled without work count as done
        if rel not in todo and items[rel].status != DUPLICATE:
            bar.update(items[rel])
    n_workers, where = 0, ""
    output_dir.mkdir(parents=True, exist_ok=True)
    try:
        if todo:
            with _client(workers, scheduler) as (client, n_workers, where):
                from distributed import as_completed

                futures = {}
                for rel in todo:
                    source = {"path": str((directory / rel).resolve()), "recording": str(rel),
                              "sha256": hashlib.sha256(data[rel]).hexdigest(), "batch_options": key}
                    f = client.submit(learn_recording, str(rel), data[rel], load_options, learn_options, source,
                                      key=f"learn-{source['sha256'][:12]}-{key}", pure=False)
                    futures[f] = rel
                for f in as_completed(futures):
                    rel = futures[f]
                    sha = hashlib.sha256(data[rel]).hexdigest()
                    try:
                        out = f.result()
                    except Exception as exc:  # the worker died or the task could not run
                        out = {"status": FAILED, "reason": f"{type(exc).__name__}: {_one_line(exc)}", "retry": True}
                    items[rel] = _settle(rel, sha, out, output_dir / names[rel], str(names[rel]))
                    bar.update(items[rel])
                    f.release()
    finally:
        bar.close()
    for rel in recordings:  # duplicates follow their first recording
        it = items[rel]
        if it.status == DUPLICATE:
            first = items[Path(it.duplicate_of)]
            for k in ("pattern", "fundamental_hz", "joints", "components", "error", "frames"):
                setattr(it, k, getattr(first, k))
            if first.status == FAILED:
                it.reason = f"as {it.duplicate_of}: {first.reason}"
            bar.update(it)

    report = BatchReport(str(directory), str(output_dir), [items[r] for r in recordings], [str(i) for i in ignored],
                         computed=len(todo), workers=n_workers, scheduler=where,
                         options={"load": load_options, "learn": learn_options, "key": key, "pattern": pattern})
    report.wall_time = time.perf_counter() - started
    _write_outputs(report, output_dir, key, old_entries)
    return report


def _settle(rel: Path, sha: str, out: dict, pattern_file: Path, pattern_name: str) -> BatchItem:
    if out.get("status") != LEARNED:
        return BatchItem(str(rel), FAILED, sha, reason=out.get("reason", "unknown failure"),
                         retry=bool(out.get("retry", True)), learn_time_s=out.get("learn_time_s"))
    _write_atomic(pattern_file, out["pattern_json"])
    return BatchItem(str(rel), LEARNED, sha, pattern=pattern_name,
                     **{k: out.get(k) for k in ("fundamental_hz", "joints", "components", "error", "learn_time_s",
                                                "frames")})


def _write_outputs(report: BatchReport, output_dir: Path, key: str, old_entries: dict) -> None:
    # Entries of recordings outside this run (another glob, other options) are kept.
    entries = {k: v for k, v in old_entries.items() if isinstance(v, dict)}
    for i in report.items:
        if i.status == DUPLICATE:
            continue
        entries[i.recording] = {"sha256": i.sha256, "options": key, **{k: v for k, v in asdict(i).items()
                                                                          if k not in ("recording", "sha256")}}
    _write_atomic(output_dir / MANIFEST, json.dumps({"version": _MANIFEST_VERSION, "recordings": entries}, indent=1))
    _write_atomic(output_dir / SUMMARY_JSON, json.dumps(report.as_dict(), indent=1))
    buf = io.StringIO()
    cols = [f for f in BatchItem.__dataclass_fields__]
    w = csv.writer(buf)
    w.writerow(cols)
    for i in report.items:
        w.writerow(["" if getattr(i, c) is None else getattr(i, c) for c in cols])
    _write_atomic(output_dir / SUMMARY_CSV, buf.getvalue())


# ---------------------------------------------------------------------------------------------
# command line: pcpg learn-batch
# ---------------------------------------------------------------------------------------------
def add_parser(subparsers, parents: Iterable[argparse.ArgumentParser] = ()) -> argparse.ArgumentParser:
    """Add the ``learn-batch`` subcommand to an argparse subparsers object; return its parser.

    The parser's ``func`` default takes ``(args, console=None)`` and calls :func:`run`.
    """
    from .loaders import FORMATS

    p = subparsers.add_parser(
        "learn-batch", parents=list(parents), formatter_class=argparse.RawDescriptionHelpFormatter,
        help="learn every recording in a folder, in parallel (Dask)",
        description="Learn every recording under DIR in parallel on a Dask cluster (local worker processes by\n"
                    "default, or --scheduler ADDRESS) and write one pattern per recording, summary.json,\n"
                    "summary.csv and manifest.json into OUTDIR. A failed recording does not stop the others;\n"
                    "a rerun skips recordings whose pattern is up to date (same content and options), and\n"
                    "duplicate recordings are learned once. Exit code 1 when any recording failed.")
    p.add_argument("directory", metavar="DIR", help="folder of recordings (searched recursively)")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="folder for patterns and the summary")
    p.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                   help="local worker processes (default: the number of CPUs, at most 8)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--pattern", default=None, metavar="GLOB",
                   help=f"which files are recordings, e.g. '**/*.bvh' (default: files ending in "
                        f"{', '.join(RECORDING_SUFFIXES)})")
    p.add_argument("--format", choices=FORMATS, help="recording format (default: detected per file)")
    p.add_argument("--arms", choices=("left", "right", "both"), default="both", help="NAO arms to learn (default: both)")
    p.add_argument("--mirror", action="store_true", help="the robot mirrors the person")
    p.add_argument("--method", choices=("rsl", "pool", "afs", "fourier"), default="rsl",
                   help="learning method (default: rsl)")
    p.add_argument("--integrator", choices=("rk4", "auto", "euler"), default=None,
                   help="oscillator integration (rsl, pool, afs; default rk4); auto is about three times "
                        "faster on joint motion")
    p.set_defaults(func=_cli_func)
    return p


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def _cli_func(args, console=None) -> int:
    return run(args)


def run(args) -> int:
    """Run ``pcpg learn-batch`` from parsed arguments; return the exit code (0: all recordings
    learned or up to date, 1: a recording failed or the batch could not run)."""
    from .errors import PcpgError

    verbosity = getattr(args, "verbosity", 0)
    load = {"arms": args.arms, "mirror": bool(args.mirror)}
    if args.format:
        load["format"] = args.format
    learn_options = {"method": args.method}
    if getattr(args, "integrator", None) is not None:
        if args.method == "fourier":
            print("pcpg learn-batch: error: --integrator does not apply to --method fourier (an offline fit)",
                  file=sys.stderr, flush=True)
            return 1
        learn_options["integrator"] = args.integrator
    try:
        report = learn_batch(args.directory, args.output, workers=args.workers, scheduler=args.scheduler,
                             pattern=args.pattern, load_options=load, progress=verbosity >= 0 and sys.stderr,
                             **learn_options)
    except (PcpgError, OSError) as exc:
        print(f"pcpg learn-batch: error: {_one_line(exc)}", file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        print("\npcpg learn-batch: interrupted", file=sys.stderr, flush=True)
        return 130
    if verbosity >= 0:
        print(report.table(), flush=True)
        print(f"wrote {Path(args.output) / SUMMARY_JSON} and {SUMMARY_CSV}", flush=True)
    return 0 if report.ok else 1
