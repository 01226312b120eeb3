"""The names a user picks from: controllers, parameter sets, rigs, experiments, recording kinds, precisions.

A base-layer module that imports nothing, so the command line can list the choices (``furutalab --help``)
without loading numpy's heavier dependants, scipy or numba. Each heavy module builds its registry from these
names (and a test checks that the two agree), so a name is declared once.

Examples
--------
>>> "ofsmc_do" in CONTROLLER_NAMES and "qube-servo-3" in RIG_NAMES
True
"""

from __future__ import annotations

__all__ = [
    "CONTROLLER_NAMES",
    "PARAM_PRESETS",
    "RIG_NAMES",
    "DATA_RIG_NAMES",
    "EXPERIMENT_NAMES",
    "QUARC_KINDS",
    "PRECISIONS",
    "rig_names",
]

#: The built-in controllers (:func:`furutalab.build`; docs/ofsmc.md, docs/dob.md, docs/claims.md).
CONTROLLER_NAMES = ("lq", "lq_do", "lq_fc", "ofsmc", "ofsmc_do", "ofsmc_fc", "ofsmc_do_fc", "lq_siso", "lq_naive")
#: Mechanical parameter sets (:data:`furutalab.plant.params.PRESETS`).
PARAM_PRESETS = ("paper",)
#: Rigs built from published parameters (:data:`furutalab.plant.rig.RIG_PRESETS`).
RIG_NAMES = ("paper-rig", "qube-servo-2", "qube-servo-3")
#: Rigs built from recordings on first use (:mod:`furutalab.plant.identified`).
DATA_RIG_NAMES = ("qube-servo-3-identified",)
#: The paper's experiments (:data:`furutalab.paper.experiments.EXPERIMENTS`).
EXPERIMENT_NAMES = (
    "fig07_initial",
    "fig08_taps",
    "fig09_swingup",
    "fig10_rig_initial",
    "fig11_rig_water_tip",
    "fig12_rig_taps",
    "fig13_rig_swingup",
    "friction",
)
#: The kinds of QUARC recording that identify a QUBE-Servo (:data:`furutalab.ident.quarc.LAYOUTS`).
QUARC_KINDS = ("free-oscillation", "cable-return", "voltage-pulse")
#: Arithmetic of an exported controller (:func:`furutalab.codegen.export_c`).
PRECISIONS = ("float64", "float32")


def rig_names() -> list[str]:
    """Every rig preset's name, sorted.

    Returns
    -------
    list of str
        :data:`RIG_NAMES` and :data:`DATA_RIG_NAMES`.
    """
    return sorted([*RIG_NAMES, *DATA_RIG_NAMES])
