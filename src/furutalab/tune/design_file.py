"""Design files: a tuned controller for a rig, with its objective's breakdown and its provenance (TOML).

The file holds ``[design]`` (rig preset, balance controller, whether it swings up), ``[swingup]`` (every field of
:class:`furutalab.control.swingup.SwingUpDesign`), optionally ``[balance]`` (every field of
:class:`furutalab.control.tuned.BalanceDesign`, a tuned balance law), ``[objective]`` (the tuner's breakdown) and
``[provenance]`` (tool, version, seed, budget). :func:`load_design` is what ``simulate --design`` and other
commands call.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from furutalab._io import atomic_write_text, read_toml
from furutalab.control.swingup import SwingUpDesign, build_swingup, parse_swing
from furutalab.control.tuned import BalanceDesign, parse_balance
from furutalab.errors import ParameterError

__all__ = ["Design", "load_design", "save_design"]


@dataclass(frozen=True)
class Design:
    """A controller design for one rig preset.

    Parameters
    ----------
    rig : str
        The rig: a preset's name or the absolute path of a rig file (:mod:`furutalab.plant.rig_file`).
    controller : str
        The balance law.
    swing : SwingUpDesign, optional
        Its swing-up gains and catch region (None: a balance law alone).
    objective : dict of str to float
        The tuner's breakdown.
    provenance : dict
        How it was made (tool, version, seed, budget, ...).
    balance : BalanceDesign, optional
        The tuned balance law (None: its design rules).
    """

    rig: str
    controller: str
    swing: SwingUpDesign | None = None
    objective: dict[str, float] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    balance: BalanceDesign | None = None

    def rig_model(self) -> Any:
        """The rig named by the design (a preset, or read from its rig file).

        Returns
        -------
        Rig
            ``load_rig(self.rig)`` (:func:`~furutalab.plant.rig_file.load_rig`).
        """
        from furutalab.plant.rig_file import load_rig

        return load_rig(self.rig, "the design's rig")

    def build(self, dt: float = 1e-3, torque_limit: float | None = None) -> Any:
        """The runtime controller for the design's rig, built on its nominal parameters.

        Parameters
        ----------
        dt : float
            Sample time [s].
        torque_limit : float, optional
            A balance-only design: design for this limit [N m] instead of the rig's.

        Returns
        -------
        BuiltinController
            The controller.
        """
        from furutalab.control.controllers import build

        rig = self.rig_model()
        if self.swing is None:
            lim = rig.hardware.torque_limit if torque_limit is None else torque_limit
            opts = {} if self.balance is None else self.balance.options(lim)
            return build(self.controller, rig.params, dt=dt, rig=rig.hardware, torque_limit=torque_limit, **opts)
        return build_swingup(self.controller, rig.params, rig=rig.hardware, swing=self.swing, dt=dt,
                             balance_design=self.balance, shipped=False)  # fmt: skip

    def scenario(self, base: Any) -> Any:
        """A scenario made fit for the design's rig.

        Parameters
        ----------
        base : Scenario
            The scenario to adapt.

        Returns
        -------
        Scenario
            ``base`` with at least the rig's RK4 sub-steps, and no fall status for a swing-up (it starts hanging).
        """
        from furutalab.plant.rig import min_substeps

        sub = max(base.substeps, min_substeps(self.rig_model().hardware, base.dt))
        return base.replace(substeps=sub, fall_angle=None if self.swing is not None else base.fall_angle)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
        return repr(v)
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _table(name: str, d: dict[str, Any]) -> list[str]:
    return [f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in d.items()] + [""]


def save_design(design: Design, path: str | Path) -> Path:
    """Write ``design`` as TOML, atomically.

    Parameters
    ----------
    design : Design
        The design.
    path : str or Path
        The file.

    Returns
    -------
    Path
        The file written.
    """
    head = {"rig": design.rig, "controller": design.controller, "swingup": design.swing is not None}
    lines = ["# furutalab design file (docs/tuning.md)", *_table("design", head)]
    if design.swing is not None:
        lines += _table("swingup", asdict(design.swing))
    if design.balance is not None:
        lines += _table("balance", asdict(design.balance))
    lines += _table("objective", design.objective) + _table("provenance", design.provenance)
    return atomic_write_text(path, "\n".join(lines))


def load_design(path: str | Path) -> Design:
    """Read a design file written by :func:`save_design` (``furutalab tune --out``).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    Design
        The design.

    Raises
    ------
    ParameterError
        One line naming the file, for a missing file, bad TOML or bad content.

    Examples
    --------
    >>> from furutalab.control.tuned import DESIGNS_DIR
    >>> from furutalab.tune.design_file import load_design
    >>> d = load_design(DESIGNS_DIR / "qube-servo-3--lq.toml")
    >>> d.rig, d.controller, d.provenance["tool"]
    ('qube-servo-3', 'lq', 'furutalab tune')
    """
    from furutalab.control.controllers import CONTROLLER_NAMES
    from furutalab.plant.rig import rig_names
    from furutalab.plant.rig_file import is_rig_file

    data = read_toml(path, "design file")
    head = data.get("design")
    if not isinstance(head, dict) or not {"rig", "controller", "swingup"} <= set(head):
        raise ParameterError(f"design file {str(path)!r} needs a [design] table with rig, controller and swingup")
    if not isinstance(head["rig"], str) or not (head["rig"] in rig_names() or is_rig_file(head["rig"])):
        raise ParameterError(f"design file {str(path)!r}: rig must be one of {rig_names()} or a rig file (.json), "
                             f"got {head['rig']!r}")  # fmt: skip
    if head["controller"] not in CONTROLLER_NAMES:
        raise ParameterError(
            f"design file {str(path)!r}: controller must be one of {CONTROLLER_NAMES}, got {head['controller']!r}"
        )
    swing = parse_swing(data.get("swingup"), f"design file {str(path)!r}") if head["swingup"] else None
    balance = parse_balance(data["balance"], f"design file {str(path)!r}") if "balance" in data else None
    return Design(
        str(head["rig"]),
        str(head["controller"]),
        swing,
        dict(data.get("objective", {})),
        dict(data.get("provenance", {})),
        balance,
    )
