"""Recordings: CSV files with `# key = value` metadata, written atomically and validated on reading."""

from __future__ import annotations

import contextlib
import io
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from furutalab._io import atomic_write_text
from furutalab.errors import ParameterError
from furutalab.ident.fits import Estimate


# ------------------------------------------------------------------------------------ data files
@dataclass(frozen=True)
class Recording:
    """A recorded experiment: time [s], torque command [N m], arm and pendulum angles [rad], and metadata.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time [s], increasing.
    u : ndarray, shape (N,)
        Torque command [N m].
    theta : ndarray, shape (N,)
        Arm angle [rad].
    phi : ndarray, shape (N,)
        Pendulum angle [rad].
    meta : dict of str to float
        The ``# key = value`` settings of the file, e.g. ``dt`` [s], ``period_samples``, ``periods``,
        ``actuator_lag_s`` [s], ``delay_samples``.
    """

    t: NDArray[np.float64]
    u: NDArray[np.float64]
    theta: NDArray[np.float64]
    phi: NDArray[np.float64]
    meta: dict[str, float] = field(default_factory=dict)


COLUMNS = ("t", "u", "theta", "phi")


def write_recording(path: str | Path, rec: Recording) -> Path:
    """Write a recording as CSV, atomically: ``# key = value`` metadata lines, then ``t,u,theta,phi`` columns.

    Parameters
    ----------
    path : str or Path
        The file to write (replaced atomically if it exists).
    rec : Recording
        The data, in SI units (s, N m, rad, rad); written with 12 significant digits.

    Returns
    -------
    Path
        The file written.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> from pathlib import Path
    >>> t = np.arange(32) * 1e-3
    >>> rec = Recording(t, np.sin(t), 0.5 * t, 0 * t, {"dt": 1e-3})
    >>> with tempfile.TemporaryDirectory() as d:
    ...     back = read_recording(write_recording(Path(d) / "r.csv", rec))
    >>> bool(np.allclose(back.theta, rec.theta)), back.meta
    (True, {'dt': 0.001})
    """
    buf = io.StringIO()
    for k, v in rec.meta.items():
        buf.write(f"# {k} = {v!r}\n")
    buf.write(",".join(COLUMNS) + "\n")
    np.savetxt(buf, np.column_stack([rec.t, rec.u, rec.theta, rec.phi]), delimiter=",", fmt="%.12g")
    return atomic_write_text(path, buf.getvalue())


#: angular rate [rad/s] past which an angle column is taken to be in degrees (a pendulum rig's links stay well
#: below it: 100 rad/s is about 950 rpm)
MAX_RATE = 100.0

#: metadata keys that must be whole numbers, with their allowed range
_INT_KEYS = {"period_samples": (16, 10**7), "periods": (1, 10**4), "delay_samples": (0, 100)}


def read_text_file(p: Path) -> str:
    """The file as text: UTF-8 (a byte-order mark is accepted); UTF-16, other encodings and binary files refused.

    Parameters
    ----------
    p : Path
        The data file.

    Returns
    -------
    str
        Its decoded text.

    Raises
    ------
    ParameterError
        When the file does not exist, is a directory, is UTF-16 or binary (a NUL byte in its first 4 KiB),
        or is not valid UTF-8.
    """
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ParameterError(f"data file {str(p)!r} does not exist") from None
    except IsADirectoryError:
        raise ParameterError(f"data file {str(p)!r} is a directory") from None
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ParameterError(f"{str(p)!r} is UTF-16 text; save it as UTF-8 (plain CSV)")
    if b"\x00" in raw[:4096]:
        raise ParameterError(f"{str(p)!r} is a binary file, not a CSV recording")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"{str(p)!r} is not UTF-8 text (byte {exc.start}); save the recording as UTF-8 CSV"
        ) from None


def _check_meta(p: Path, meta: dict[str, float], rows: int) -> None:
    """The excitation settings of a recording's ``# key = value`` lines: finite, in range, whole where counted."""
    for key, v in meta.items():
        if not np.isfinite(v):
            raise ParameterError(f"{str(p)!r}: '# {key} = {v}' must be finite")
    if "dt" in meta and not meta["dt"] > 0:
        raise ParameterError(f"{str(p)!r}: '# dt = {meta['dt']:g}' must be > 0 [s]")
    lag = meta.get("actuator_lag_s")
    if lag is not None and not 0.0 <= lag < 1.0:
        raise ParameterError(f"{str(p)!r}: '# actuator_lag_s = {lag:g}' must be in [0, 1) s")
    for key, (lo, hi) in _INT_KEYS.items():
        c = meta.get(key)
        if c is not None and (c != round(c) or not lo <= c <= hi):
            raise ParameterError(f"{str(p)!r}: '# {key} = {c:g}' must be a whole number in [{lo}, {hi}]")
    if "period_samples" in meta and meta["period_samples"] * meta.get("periods", 1) > rows:
        need = int(meta["period_samples"] * meta.get("periods", 1))
        raise ParameterError(
            f"{str(p)!r}: {rows} data rows cannot hold {int(meta.get('periods', 1))} period(s) of "
            f"{int(meta['period_samples'])} samples ({need} rows)"
        )


