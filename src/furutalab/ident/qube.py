"""Identify a QUBE-Servo from its three recordings and build a rig preset that records where each value came
from (docs/identification.md, "Real recordings").

Order: the free oscillation (the pendulum, independent of the arm), then the arm from the cable return and the
voltage pulse together (:func:`~furutalab.ident.pulsefits.fit_arm`), or from whichever of them is given. Values the
recordings do not determine stay at the datasheet's.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from furutalab._io import atomic_write_text
from furutalab.errors import ParameterError
from furutalab.ident.checks import check_recording
from furutalab.ident.pulsefits import fit_arm, fit_pulse
from furutalab.ident.quarc import QuarcRecording, read_quarc
from furutalab.ident.realfits import KindFit, apply, fit_cable, fit_pendulum
from furutalab.ident.replay import replay
from furutalab.ident.splits import QUBE_TOLERANCE, Tolerance
from furutalab.plant.rig import Rig

__all__ = ["QubeIdentification", "identify_qube", "identify_recordings", "save_identification", "replay_all", "KINDS"]

KINDS = ("free-oscillation", "cable-return", "voltage-pulse")

#: the preset fields an identification can set
FIELDS = (
    "J_pen",
    "b_p",
    "T_pen",
    "k_cable",
    "theta_rest",
    "c",
    "T_arm",
    "v_arm",
    "J_arm",
    "R_m",
    "k_m",
    "stop_angle",
    "k_stop",
    "restitution",
)


@dataclass(frozen=True)
class QubeIdentification:
    """The fits, the identified rig, and each field's provenance.

    Parameters
    ----------
    fits : dict of str to KindFit
        ``"free-oscillation"`` and ``"arm"`` (whichever the recordings allow).
    rig : Rig
        The datasheet rig with the identified values put in.
    provenance : dict of str to str
        Where each preset field came from.
    values : dict of str to float
        The identified preset values (SI units).
    """

    fits: dict[str, KindFit]
    rig: Rig
    provenance: dict[str, str] = field(default_factory=dict)
    values: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The identification as a JSON-ready dict.

        Returns
        -------
        dict
            ``values``, ``provenance``, ``rig`` and every fit's ``to_dict``.
        """
        return {
            "values": self.values,
            "provenance": self.provenance,
            "rig": self.rig.to_dict(),
            "fits": {k: f.to_dict() for k, f in self.fits.items()},
        }


def identify_qube(
    files: Mapping[str, str | Path], base: Rig, *, friction: str = "auto", tolerance: Tolerance = QUBE_TOLERANCE
) -> QubeIdentification:
    """Identify ``base`` (a datasheet preset) from recording files of :data:`KINDS`.

    The files are read, then identified by :func:`identify_recordings`.

    Parameters
    ----------
    files : mapping of str to path
        ``{kind: path}``.
    base : Rig
        The datasheet preset.
    friction : str
        The pendulum bearing's friction law, or ``"auto"`` (chosen by held-out fit).
    tolerance : Tolerance
        The datasheet values' uncertainty, carried into the splits.

    Returns
    -------
    QubeIdentification
        The fits, the identified rig and the provenance.

    Raises
    ------
    ParameterError
        An unknown kind, no file, or a recording refused by :func:`~furutalab.ident.checks.check_recording`.

    Examples
    --------
    >>> from furutalab.data import qube_servo_3
    >>> files = {"free-oscillation": qube_servo_3("free-oscillation")}
    >>> ident = identify_qube(files, Rig.preset("qube-servo-3"), friction="viscous")
    >>> ident.provenance["J_pen"]
    'J_pen = G - m l^2 with the datasheet m, l, g, from alpha_free_oscilation.csv'
    """
    unknown = sorted(set(files) - set(KINDS))
    if unknown or not files:
        raise ParameterError(f"files must map some of {list(KINDS)} to recordings, got {sorted(files)}")
    recs = {k: read_quarc(v, k) for k, v in files.items()}
    return identify_recordings(recs, base, friction=friction, tolerance=tolerance)


