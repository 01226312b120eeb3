"""Rig presets identified from recordings: the values and their provenance live in a JSON file shipped with
the package, written by ``furutalab identify --quarc ...`` (docs/identification.md, "Real recordings").

This module reads the data only; :func:`furutalab.plant.rig.identified_preset` builds the rig from it (so the
physics of a rig never depends on where its values came from, and the two modules do not import each other).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from furutalab.errors import ParameterError

__all__ = ["identified_data", "provenance", "IDENTIFIED"]

#: identified preset -> (its datasheet preset, the JSON file under furutalab/data)
IDENTIFIED = {"qube-servo-3-identified": ("qube-servo-3", "qube_servo_3/identified.json")}


def identified_data(name: str) -> dict[str, Any]:
    """The shipped identification of the preset ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`IDENTIFIED`.

    Returns
    -------
    dict
        ``values`` (parameter name -> identified value, SI units) and ``provenance`` (parameter name -> where it
        came from), as ``furutalab identify --quarc`` writes them.

    Raises
    ------
    ParameterError
        ``name`` is not an identified preset.

    Examples
    --------
    >>> sorted(identified_data("qube-servo-3-identified"))
    ['provenance', 'values']
    """
    if name not in IDENTIFIED:
        raise ParameterError(f"identified preset must be one of {sorted(IDENTIFIED)}, got {name!r}")
    path = Path(__file__).parent.parent / "data" / IDENTIFIED[name][1]
    return dict(json.loads(path.read_text(encoding="utf-8")))


def provenance(name: str) -> dict[str, str]:
    """Where each field of an identified preset came from (file and experiment, datasheet, or assumed).

    Parameters
    ----------
    name : str
        A key of :data:`IDENTIFIED`.

    Returns
    -------
    dict of str to str
        Parameter name -> its provenance.

    Examples
    --------
    >>> provenance("qube-servo-3-identified")["m"]
    'datasheet'
    """
    return dict(identified_data(name)["provenance"])
