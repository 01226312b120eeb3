"""furutalab: robust control of rotary (Furuta) inverted pendulums.

Implements Choi & Kim (2003), "Robust Control for Rotational Inverted Pendulums Using Output
Feedback Sliding Mode Controller and Disturbance Observer": the model of Eq. (1), the LQ and
output-feedback sliding-mode controllers, the disturbance observer, a simulated rig, identification
and the paper's experiments.

Layers, each importing only the ones above it:

* :mod:`furutalab.plant`: parameters (Table 1), the Eq. (1) model, friction, disturbances, the rig;
* :mod:`furutalab.control`: LQ, OFSMC, DOB, swing-up designs and the compiled controller blocks;
* :mod:`furutalab.sim`: the compiled engine, :func:`simulate`, :func:`simulate_batch`, metrics;
* :mod:`furutalab.ident`: signal-compression identification and recordings;
* :mod:`furutalab.paper`: the paper's experiments, claims and report; :mod:`furutalab.viz`: figures.
"""

from __future__ import annotations

from furutalab._version import __version__
from furutalab.control import dob, lq, ofsmc
from furutalab.control.controllers import (
    CONTROLLER_NAMES,
    BuiltinController,
    Controller,
    build,
    build_lq,
    build_ofsmc,
)
from furutalab.errors import (
    DesignError,
    DimensionError,
    FurutalabError,
    MissingDependencyError,
    ParameterError,
    SimulationError,
)
from furutalab.plant.disturbances import Profile, Step, Tap
from furutalab.plant.model import LinearModel, energy, linearize, state_derivative, transfer_functions
from furutalab.plant.params import PRESETS, PendulumParams
from furutalab.plant.rig import RIG_PRESETS, Rig, RigParams
from furutalab.sim.simulate import BatchResult, Scenario, SimResult, simulate, simulate_batch

__all__ = [
    "__version__",
    "dob",
    "lq",
    "ofsmc",
    "CONTROLLER_NAMES",
    "BuiltinController",
    "Controller",
    "build",
    "build_lq",
    "build_ofsmc",
    "Profile",
    "Step",
    "Tap",
    "DesignError",
    "DimensionError",
    "FurutalabError",
    "MissingDependencyError",
    "ParameterError",
    "SimulationError",
    "LinearModel",
    "energy",
    "linearize",
    "state_derivative",
    "transfer_functions",
    "PRESETS",
    "PendulumParams",
    "RIG_PRESETS",
    "Rig",
    "RigParams",
    "BatchResult",
    "Scenario",
    "SimResult",
    "simulate",
    "simulate_batch",
]
