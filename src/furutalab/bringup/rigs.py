"""The identified rig under a preset name, for the commands that take rigs by name (docs/bringup.md).

The tuner (:func:`furutalab.tune.search.tune`), the campaigns (:mod:`furutalab.campaign`) and the design files
(:mod:`furutalab.tune.design_file`) name their rig by preset. :func:`registered` makes an identified rig a preset
for the duration of a block (added to :data:`furutalab.plant.rig.RIG_PRESETS` and to the catalogue's names), and
removes it after, so nothing outside the block sees it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from furutalab.errors import ParameterError

__all__ = ["registered", "identified_rig"]


def identified_rig(base: str, values: dict[str, float]) -> Any:
    """The datasheet preset ``base`` with the identified ``values`` put in (:func:`~furutalab.plant.rig.apply_values`).

    Parameters
    ----------
    base : str
        A rig preset's name.
    values : dict
        Identified values by preset field name (:data:`furutalab.ident.qube.FIELDS`).

    Returns
    -------
    Rig
        The identified rig.

    Examples
    --------
    >>> identified_rig("qube-servo-3", {"J_pen": 4e-5}).params.J_pen
    4e-05
    """
    from furutalab.plant.rig import Rig, apply_values

    return apply_values(Rig.preset(base), values)


@contextlib.contextmanager
def registered(name: str, rig: Any) -> Iterator[str]:
    """Within the block, ``Rig.preset(name)`` is ``rig`` and ``name`` is one of the rig names.

    Parameters
    ----------
    name : str
        A name no preset has.
    rig : Rig
        The rig it names.

    Yields
    ------
    str
        ``name``.

    Examples
    --------
    >>> from furutalab.plant.rig import Rig, rig_names
    >>> with registered("my-rig", Rig.preset("qube-servo-3")) as name:
    ...     name in rig_names() and Rig.preset(name) == Rig.preset("qube-servo-3")
    True
    >>> "my-rig" in rig_names()
    False
    """
    from furutalab import catalog
    from furutalab.plant import rig as rigs

    if name in catalog.rig_names():
        raise ParameterError(f"rig name {name!r} is taken by a preset; choose another")
    names: tuple[str, ...] = catalog.RIG_NAMES
    catalog.RIG_NAMES = (*names, name)  # type: ignore[assignment]
    rigs.RIG_PRESETS[name] = rig
    try:
        yield name
    finally:
        rigs.RIG_PRESETS.pop(name, None)
        catalog.RIG_NAMES = names  # type: ignore[assignment]
