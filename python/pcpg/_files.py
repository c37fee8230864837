"""Safe file output and input: the one place pcpg writes a file and checks what it reads.

Every output file is written to a temporary file in the same folder, flushed to the disk
(``fsync``) and renamed over the target, so a reader sees the old file or the complete new one,
never a half-written one. The temporary file is removed on any failure, Ctrl-C included.

The target must be absent or a regular file: a symbolic link, a device (``/dev/null``), a FIFO,
a socket or a directory is refused with :class:`~pcpg.errors.OutputFileError` (renaming over it
would replace it with a regular file). The new file gets the mode the user's umask gives
(``0666 & ~umask``, usually 0644), like any file a program creates.

Temporary names carry the writer's process id (``.NAME.PID-HEX.part.SUFFIX``; a folder:
``.NAME.PID-XXXXXXXX.part``): after a successful write, the temporary files and folders that a
writer of the same target left behind when it was killed (``kill -9``, a power cut: its process
no longer exists) are removed. Those of a writer that still runs are left alone.

Inputs: :func:`check_input_file` refuses anything that is not a regular file (a FIFO or
``/dev/zero`` would block or read until memory runs out) and files larger than a bound.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import secrets
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Callable, BinaryIO, Iterator

from .errors import OutputFileError

__all__ = ["write_text", "write_bytes", "write_with", "atomic_path", "atomic_directory", "save_figure",
           "check_output_file", "check_input_file", "read_bytes", "read_head", "file_kind", "input_path", "loads_json",
           "MAX_INPUT_BYTES"]

#: Largest input file (recording or pattern) pcpg reads, in bytes (512 MiB).
MAX_INPUT_BYTES = 512 * 1024 * 1024

_FULL = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))


def input_path(path, what: str) -> str:
    """``path`` as a str file name (a ``bytes`` name decoded as the file system does); TypeError
    naming ``what`` for anything that is not a file name (None, a number, an open file)."""
    try:
        return os.fsdecode(os.fspath(path))
    except TypeError:
        raise TypeError(f"{what}: the path must be a file name (str, bytes or os.PathLike), "
                        f"got {type(path).__name__}") from None


def loads_json(text: str | bytes):
    """``json.loads(text)``, with JSON nested deeper than Python's parser can follow refused as a
    ``ValueError`` (like any other malformed JSON) instead of a ``RecursionError``."""
    try:
        return json.loads(text)
    except RecursionError:
        raise ValueError("JSON nested too deeply to read") from None


def file_kind(mode: int) -> str:
    """What an ``st_mode`` is, in words."""
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISREG(mode):
        return "a regular file"
    return "not a regular file"


def check_output_file(path: str | os.PathLike) -> Path:
    """Raise :class:`OutputFileError` unless ``path`` may be written: absent or a regular file
    (not followed through a symbolic link), in an existing directory."""
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputFileError(f"{path}: cannot write ({exc.strerror or exc})", path=path) from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputFileError(f"{path}: is {file_kind(st.st_mode)}, not a regular file; refusing to replace it "
                              f"(give the name of a new or regular file)", path=path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputFileError(f"{path}: the directory {parent} does not exist", path=path)
    return path


def _temp_name(path: Path) -> Path:
    # hidden, unique, and with the target's suffix kept, so that writers that pick the format
    # from the name (matplotlib, Pillow) still see .png or .gif; the process id tells a leftover
    # of a killed writer from the file of one that still runs
    return path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.part{path.suffix}")


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this machine (one of another user's counts)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _remove_leftovers(path: Path, directory: bool = False) -> None:
    """Remove the temporary files (or folders, with ``directory``) of ``path`` that a killed
    writer left: hidden names made by :func:`_temp_name` (or :func:`atomic_directory`) whose
    process no longer exists. Errors are ignored: the write itself succeeded."""
    parent = path.parent if str(path.parent) else Path(".")
    if directory:
        pattern = re.compile(rf"\.{re.escape(path.name)}\.(\d+)-[a-z0-9_]{{8}}\.(?:part|old)")
    else:
        pattern = re.compile(rf"\.{re.escape(path.name)}\.(\d+)-[0-9a-f]{{8}}\.part{re.escape(path.suffix)}")
    prefix = f".{path.name}."
    try:
        names = [n for n in os.listdir(parent) if n.startswith(prefix)]
    except OSError:
        return
    for name in names:
        m = pattern.fullmatch(name)
        if m is None or int(m.group(1)) == os.getpid() or _alive(int(m.group(1))):
            continue
        leftover = parent / name
        with contextlib.suppress(OSError):
            mode = os.lstat(leftover).st_mode
            if directory and stat.S_ISDIR(mode):
                shutil.rmtree(leftover, ignore_errors=True)
            elif not directory and stat.S_ISREG(mode):
                os.unlink(leftover)


def _os_error(path: Path, exc: OSError) -> OutputFileError:
    if exc.errno in _FULL:
        return OutputFileError(f"the disk is full writing {path}", path=path)
    return OutputFileError(f"{path}: cannot write ({exc.strerror or exc})", path=path)


def write_with(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> Path:
    """Write ``path`` atomically: ``write`` gets a binary file object of a temporary file beside
    ``path``, which is fsynced and renamed over ``path`` when ``write`` returns.

    Raises
    ------
    OutputFileError
        The target is not a regular file, its folder is missing, the disk is full ("the disk is
        full writing PATH") or another system error; the message names ``path``.
    """
    path = check_output_file(path)
    tmp = None
    try:
        for _ in range(100):
            tmp = _temp_name(path)
            try:
                # O_EXCL: never reuse or follow an existing name; mode 0666 lets the umask decide.
                fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
                break
            except FileExistsError:
                tmp = None
        else:  # pragma: no cover - 100 random names taken
            raise OutputFileError(f"{path}: cannot find a free temporary name", path=path)
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        check_output_file(path)  # it may have become something else meanwhile
        os.replace(tmp, path)
        tmp = None
        _remove_leftovers(path)
        with contextlib.suppress(OSError):  # make the rename itself durable
            dfd = os.open(path.parent if str(path.parent) else ".", os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
    except OSError as exc:
        raise _os_error(path, exc) from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    return path


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write bytes to ``path`` atomically (see :func:`write_with`)."""
    return write_with(path, lambda fh: fh.write(data))


def write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write text to ``path`` atomically (see :func:`write_with`); newlines are written as given."""
    return write_bytes(path, text.encode(encoding))


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """For writers that need a file name (matplotlib, numpy): yield a temporary path beside
    ``path`` that becomes ``path`` when the block succeeds (same checks, errors and clean-up as
    :func:`write_with`)."""
    path = check_output_file(path)
    tmp = _temp_name(path)
    try:
        try:
            yield tmp
        except OutputFileError as exc:  # a writer in the block that writes tmp atomically itself
            if exc.path is not None and Path(exc.path) == tmp:
                raise OutputFileError(str(exc).replace(str(tmp), str(path)), path=path) from None
            raise
        if not tmp.exists():
            raise OutputFileError(f"{path}: nothing was written", path=path)
        try:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            check_output_file(path)
            os.replace(tmp, path)
        except OSError as exc:
            raise _os_error(path, exc) from None
        _remove_leftovers(path)
    except OSError as exc:
        if isinstance(exc, OutputFileError):
            raise
        raise _os_error(path, exc) from None
    finally:
        with contextlib.suppress(OSError):
            if os.path.lexists(tmp):
                os.unlink(tmp)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a fresh hidden folder beside ``path``; when the block succeeds it replaces ``path``
    (an existing folder of that name is removed only then), otherwise it is removed.

    Errors of the block name ``path``, never the hidden folder: an :class:`OutputFileError` or
    ``OSError`` about a file in it ("the disk is full writing ...") is raised as an
    OutputFileError about the same file under ``path``. The caller decides whether an existing
    ``path`` may be replaced (the command line's ``check_output_directory``)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{path.name}.{os.getpid()}-", suffix=".part"))
    except OSError as exc:
        raise _os_error(path, exc) from None

    def named(text: str) -> str:
        return str(text).replace(str(tmp), str(path))

    try:
        try:
            yield tmp
        except OutputFileError as exc:
            where = Path(named(exc.path)) if exc.path is not None else None
            raise OutputFileError(named(str(exc)), path=where) from None
        except OSError as exc:
            if isinstance(exc, OutputFileError):  # pragma: no cover - caught above
                raise
            target = Path(named(exc.filename)) if exc.filename else path
            raise _os_error(target, exc) from None
        try:
            os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private; give it the usual mode
            old = None
            if path.exists():
                old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{path.name}.{os.getpid()}-", suffix=".old"))
                os.rmdir(old)
                os.replace(path, old)
            os.replace(tmp, path)
        except OSError as exc:
            raise _os_error(path, exc) from None
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        _remove_leftovers(path, directory=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def check_input_file(path: str | os.PathLike, what: str = "file", *, max_bytes: int = MAX_INPUT_BYTES,
                     error: Callable[[str], Exception] | None = None) -> os.stat_result:
    """Raise unless ``path`` is a regular file (symbolic links followed) of at most ``max_bytes``.

    ``error`` builds the exception from the message (default: ``OSError``; callers pass their
    own, e.g. ``PatternFileError``); the message names the path and the problem.
    """
    make = error or (lambda message: OSError(message))
    p = os.fspath(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        if os.path.islink(p):
            raise make(f"{p}: is a symbolic link to a missing file ({os.readlink(p)}), not a {what} file") from None
        raise make(f"{p}: no such {what}") from None
    except OSError as exc:
        raise make(f"{p}: cannot read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise make(f"{p}: is {file_kind(st.st_mode)}, not a regular file; give a {what} file")
    if st.st_size > max_bytes:
        raise make(f"{p}: {st.st_size / 2**20:.0f} MiB is larger than the {max_bytes / 2**20:.0f} MiB "
                   f"a {what} may have")
    return st


def read_bytes(path: str | os.PathLike, what: str = "file", *, max_bytes: int = MAX_INPUT_BYTES,
               error: Callable[[str], Exception] | None = None) -> bytes:
    """Bytes of a regular file of at most ``max_bytes`` (checked before and while reading)."""
    make = error or (lambda message: OSError(message))
    st = check_input_file(path, what, max_bytes=max_bytes, error=error)
    p = os.fspath(path)
    try:
        with open(p, "rb") as fh:
            # the size first: read(n) sets n bytes aside before it reads (max_bytes for any file)
            data = fh.read(st.st_size + 1)
            if len(data) == st.st_size + 1:  # it grew since: read on, within the bound
                data += fh.read(max_bytes + 1 - len(data))
    except OSError as exc:
        raise make(f"{p}: cannot read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise make(f"{p}: larger than the {max_bytes / 2**20:.0f} MiB a {what} may have")
    return data


def save_figure(fig, path: str | os.PathLike) -> Path:
    """``fig.savefig`` through :func:`atomic_path` (format from ``path``'s suffix)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=(path.suffix.lstrip(".") or "png"))
    return path
