"""File output helpers: every output file is written to a temporary file and renamed, so a failed
command never leaves a half-written file behind."""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "check_output_path",
    "dumps_json",
    "stdout_silenced",
    "write_atomic",
    "write_json_atomic",
    "write_output",
]


def check_output_path(path: str | os.PathLike[str], *, field: str, what: str) -> None:
    """Check, before any work, that ``path`` can be an output file: not a directory, and in a
    directory that exists.  Raises :class:`~fmkernel.errors.InputError` naming ``field``."""
    from .errors import InputError

    p = Path(path)
    if p.is_dir():
        raise InputError(f"{path} is a directory", field=field,
                         fix=f"give a file name for the {what}")
    if not p.resolve().parent.is_dir():
        raise InputError(f"the directory of {path} does not exist", field=field,
                         fix=f"create it or write the {what} elsewhere")


def write_output(path: str | os.PathLike[str], data: str | bytes, *, field: str) -> None:
    """:func:`write_atomic` for a command's output file: a write failure (permissions, full
    disk) is an :class:`~fmkernel.errors.InputError` naming ``field``, not a traceback."""
    from .errors import InputError

    try:
        write_atomic(path, data)
    except OSError as exc:
        raise InputError(f"cannot write {path}: {exc.strerror or exc}", field=field,
                         fix="choose a writable path") from None


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Write ``data`` to ``path`` atomically (same-directory temporary file, then rename)."""
    p = Path(path)
    directory = p.parent if str(p.parent) else Path(".")
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def dumps_json(obj: Any) -> str:
    """JSON text as fmkernel prints it (indented, key order kept, trailing newline)."""
    return json.dumps(obj, indent=2) + "\n"


def write_json_atomic(path: str | os.PathLike[str], obj: Any) -> None:
    write_atomic(path, dumps_json(obj))


@contextlib.contextmanager
def stdout_silenced() -> Iterator[None]:
    """Point file descriptor 1 at /dev/null for C-level output (e.g. the banner the first
    ``highspy.Highs()`` of a process prints, which no option silences), so ``--json`` output
    stays clean."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        with contextlib.suppress(Exception):
            ctypes.CDLL(None).fflush(None)  # flush C stdio while fd 1 is still /dev/null
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