def identify_recordings(
    recs: Mapping[str, QuarcRecording],
    base: Rig,
    *,
    friction: str = "auto",
    tolerance: Tolerance = QUBE_TOLERANCE,
    arm_friction: str = "auto",
    validate: bool = True,
) -> QubeIdentification:
    """Identify ``base`` from recordings already read (what :func:`identify_qube` does after reading).

    Parameters
    ----------
    recs : mapping of str to QuarcRecording
        ``{kind: recording}`` of :data:`KINDS`.
    base : Rig
        The datasheet preset.
    friction : str
        The pendulum bearing's friction law, or ``"auto"`` (chosen by held-out fit).
    tolerance : Tolerance
        The datasheet values' uncertainty carried into the splits (:data:`~furutalab.ident.splits.EXACT` for
        a simulated rig, whose datasheet is its truth).
    arm_friction : str
        The arm's friction law, or ``"auto"``.
    validate : bool
        ``False`` (given laws only) skips the held-out fits and the validation of the free oscillation and the
        cable return.

    Returns
    -------
    QubeIdentification
        The fits, the identified rig and the provenance.

    Raises
    ------
    ParameterError
        An unknown kind, no recording, or a recording refused by
        :func:`~furutalab.ident.checks.check_recording`.

    Examples
    --------
    >>> from furutalab.ident.synthetic import synthetic_recordings
    >>> from furutalab.ident.splits import EXACT
    >>> truth = Rig.preset("qube-servo-3-identified")
    >>> recs = synthetic_recordings(truth, 0)
    >>> found = identify_recordings({"free-oscillation": recs["free-oscillation"]}, truth, tolerance=EXACT)
    >>> lo, hi = found.fits["free-oscillation"].derived["J_pen"].ci95
    >>> bool(lo < truth.params.J_pen < hi)
    True
    """
    unknown = sorted(set(recs) - set(KINDS))
    if unknown or not recs:
        raise ParameterError(f"recordings must map some of {list(KINDS)} to recordings, got {sorted(recs)}")
    for rec in recs.values():  # every file checked before any fit
        check_recording(rec, base)
    fits: dict[str, KindFit] = {}
    rig = base
    if "free-oscillation" in recs:
        fits["free-oscillation"] = fit_pendulum(
            recs["free-oscillation"], rig, friction=friction, tolerance=tolerance, validate=validate
        )
        rig = apply(rig, fits["free-oscillation"].values())
    if "cable-return" in recs and "voltage-pulse" in recs:
        fits["arm"] = fit_arm(
            recs["cable-return"],
            recs["voltage-pulse"],
            rig,
            friction=arm_friction,
            tolerance=tolerance,
            validate=validate,
        )
    elif "cable-return" in recs:
        fits["arm"] = fit_cable(recs["cable-return"], rig, friction=arm_friction, validate=validate)
    elif "voltage-pulse" in recs:
        fits["arm"] = fit_pulse(recs["voltage-pulse"], rig, tolerance=tolerance)
    if "arm" in fits:
        rig = apply(rig, fits["arm"].values())
    values: dict[str, float] = {}
    prov: dict[str, str] = {}
    for f in fits.values():
        values.update({k: v for k, v in f.values().items() if k in FIELDS})
        prov.update({k: v for k, v in f.provenance.items() if k in FIELDS})
    for name in FIELDS:
        if name in values:
            prov.setdefault(name, "by the model chosen")
        else:
            prov[name] = "datasheet" if name in ("J_pen", "J_arm", "c", "b_p", "R_m", "k_m") else "assumed absent"
    for name in ("m", "R", "l", "g"):
        prov[name] = "datasheet"
    return QubeIdentification(fits, rig, prov, values)


def save_identification(ident: QubeIdentification, path: str | Path, *, preset: bool = False) -> Path:
    """Write the identification as JSON (atomically).

    Parameters
    ----------
    ident : QubeIdentification
        The identification.
    path : str or Path
        The file to write.
    preset : bool
        Only the values and their provenance, the form :mod:`furutalab.plant.identified` reads.

    Returns
    -------
    Path
        The file written.
    """
    data = {"values": ident.values, "provenance": ident.provenance} if preset else ident.to_dict()
    return atomic_write_text(path, json.dumps(data, indent=2, default=float) + "\n")


def replay_all(files: Mapping[str, str | Path], rigs: dict[str, Rig]) -> dict[str, dict[str, Any]]:
    """Replay each recording on each named rig.

    Parameters
    ----------
    files : mapping of str to path
        ``{kind: path}``.
    rigs : dict of str to Rig
        ``{name: rig}``.

    Returns
    -------
    dict
        ``{kind: {rig name: Replay}}``.
    """
    out: dict[str, dict[str, Any]] = {}
    for kind, path in files.items():
        rec = read_quarc(path, kind)
        out[kind] = {name: replay(rec, rig, rig_name=name) for name, rig in rigs.items()}
    return out
