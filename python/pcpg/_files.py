"""Safe file output and input: the one place pcpg writes a file and checks what it reads.

Every output file is written to a temporary file in the same folder, flushed to the disk
(``fsync``) and renamed over the target, so a reader sees the old file or the complete new one,
never a half-written one. The temporary file is removed on any failure, Ctrl-C included.

The target must be absent or a regular file: a symbolic link, a device (``/dev/null``), a FIFO,
a socket or a directory is refused with :class:`~pcpg.errors.OutputFileError` (renaming over it
would replace it with a regular file). The new file gets the mode the user's umask gives
(``0666 & ~umask``, usually 0644), like any file a program creates.

Inputs: :func:`check_input_file` refuses anything that is not a regular file (a FIFO or
``/dev/zero`` would block or read until memory runs out) and files larger than a bound.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from pathlib import Path
from typing import Callable, BinaryIO, Iterator

from .errors import OutputFileError

__all__ = ["write_text", "write_bytes", "write_with", "atomic_path", "save_figure", "check_output_file",
           "check_input_file", "read_bytes", "file_kind", "MAX_INPUT_BYTES"]

#: Largest input file (recording or pattern) pcpg reads, in bytes (512 MiB).
MAX_INPUT_BYTES = 512 * 1024 * 1024

_FULL = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))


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
    # from the name (matplotlib, Pillow) still see .png or .gif
    return path.with_name(f".{path.name}.{secrets.token_hex(4)}.part{path.suffix}")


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
    except OSError as exc:
        if isinstance(exc, OutputFileError):
            raise
        raise _os_error(path, exc) from None
    finally:
        with contextlib.suppress(OSError):
            if os.path.lexists(tmp):
                os.unlink(tmp)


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
    check_input_file(path, what, max_bytes=max_bytes, error=error)
    p = os.fspath(path)
    try:
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1)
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
