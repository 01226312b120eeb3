"""The identified rig of a bring-up, kept as a rig file (docs/bringup.md, "The identified rig as a file").

The identify step writes ``03-identify/rig.json`` (:func:`write_identified`, a rig file of
:mod:`furutalab.plant.rig_file`); the later steps read it back (:func:`identified_rig`) and hand its path to the
tuner (:func:`furutalab.tune.search.tune`), the design file and the campaign spec, which all take a rig file
where they take a preset's name. ``furutalab tune --rig``, ``furutalab run --rig`` and a campaign's ``plant``
take the same file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["write_identified", "identified_rig", "rig_file", "RIG_FILE"]

#: the identified rig's file in the identify step's folder
RIG_FILE = "rig.json"


def write_identified(folder: Path, base: str, values: dict[str, float], provenance: dict[str, str]) -> Path:
    """Write the datasheet preset ``base`` with the identified ``values`` put in as ``folder/rig.json``.

    Parameters
    ----------
    folder : path
        The identify step's folder.
    base : str
        The datasheet preset's name.
    values : dict
        The identified values by preset field name (:data:`furutalab.ident.qube.FIELDS`).
    provenance : dict
        Where each value came from.

    Returns
    -------
    Path
        The rig file: the whole rig (``rig``), and ``base``, ``values`` and ``provenance`` beside it.

    Examples
    --------
    >>> import tempfile
    >>> from furutalab.plant.rig_file import load_rig
    >>> p = write_identified(Path(tempfile.mkdtemp()), "qube-servo-3", {"J_pen": 4e-5}, {"J_pen": "a test"})
    >>> load_rig(p).params.J_pen
    4e-05
    """
    from furutalab.plant.rig import Rig, apply_values
    from furutalab.plant.rig_file import save_rig

    rig = apply_values(Rig.preset(base), values)
    return save_rig(rig, Path(folder) / RIG_FILE, base=base, values=values, provenance=provenance)


def rig_file(done: dict[str, Any]) -> Path:
    """The identified rig's file of a bring-up whose identify step is done.

    Parameters
    ----------
    done : dict
        The steps done (:func:`furutalab.bringup.steps.run_steps`).

    Returns
    -------
    Path
        ``03-identify/rig.json`` (absolute).
    """
    return (Path(done["identify"]["folder"]) / RIG_FILE).resolve()


def identified_rig(done: dict[str, Any]) -> Any:
    """The identified rig of a bring-up, read from its rig file (:func:`rig_file`).

    Parameters
    ----------
    done : dict
        The steps done.

    Returns
    -------
    Rig
        The rig.
    """
    from furutalab.plant.rig_file import load_rig

    return load_rig(rig_file(done), "the identified rig")
