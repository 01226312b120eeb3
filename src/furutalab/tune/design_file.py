"""Design files: a tuned controller for a rig, with its objective's breakdown and its provenance (TOML).

The file holds ``[design]`` (rig preset, balance controller, whether it swings up), ``[swingup]`` (every field of
:class:`furutalab.control.swingup.SwingUpDesign`), ``[objective]`` (the tuner's breakdown) and ``[provenance]``
(tool, version, seed, budget). :func:`load_design` is what ``simulate --design`` and other commands call.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from furutalab._io import atomic_write_text, read_toml
from furutalab.control.swingup import SwingUpDesign, build_swingup
from furutalab.errors import ParameterError

__all__ = ["Design", "load_design", "save_design"]


@dataclass(frozen=True)
class Design:
    """A controller design for one rig preset: the balance law's name and, with ``swing``, its swing-up gains."""

    rig: str
    controller: str
    swing: SwingUpDesign | None = None
    objective: dict[str, float] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)

    def rig_model(self) -> Any:
        """The :class:`~furutalab.plant.rig.Rig` preset named by the design."""
        from furutalab.plant.rig import Rig

        return Rig.preset(self.rig)

    def build(self, dt: float = 1e-3) -> Any:
        """The runtime controller for the design's rig (built on its nominal parameters)."""
        from furutalab.control.controllers import build

        rig = self.rig_model()
        if self.swing is None:
            return build(self.controller, rig.params, dt=dt, rig=rig.hardware)
        return build_swingup(self.controller, rig.params, rig=rig.hardware, swing=self.swing, dt=dt)

    def scenario(self, base: Any) -> Any:
        """``base`` (a :class:`~furutalab.sim.simulate.Scenario`) made fit for the design's rig: at least the
        rig's RK4 sub-steps, and no fall status for a swing-up (it starts hanging)."""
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
    """Write ``design`` as TOML, atomically."""
    head = {"rig": design.rig, "controller": design.controller, "swingup": design.swing is not None}
    lines = ["# furutalab design file (docs/tuning.md)", *_table("design", head)]
    if design.swing is not None:
        lines += _table("swingup", asdict(design.swing))
    lines += _table("objective", design.objective) + _table("provenance", design.provenance)
    return atomic_write_text(path, "\n".join(lines))


def load_design(path: str | Path) -> Design:
    """Read a design file written by :func:`save_design` (``furutalab tune --out``); bad content raises a
    one-line :class:`~furutalab.errors.ParameterError` naming the file."""
    from furutalab.control.controllers import CONTROLLER_NAMES
    from furutalab.plant.rig import rig_names

    data = read_toml(path, "design file")
    head = data.get("design")
    if not isinstance(head, dict) or not {"rig", "controller", "swingup"} <= set(head):
        raise ParameterError(f"design file {str(path)!r} needs a [design] table with rig, controller and swingup")
    if head["rig"] not in rig_names():
        raise ParameterError(f"design file {str(path)!r}: rig must be one of {rig_names()}, got {head['rig']!r}")
    if head["controller"] not in CONTROLLER_NAMES:
        raise ParameterError(
            f"design file {str(path)!r}: controller must be one of {CONTROLLER_NAMES}, got {head['controller']!r}"
        )
    swing = None
    if head["swingup"]:
        sw = data.get("swingup")
        names = {f.name for f in fields(SwingUpDesign)}
        if not isinstance(sw, dict) or set(sw) - names:
            raise ParameterError(
                f"design file {str(path)!r}: [swingup] must hold fields of SwingUpDesign {sorted(names)}, "
                f"got {sorted(sw) if isinstance(sw, dict) else sw!r}"
            )
        swing = SwingUpDesign(**{k: float(v) for k, v in sw.items()})
    return Design(
        str(head["rig"]),
        str(head["controller"]),
        swing,
        dict(data.get("objective", {})),
        dict(data.get("provenance", {})),
    )
