"""Rig presets identified from recordings: the values and their provenance live in a JSON file shipped with
the package, written by ``furutalab identify --quarc ...`` (docs/identification.md, "Real recordings")."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

from furutalab.errors import ParameterError
from furutalab.plant.friction import ArmFriction
from furutalab.plant.rig import RIG_PRESETS, Rig
from furutalab.plant.rig_effects import Cable, EndStops, PendulumFriction

__all__ = ["apply_values", "identified_preset", "provenance", "IDENTIFIED"]

#: identified preset -> (its datasheet preset, the JSON file under furutalab/data)
IDENTIFIED = {"qube-servo-3-identified": ("qube-servo-3", "qube_servo_3/identified.json")}


def apply_values(rig: Rig, values: dict[str, float]) -> Rig:
    """``rig`` with identified values put in: ``J_pen``, ``b_p``, ``J_arm``, ``c`` (PendulumParams),
    ``T_pen`` (pendulum dry friction), ``k_cable`` and ``theta_rest`` (cable), ``T_arm`` and ``v_arm`` (arm
    friction ``T tanh(v / v_arm)``, or its slope ``c_arm = T_arm / v_arm`` and ``v_arm``), ``stop_angle``,
    ``k_stop``, ``restitution`` (end stops), ``R_m`` and ``k_m`` (motor); other names are ignored."""
    p, hw = rig.params, rig.hardware
    pk = {k: values[k] for k in ("J_pen", "b_p", "J_arm", "c") if k in values}
    p = p.replace(**pk)
    ch: dict[str, Any] = {}
    if "T_pen" in values:
        ch["pendulum_friction"] = PendulumFriction(values["T_pen"]) if values["T_pen"] > 0 else None
    if "k_cable" in values:
        ch["cable"] = Cable(values["k_cable"], values.get("theta_rest", 0.0))
    if "c_arm" in values and "T_arm" not in values:  # the friction's low-speed slope: T_arm = c_arm v_arm
        values = {**values, "T_arm": values["c_arm"] * values.get("v_arm", 0.01)}
    if "T_arm" in values:
        v_arm = values.get("v_arm", 0.01)
        ch["friction"] = ArmFriction("tanh", T_c=values["T_arm"], v_eps=v_arm) if values["T_arm"] > 0 else None
    if "k_stop" in values:
        old = hw.stops or EndStops()
        angle = values.get("stop_angle", old.angle)
        ch["stops"] = EndStops(angle, values["k_stop"], values.get("restitution", old.restitution))
    if "R_m" in values:
        ch["R_a"] = values["R_m"]
    if "k_m" in values:
        ch["K_t"] = ch["K_b"] = values["k_m"]
    return Rig(p, hw.replace(**ch), rig.payload)


def _data(name: str) -> dict[str, Any]:
    if name not in IDENTIFIED:
        raise ParameterError(f"identified preset must be one of {sorted(IDENTIFIED)}, got {name!r}")
    path = Path(__file__).parent.parent / "data" / IDENTIFIED[name][1]
    return dict(json.loads(path.read_text(encoding="utf-8")))


@functools.cache
def identified_preset(name: str) -> Rig:
    """The identified rig ``name``: its datasheet preset with the identified values put in.

    Examples
    --------
    >>> rig = identified_preset("qube-servo-3-identified")
    >>> rig.hardware.cable is not None and rig.hardware.stops is not None
    True
    """
    return apply_values(RIG_PRESETS[IDENTIFIED[name][0]], _data(name)["values"])


def provenance(name: str) -> dict[str, str]:
    """Where each field of an identified preset came from (file and experiment, datasheet, or assumed).

    Examples
    --------
    >>> provenance("qube-servo-3-identified")["m"]
    'datasheet'
    """
    return dict(_data(name)["provenance"])
