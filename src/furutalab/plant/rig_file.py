"""Rigs named by a preset or read from a rig file (docs/bringup.md, "The identified rig as a file").

A rig file is JSON with a ``"rig"`` table, the whole rig as :meth:`furutalab.plant.rig.Rig.to_dict` writes it
(``params``, ``hardware``, ``payload``): ``identification.json`` of ``furutalab identify --out`` and the
bring-up's ``03-identify/rig.json`` are rig files. A file may instead give ``"base"`` (a preset's name) and
``"values"`` (identified values, :func:`furutalab.plant.rig.apply_values`). The commands and specs that take a
rig (``furutalab tune --rig``, a design file's ``rig``, a campaign's ``plant``) take either, through
:func:`load_rig`.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

from furutalab.errors import ParameterError
from furutalab.plant.friction import ArmFriction
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import Rig, RigParams, WaterTip, apply_values, rig_names
from furutalab.plant.rig_effects import Cable, DeadBand, EndStops, PendulumFriction

__all__ = ["load_rig", "rig_from_dict", "save_rig", "is_rig_file", "rig_label"]

_PARTS = {"friction": ArmFriction, "cable": Cable, "stops": EndStops, "pendulum_friction": PendulumFriction,
          "deadband": DeadBand}  # fmt: skip


def _build(what: str, cls: Any, d: Any) -> Any:
    if not isinstance(d, dict):
        raise ParameterError(f"{what} must be a table of {cls.__name__}'s fields, got {type(d).__name__}")
    try:
        return cls(**d)
    except TypeError as e:
        raise ParameterError(f"{what}: {e}") from None


def rig_from_dict(d: Any, what: str = "rig") -> Rig:
    """The rig of :meth:`~furutalab.plant.rig.Rig.to_dict`'s dict (the inverse).

    Parameters
    ----------
    d : dict
        ``params``, ``hardware`` and ``payload`` (None or absent: none).
    what : str
        How the dict is named in an error.

    Returns
    -------
    Rig
        The rig, every field validated by its class.

    Raises
    ------
    ParameterError
        A missing part, an unknown or missing field, or a value its class refuses (one line).

    Examples
    --------
    >>> rig = Rig.preset("qube-servo-3-identified")
    >>> rig_from_dict(rig.to_dict()) == rig
    True
    """
    if not isinstance(d, dict) or not {"params", "hardware"} <= set(d):
        raise ParameterError(f"{what} must be a table with 'params' and 'hardware' (Rig.to_dict), got "
                             f"{sorted(d) if isinstance(d, dict) else type(d).__name__}")  # fmt: skip
    params = _build(f"{what}.params", PendulumParams, d["params"])
    hw = d["hardware"]
    if not isinstance(hw, dict):
        raise ParameterError(f"{what}.hardware must be a table of RigParams' fields, got {type(hw).__name__}")
    hw = dict(hw)
    for name, cls in _PARTS.items():
        if hw.get(name) is not None:
            hw[name] = _build(f"{what}.hardware.{name}", cls, hw[name])
    if isinstance(hw.get("encoder_counts"), list):
        hw["encoder_counts"] = tuple(hw["encoder_counts"])
    hardware = _build(f"{what}.hardware", RigParams, hw)
    payload = d.get("payload")
    return Rig(params, hardware, None if payload is None else _build(f"{what}.payload", WaterTip, payload))


def is_rig_file(ref: str | Path) -> bool:
    """Whether ``ref`` names a rig file rather than a preset (it is not a preset's name and ends in ``.json``).

    Parameters
    ----------
    ref : str or Path
        A preset's name or a file's path.

    Returns
    -------
    bool
        True for a path.

    Examples
    --------
    >>> is_rig_file("qube-servo-3"), is_rig_file("out/rig.json")
    (False, True)
    """
    return str(ref) not in rig_names() and str(ref).lower().endswith(".json")


@functools.lru_cache(maxsize=32)
def _read(path: str, stamp: tuple[int, int]) -> Rig:
    """The rig of a file, cached while its modification time and size (``stamp``) stay the same."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise ParameterError(f"rig file {path!r} cannot be read: {e}") from None
    except ValueError as e:
        raise ParameterError(f"rig file {path!r} is not JSON: {e}") from None
    if isinstance(data, dict) and "rig" in data:
        return rig_from_dict(data["rig"], f"rig file {path!r}: rig")
    if isinstance(data, dict) and {"base", "values"} <= set(data):
        if data["base"] not in rig_names():
            raise ParameterError(f"rig file {path!r}: base must be a preset of {rig_names()}, got {data['base']!r}")
        if not isinstance(data["values"], dict):
            raise ParameterError(f"rig file {path!r}: values must be a table of identified values")
        return apply_values(Rig.preset(data["base"]), data["values"])
    keys = sorted(data) if isinstance(data, dict) else type(data).__name__
    raise ParameterError(f"rig file {path!r} needs a 'rig' table (Rig.to_dict: identification.json of furutalab "
                         f"identify --out) or 'base' and 'values', got {keys}")  # fmt: skip


def load_rig(ref: str | Path, what: str = "rig") -> Rig:
    """The rig a preset's name or a rig file names.

    Parameters
    ----------
    ref : str or Path
        A preset of :func:`~furutalab.plant.rig.rig_names`, or the path of a rig file (module docstring).
    what : str
        The argument's name in an error (``"--rig"``, ``"plant"``, ...).

    Returns
    -------
    Rig
        The rig.

    Raises
    ------
    ParameterError
        ``ref`` is neither a preset nor a ``.json`` file, or the file is missing, unreadable or not a rig
        (one line naming ``what``, the rule and what was received).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = save_rig(Rig.preset("paper-rig"), pathlib.Path(tempfile.mkdtemp()) / "rig.json")
    >>> load_rig(path) == Rig.preset("paper-rig") == load_rig("paper-rig")
    True
    >>> load_rig("no-such-rig", "--rig")
    Traceback (most recent call last):
    ...
    furutalab.errors.ParameterError: --rig must be a rig preset of ['paper-rig', 'qube-servo-2', 'qube-servo-3', \
'qube-servo-3-identified'] or a rig file (.json), got 'no-such-rig'
    """
    if str(ref) in rig_names():
        return Rig.preset(str(ref))
    if not is_rig_file(ref):
        raise ParameterError(f"{what} must be a rig preset of {rig_names()} or a rig file (.json), got {str(ref)!r}")
    p = Path(ref)
    try:
        st = p.stat()
    except OSError:
        raise ParameterError(f"{what}: the rig file {str(ref)!r} does not exist") from None
    try:
        return _read(str(p.resolve()), (st.st_mtime_ns, st.st_size))
    except ParameterError as e:
        raise ParameterError(f"{what}: {e}") from None


def rig_label(ref: str | Path) -> str:
    """How a rig reference is stored and shown: a preset's name as is, a rig file as its absolute path.

    Parameters
    ----------
    ref : str or Path
        A preset's name or a rig file's path.

    Returns
    -------
    str
        The name, or the resolved path.

    Examples
    --------
    >>> rig_label("paper-rig")
    'paper-rig'
    """
    return str(Path(ref).resolve()) if is_rig_file(ref) else str(ref)


def save_rig(rig: Rig, path: str | Path, **extra: Any) -> Path:
    """Write ``rig`` as a rig file (atomically).

    Parameters
    ----------
    rig : Rig
        The rig.
    path : str or Path
        The file to write (``.json``).
    **extra
        Further JSON-ready entries kept beside the rig (``base``, ``values``, ``provenance``, ...).

    Returns
    -------
    Path
        The file written.
    """
    from furutalab._io import atomic_write_text

    return atomic_write_text(path, json.dumps({**extra, "rig": rig.to_dict()}, indent=2, default=float) + "\n")
