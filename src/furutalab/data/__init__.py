"""Recordings shipped with furutalab: three experiments on a real Quanser QUBE-Servo 3 (MIT licence; the
licence and the attribution are in ``data/qube_servo_3/``)."""

from __future__ import annotations

from pathlib import Path

from furutalab.errors import ParameterError

__all__ = ["qube_servo_3", "QUBE_SERVO_3_FILES"]

#: The QUBE-Servo 3 recordings by experiment kind (see :data:`furutalab.ident.quarc.LAYOUTS`).
QUBE_SERVO_3_FILES = {
    "free-oscillation": "alpha_free_oscilation.csv",
    "cable-return": "cable_data_ang_2.csv",
    "voltage-pulse": "contact_limit.csv",
}


def qube_servo_3(kind: str) -> Path:
    """Return the path of the shipped QUBE-Servo 3 recording of one experiment kind.

    Parameters
    ----------
    kind : {"free-oscillation", "cable-return", "voltage-pulse"}
        The experiment (a key of :data:`QUBE_SERVO_3_FILES`).

    Returns
    -------
    pathlib.Path
        The CSV file inside the installed package.

    Raises
    ------
    ParameterError
        If ``kind`` is not one of the three.

    Examples
    --------
    >>> qube_servo_3("voltage-pulse").name
    'contact_limit.csv'
    """
    try:
        name = QUBE_SERVO_3_FILES[kind]
    except KeyError:
        raise ParameterError(f"kind must be one of {sorted(QUBE_SERVO_3_FILES)}, got {kind!r}") from None
    return Path(__file__).parent / "qube_servo_3" / name
