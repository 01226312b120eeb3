"""Atomic file writes (a run that is interrupted never leaves a half-written result), and TOML reading."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: permissions of written files: rw-r--r-- less the process umask (mkstemp would leave them private)
_FILE_MODE = 0o666 & ~_umask()
#: permissions of created directories (mkdtemp would leave them private)
DIR_MODE = 0o777 & ~_umask()


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[Any]], object]) -> Path:
    """Call ``write(f)`` on a temporary binary file beside ``path``, then rename it over ``path``."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) atomically."""
    return atomic_write(path, lambda f: f.write(text.encode("utf-8")))


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML file's table; a missing file or bad TOML raises ParameterError naming ``what`` and the path."""
    import tomllib

    from furutalab.errors import ParameterError

    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"{what} {str(p)!r} does not exist")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{what} {str(p)!r} is not valid TOML: {exc}") from None
