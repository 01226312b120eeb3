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
    """A recorded experiment: time [s], torque command [N m], arm and pendulum angles [rad], and metadata
    (the excitation's period, periods, actuator lag, computation delay)."""

    t: NDArray[np.float64]
    u: NDArray[np.float64]
    theta: NDArray[np.float64]
    phi: NDArray[np.float64]
    meta: dict[str, float] = field(default_factory=dict)


COLUMNS = ("t", "u", "theta", "phi")


def write_recording(path: str | Path, rec: Recording) -> Path:
    """CSV: ``# key = value`` metadata lines, then the header ``t,u,theta,phi`` (SI units: s, N m, rad, rad)."""
    buf = io.StringIO()
    for k, v in rec.meta.items():
        buf.write(f"# {k} = {v!r}\n")
    buf.write(",".join(COLUMNS) + "\n")
    np.savetxt(buf, np.column_stack([rec.t, rec.u, rec.theta, rec.phi]), delimiter=",", fmt="%.12g")
    return atomic_write_text(path, buf.getvalue())


def read_recording(path: str | Path) -> Recording:
    """Read a recording (see :func:`write_recording`); bad files raise :class:`ParameterError` naming the row and
    column, and suspicious magnitudes warn (a time column in ms, angles in degrees, torque in mN m)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"data file {str(p)!r} does not exist") from None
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
        raise ParameterError(f"{str(p)!r}: only {len(rows)} data rows")
    a = np.array(rows)
    t = a[:, 0]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        r = bad[0]
        raise ParameterError(
            f"{str(p)!r} line {body_start + 3 + r}, column 't': time is not increasing ({t[r]} then {t[r + 1]})"
        )
    dt = np.median(np.diff(t))
    if dt >= 0.5:
        warnings.warn(
            f"{p.name}: median time step {dt:g} - is column 't' in milliseconds? (expected seconds)", stacklevel=2
        )
    if np.max(np.abs(a[:, 1])) > 200:
        warnings.warn(
            f"{p.name}: |u| reaches {np.max(np.abs(a[:, 1])):g} - is column 'u' in mN m? (expected N m)", stacklevel=2
        )
    if np.max(np.abs(np.diff(a[:, 3]))) > 1.0:
        warnings.warn(f"{p.name}: column 'phi' jumps by more than 1 per sample - degrees? (expected rad)", stacklevel=2)
    return Recording(t=t, u=a[:, 1], theta=a[:, 2], phi=a[:, 3], meta=meta)


def estimates_summary(estimates: Sequence[Estimate]) -> str:
    """A text table of estimates (with the true values and errors where known)."""
    lines = [f"{'parameter':10s} {'estimate':>12s} {'95% CI':>27s} {'true':>12s} {'error':>8s}  method"]
    for e in estimates:
        err = f"{(e.value / e.true - 1) * 100:+.2f} %" if e.true else ""
        tv = f"{e.true:.6g}" if e.true is not None else ""
        lines.append(
            f"{e.name:10s} {e.value:12.6g} [{e.ci95[0]:12.6g}, {e.ci95[1]:12.6g}] {tv:>12s} {err:>8s}  {e.method}"
        )
    return "\n".join(lines)
