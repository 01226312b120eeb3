"""Recordings exported from QUARC (Quanser's real-time software) as CSV, read as they are.

QUARC writes one header line that names only two columns (``"Time","data"``) however many there are, numbers
with six significant digits, and angles in whatever unit the model used. The layouts of the three experiments
that identify a QUBE-Servo (docs/identification.md, "Real recordings") are declared in :data:`LAYOUTS`; the
loader converts every column to SI units (rad, rad/s, V, A) and checks the file through the same validation as
furutalab's own recordings. The angle unit is checked against the encoder's count: a 2048-count encoder moves
in steps of 0.003068 rad, or 0.1758 deg, so the smallest step in a column tells which unit it is in.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError
from furutalab.ident.recording import read_text_file

__all__ = ["Layout", "LAYOUTS", "QuarcRecording", "read_quarc", "angle_unit"]


@dataclass(frozen=True)
class Layout:
    """The columns of one kind of QUARC recording: ``(name, unit)`` pairs in file order, and what was done.

    Attributes
    ----------
    kind : str
        The experiment's name, a key of :data:`LAYOUTS` (e.g. ``"voltage-pulse"``).
    columns : tuple of (str, str)
        ``(name, unit)`` per CSV column in file order, time first. Units are ``"s"``, ``"V"``, ``"A"``,
        ``"rad/s"``, or ``"angle"`` (degrees or radians, decided on reading).
    description : str
        What was done on the rig to record it.
    """

    kind: str
    columns: tuple[tuple[str, str], ...]
    description: str

    @property
    def names(self) -> tuple[str, ...]:
        """The column names in file order."""
        return tuple(c for c, _ in self.columns)


#: The declared layouts. Units: ``s``, ``V``, ``A``, ``rad/s``, and ``angle`` (degrees or radians, as the
#: file says or as the user states).
LAYOUTS: dict[str, Layout] = {
    "free-oscillation": Layout(
        "free-oscillation",
        (("t", "s"), ("alpha", "angle")),
        "arm held, pendulum released from a small angle; alpha from the hanging rest",
    ),
    "cable-return": Layout(
        "cable-return",
        (("t", "s"), ("theta", "angle")),
        "motor unpowered, arm pushed aside, held and released: the encoder cable brings it back",
    ),
    "voltage-pulse": Layout(
        "voltage-pulse",
        (("t", "s"), ("Vm", "V"), ("Im", "A"), ("theta_dot", "rad/s"), ("theta", "angle")),
        "from rest, a voltage pulse drives the arm into its end stop",
    ),
}

#: encoder counts per revolution assumed when checking the angle unit
COUNTS = 2048


@dataclass(frozen=True)
class QuarcRecording:
    """A QUARC recording in SI units: time ``t`` [s] and the layout's columns (angles in rad).

    Attributes
    ----------
    kind : str
        The layout it was read with (a key of :data:`LAYOUTS`).
    path : str
        The file it was read from.
    t : ndarray, shape (N,)
        Time from the first sample [s] (starts at 0).
    data : dict of str to ndarray
        The layout's other columns by name, each shape (N,), in SI units (angles in rad, rates in rad/s,
        voltage in V, current in A).
    """

    kind: str
    path: str
    t: NDArray[np.float64]
    data: dict[str, NDArray[np.float64]] = field(default_factory=dict)

    @property
    def dt(self) -> float:
        """The sample time [s] (median step)."""
        return float(np.median(np.diff(self.t)))


def angle_unit(values: NDArray[np.float64], counts: int = COUNTS) -> str | None:
    """Tell the unit of an encoder angle column, ``"deg"`` or ``"rad"``, from its smallest non-zero step.

    The step must be one encoder count, ``360 / counts`` degrees or ``2 pi / counts`` radians, within 2 %.

    Parameters
    ----------
    values : array_like, shape (N,)
        The angle column as recorded.
    counts : int
        Encoder counts per revolution.

    Returns
    -------
    {"deg", "rad"} or None
        The unit, or None when the column never moves or its steps fit neither unit.

    Examples
    --------
    >>> import numpy as np
    >>> angle_unit(np.array([0.0, 0.17578125, 0.3515625]))
    'deg'
    >>> angle_unit(np.array([0.0, 0.00306796, 0.00613592]))
    'rad'
    """
    d = np.abs(np.diff(np.asarray(values, float)))
    d = d[d > 0]
    if d.size == 0:
        return None
    step = float(np.min(d))
    for unit, q in (("deg", 360.0 / counts), ("rad", 2 * np.pi / counts)):
        if abs(step / q - round(step / q)) < 0.02 and round(step / q) >= 1 and step / q < 1.5:
            return unit
    return None


def _rows(p: Path, text: str, ncol: int) -> NDArray[np.float64]:
    lines = text.splitlines()
    if not lines:
        raise ParameterError(f"{str(p)!r} is empty")
    start = 1 if any(ch.isalpha() for ch in lines[0]) else 0
    rows = []
    for j, line in enumerate(lines[start:], start=start + 1):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != ncol:
            raise ParameterError(f"{str(p)!r} line {j}: {len(cells)} column(s), the layout has {ncol}")
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            raise ParameterError(f"{str(p)!r} line {j}: cannot read numbers from {line!r}") from None
        if not all(np.isfinite(vals)):
            raise ParameterError(f"{str(p)!r} line {j}: a value is NaN or infinite")
        rows.append(vals)
    if len(rows) < 16:
        raise ParameterError(f"{str(p)!r}: only {len(rows)} data rows (a header only?); a recording needs at least 16")
    return np.array(rows)


def _check_time(p: Path, t: NDArray[np.float64]) -> float:
    steps = np.diff(t)
    if np.any(steps <= 0):
        r = int(np.nonzero(steps <= 0)[0][0])
        raise ParameterError(f"{str(p)!r} row {r + 2}: time is not increasing ({t[r]} then {t[r + 1]})")
    dt = float(np.median(steps))
    if np.max(steps) > 1.2 * dt or np.min(steps) < 0.8 * dt:
        raise ParameterError(
            f"{str(p)!r}: the time step varies from {np.min(steps):g} s to {np.max(steps):g} s around its median "
            f"{dt:g} s (mixed rates, e.g. 250 and 500 Hz rows, or dropped samples); export one rate"
        )
    return dt


def read_quarc(path: str | Path, kind: str, *, unit: str | None = None) -> QuarcRecording:
    """Read a QUARC CSV of one of the :data:`LAYOUTS` kinds.

    Parameters
    ----------
    path : path
        The CSV file, as QUARC wrote it.
    kind : {"free-oscillation", "cable-return", "voltage-pulse"}
        The experiment, which fixes the columns (:data:`LAYOUTS`).
    unit : {"deg", "rad"} or None
        The unit of the angle columns. None: the unit the encoder steps show (:func:`angle_unit`; rad, with a
        warning, when they show none); a stated unit that the steps contradict is refused.

    Returns
    -------
    QuarcRecording
        Time from 0 [s] and the layout's columns in SI units (angles in rad).

    Raises
    ------
    ParameterError
        When ``kind`` or ``unit`` is unknown, the file is missing, not UTF-8 text or empty, a row has another
        number of columns than the layout or a value that is not a finite number, there are fewer than 16
        data rows, time does not increase or its step varies by more than 20 % (mixed rates), or ``unit``
        contradicts the encoder steps.

    Warns
    -----
    UserWarning
        When an angle column's steps match no encoder count, or it moves faster than 100 rad/s.

    Examples
    --------
    >>> from furutalab.data import qube_servo_3
    >>> rec = read_quarc(qube_servo_3("cable-return"), "cable-return")
    >>> round(1 / rec.dt), round(float(rec.data["theta"].max()), 3)
    (500, 1.577)
    """
    if kind not in LAYOUTS:
        raise ParameterError(f"kind must be one of {sorted(LAYOUTS)}, got {kind!r}")
    if unit not in (None, "deg", "rad"):
        raise ParameterError(f"unit must be 'deg', 'rad' or None, got {unit!r}")
    lay = LAYOUTS[kind]
    p = Path(path)
    a = _rows(p, read_text_file(p), len(lay.columns))
    t = a[:, 0]
    dt = _check_time(p, t)
    data: dict[str, NDArray[np.float64]] = {}
    for i, (name, u) in enumerate(lay.columns[1:], start=1):
        col = a[:, i]
        if u == "angle":
            col = _angle(p, name, col, dt, unit)
        data[name] = col
    return QuarcRecording(kind, str(p), t - t[0], data)


def _angle(p: Path, name: str, col: NDArray[np.float64], dt: float, unit: str | None) -> NDArray[np.float64]:
    seen = angle_unit(col)
    if unit is not None and seen is not None and seen != unit:
        raise ParameterError(
            f"{str(p)!r}: column {name!r} moves in steps of one encoder count in {seen}, but unit={unit!r} was "
            f"given; pass unit={seen!r} (--unit {seen})"
        )
    use = unit or seen
    if use is None:
        use = "rad"
        warnings.warn(
            f"{p.name}: the steps of column {name!r} match no {COUNTS}-count encoder in deg or rad; read as rad",
            stacklevel=3,
        )
    out = np.deg2rad(col) if use == "deg" else col
    rate = float(np.max(np.abs(np.diff(out))) / dt)
    if rate > 100.0:
        warnings.warn(f"{p.name}: column {name!r} moves at up to {rate:.3g} rad/s - is the unit right?", stacklevel=3)
    return out