def read_recording(path: str | Path) -> Recording:
    """Read and validate a recording written by :func:`write_recording` (or by hand in the same format).

    Bad files raise :class:`ParameterError` naming the line and column; suspicious magnitudes warn (a time
    column in ms, angles in degrees, torque in mN m). Extra columns are ignored.

    Parameters
    ----------
    path : str or Path
        The CSV file: optional ``# key = value`` lines, a header naming at least ``t, u, theta, phi``, then
        rows in SI units (s, N m, rad, rad).

    Returns
    -------
    Recording
        The four columns and the numeric metadata.

    Raises
    ------
    ParameterError
        When the file cannot be read as UTF-8 text (:func:`read_text_file`), the header is missing or lacks a
        column, a value is not a finite number, there are fewer than 16 rows, time does not increase, its
        median step disagrees with ``# dt``, or a metadata value is out of range (``dt`` <= 0,
        ``actuator_lag_s`` outside [0, 1) s, ``period_samples``/``periods``/``delay_samples`` not whole or out
        of range, or more periods than rows).

    Warns
    -----
    UserWarning
        When the time step varies by more than 50 %, the median step is >= 0.5 (ms?), ``|u|`` exceeds 200
        (mN m?), or an angle moves by more than 1 per sample or faster than :data:`MAX_RATE` (degrees?).
    """
    p = Path(path)
    text = read_text_file(p)
    meta: dict[str, float] = {}
    lines = text.splitlines()
    body_start = 0
    for i, line in enumerate(lines):
        if line.startswith("#"):
            if "=" in line:
                k, v = line[1:].split("=", 1)
                with contextlib.suppress(ValueError):
                    meta[k.strip()] = float(v.strip().strip("'\""))
            body_start = i + 1
        else:
            break
    if body_start >= len(lines):
        raise ParameterError(f"{str(p)!r}: no header line (expected columns {', '.join(COLUMNS)})")
    header = [h.strip() for h in lines[body_start].split(",")]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise ParameterError(
            f"{str(p)!r}: missing column(s) {missing}; the header is {header}, expected "
            f"{list(COLUMNS)} in SI units (s, N m, rad, rad)"
        )
    idx = [header.index(c) for c in COLUMNS]
    rows = []
    for j, line in enumerate(lines[body_start + 1 :], start=body_start + 2):
        if not line.strip():
            continue
        cells = line.split(",")
        try:
            vals = [float(cells[i]) for i in idx]
        except (ValueError, IndexError):
            raise ParameterError(f"{str(p)!r} line {j}: cannot read numbers from {line!r}") from None
        for col, val in zip(COLUMNS, vals, strict=True):
            if not np.isfinite(val):
                raise ParameterError(f"{str(p)!r} line {j}, column {col!r}: value is {val} (NaN or infinite)")
        rows.append(vals)
    if len(rows) < 16:
        raise ParameterError(f"{str(p)!r}: only {len(rows)} data rows (a recording needs at least 16)")
    _check_meta(p, meta, len(rows))
    a = np.array(rows)
    t = a[:, 0]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        r = bad[0]
        raise ParameterError(
            f"{str(p)!r} line {body_start + 3 + r}, column 't': time is not increasing ({t[r]} then {t[r + 1]})"
        )
    dt = np.median(np.diff(t))
    if "dt" in meta and abs(dt - meta["dt"]) > 1e-6 * meta["dt"] + 1e-12:
        raise ParameterError(
            f"{str(p)!r}: the time column steps by {dt:g} s but '# dt = {meta['dt']:g}' says otherwise; "
            "fix one of them (a time column in ms, or a wrong header line?)"
        )
    steps = np.diff(t)
    if np.max(steps) > 1.5 * dt or np.min(steps) < 0.5 * dt:
        warnings.warn(
            f"{p.name}: the time step varies from {np.min(steps):g} s to {np.max(steps):g} s around its median "
            f"{dt:g} s (mixed rates or dropped samples?); the compression assumes a uniform rate",
            stacklevel=2,
        )
    if dt >= 0.5:
        warnings.warn(
            f"{p.name}: median time step {dt:g} - is column 't' in milliseconds? (expected seconds)", stacklevel=2
        )
    if np.max(np.abs(a[:, 1])) > 200:
        warnings.warn(
            f"{p.name}: |u| reaches {np.max(np.abs(a[:, 1])):g} - is column 'u' in mN m? (expected N m)", stacklevel=2
        )
    for col, j in (("theta", 2), ("phi", 3)):
        step = np.abs(np.diff(a[:, j]))
        rate = float(np.max(step) / dt)
        if np.max(step) > 1.0 or rate > MAX_RATE:
            warnings.warn(
                f"{p.name}: column {col!r} moves by up to {np.max(step):.3g} per sample ({rate:.3g} per second, "
                f"past {MAX_RATE:g} rad/s) - degrees? (expected rad)",
                stacklevel=2,
            )
    return Recording(t=t, u=a[:, 1], theta=a[:, 2], phi=a[:, 3], meta=meta)


def estimates_summary(estimates: Sequence[Estimate]) -> str:
    """A text table of estimates (with the true values and errors where known).

    Parameters
    ----------
    estimates : sequence of Estimate
        The estimates, one row each in this order.

    Returns
    -------
    str
        A header line and one line per estimate: name, value, 95 % interval, true value and relative error [%]
        when ``true`` is set, and the method.
    """
    lines = [f"{'parameter':10s} {'estimate':>12s} {'95% CI':>27s} {'true':>12s} {'error':>8s}  method"]
    for e in estimates:
        err = f"{(e.value / e.true - 1) * 100:+.2f} %" if e.true else ""
        tv = f"{e.true:.6g}" if e.true is not None else ""
        lines.append(
            f"{e.name:10s} {e.value:12.6g} [{e.ci95[0]:12.6g}, {e.ci95[1]:12.6g}] {tv:>12s} {err:>8s}  {e.method}"
        )
    return "\n".join(lines)
