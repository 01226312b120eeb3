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
FILE_MODE = 0o666 & ~_umask()
#: permissions of created directories (mkdtemp would leave them private)
DIR_MODE = 0o777 & ~_umask()


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[Any]], object]) -> Path:
    """Call ``write(f)`` on a temporary binary file beside ``path``, then rename it over ``path``."""
    target = check_file_target("output", path)
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.tmp-{os.getpid()}-", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, FILE_MODE)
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


def check_file_target(what: str, path: str | os.PathLike[str]) -> Path:
    """``path`` as a file that can be written: not a directory, its parent not a file.

    Parameters
    ----------
    what : str
        The argument's name for the error (``"--out"``).
    path : path
        The file to be written.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ParameterError
        ``path`` is a directory, or a component of its parent is a file.
    """
    from furutalab.errors import ParameterError

    target = Path(path)
    if target.is_dir():
        raise ParameterError(f"{what} must name a file, got the directory {str(target)!r}")
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ParameterError(f"{what}: {str(parent)!r} is a file, so {str(target)!r} cannot be written")
            break
    return target


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def clean_stale(out: Path) -> list[Path]:
    """Remove what interrupted runs left beside ``out``: ``.NAME.tmp-PID-*`` and ``.NAME.old-PID`` folders and
    files whose process is gone. Returns what was removed."""
    import shutil

    removed: list[Path] = []
    if not out.parent.is_dir():
        return removed
    for entry in out.parent.glob(f".{out.name}.*"):
        tag = entry.name[len(out.name) + 2 :]
        kind, _, rest = tag.partition("-")
        pid_text = rest.split("-", 1)[0].split(".", 1)[0]
        if kind not in ("tmp", "old") or not pid_text.isdigit() or _pid_alive(int(pid_text)):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry)
    return removed


#: the marker that a directory was written by furutalab (so a later run may replace it)
OUTPUT_MARKER = ".furutalab-output"


class StagedFiles:
    """Several output files written aside and renamed into place together (:func:`staged_files`)."""

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []
        #: the files renamed into place by :meth:`commit`
        self.committed: list[Path] = []

    def path(self, path: str | os.PathLike[str], what: str = "output") -> Path:
        """A temporary path beside ``path`` (with its suffix) to write to; it is renamed to ``path`` at commit."""
        target = check_file_target(what, path)
        target.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(target)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.tmp-{os.getpid()}-", suffix=target.suffix, dir=target.parent)
        os.close(fd)
        self._pending.append((Path(tmp), target))
        return Path(tmp)

    def write(self, path: str | os.PathLike[str], write: Callable[[IO[Any]], object]) -> Path:
        """Write one file's content to a temporary file beside ``path``; it is renamed at commit."""
        tmp = self.path(path)
        target = self._pending[-1][1]
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, FILE_MODE)
        return target

    def write_text(self, path: str | os.PathLike[str], text: str) -> Path:
        """:meth:`write` of UTF-8 text."""
        return self.write(path, lambda f: f.write(text.encode("utf-8")))

    def commit(self) -> list[Path]:
        """Rename every staged file into place, with SIGINT and SIGTERM held back until all are renamed."""
        import signal

        held = {signal.SIGINT, signal.SIGTERM}
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
        try:
            for tmp, target in self._pending:
                os.replace(tmp, target)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        self.committed = [t for _, t in self._pending]
        self._pending = []
        return self.committed

    def discard(self) -> None:
        """Remove every staged file (an error or an interruption before the commit)."""
        for tmp, _ in self._pending:
            tmp.unlink(missing_ok=True)
        self._pending = []


def staged_files() -> Any:
    """A context manager that yields a :class:`StagedFiles`: the files are renamed into place together when
    the block ends normally, and none is when it raises (or is interrupted), so a run never leaves a mix of an
    old and a new output.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with staged_files() as st:
    ...     _ = st.write_text(d / "a.txt", "1")
    ...     _ = st.write_text(d / "b.txt", "2")
    ...     sorted(p.name for p in d.iterdir() if not p.name.startswith("."))
    []
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt', 'b.txt']
    """
    import contextlib

    @contextlib.contextmanager
    def _cm() -> Any:
        st = StagedFiles()
        try:
            yield st
        except BaseException:
            st.discard()
            raise
        st.commit()

    return _cm()


def output_dir(out: str | os.PathLike[str], what: str = "--out") -> Any:
    """A context manager that builds an output directory aside and swaps it in when the block ends normally.

    The directory is built as ``.NAME.tmp-PID-*`` beside ``out`` and holds :data:`OUTPUT_MARKER`. ``out`` may
    be missing, empty, or a directory an earlier furutalab run wrote (it is then replaced whole); a
    non-empty directory furutalab did not write is refused, so nothing the user kept there is deleted. What
    interrupted runs left beside ``out`` is removed first (:func:`clean_stale`).

    Parameters
    ----------
    out : path
        The output directory.
    what : str
        The argument's name for errors.

    Yields
    ------
    Path
        The directory to write into.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()) / "report"
    >>> with output_dir(d) as tmp:
    ...     _ = (tmp / "index.html").write_text("ok")
    >>> sorted(p.name for p in d.iterdir())
    ['.furutalab-output', 'index.html']
    """
    import contextlib
    import shutil

    from furutalab.errors import ParameterError

    d = Path(out)
    if d.exists() and not d.is_dir():
        raise ParameterError(f"{what} must be a directory, got the file {str(d)!r}")
    if d.is_dir() and any(d.iterdir()) and not (d / OUTPUT_MARKER).exists():
        raise ParameterError(
            f"{what} {str(d)!r} is a non-empty directory that furutalab did not write; "
            "give a new or empty directory (nothing in it was touched)"
        )

    @contextlib.contextmanager
    def _cm() -> Any:
        d.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(d)
        tmp = Path(tempfile.mkdtemp(prefix=f".{d.name}.tmp-{os.getpid()}-", dir=d.parent))
        tmp.chmod(DIR_MODE)
        try:
            (tmp / OUTPUT_MARKER).write_text("written by furutalab; a later run may replace this directory\n")
            yield tmp
            _swap_dir(tmp, d)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    return _cm()


def _swap_dir(tmp: Path, out: Path) -> None:
    """Replace directory ``out`` by ``tmp`` (two renames with SIGINT/SIGTERM held; the old one removed after)."""
    import shutil
    import signal

    old = out.parent / f".{out.name}.old-{os.getpid()}"
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        if out.exists():
            out.rename(old)
        tmp.rename(out)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
    shutil.rmtree(old, ignore_errors=True)
