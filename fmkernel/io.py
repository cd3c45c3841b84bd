"""File output helpers: every output file is written to a temporary file and renamed, so a failed
command never leaves a half-written file behind."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["dumps_json", "write_atomic", "write_json_atomic"]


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
