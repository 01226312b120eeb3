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

import importlib
from typing import TYPE_CHECKING, Any

from furutalab._version import __version__

# Names are loaded on first use (PEP 562), so that ``import furutalab`` and the command line's ``--help`` do not
# load scipy and numba; ``from furutalab import simulate`` works as usual.
_LAZY = {
    "dob": "furutalab.control.dob",
    "lq": "furutalab.control.lq",
    "ofsmc": "furutalab.control.ofsmc",
    "CONTROLLER_NAMES": "furutalab.catalog",
    "BuiltinController": "furutalab.control.controllers",
    "Controller": "furutalab.control.controllers",
    "build": "furutalab.control.controllers",
    "build_lq": "furutalab.control.controllers",
    "build_ofsmc": "furutalab.control.controllers",
    "Profile": "furutalab.plant.disturbances",
    "Step": "furutalab.plant.disturbances",
    "Tap": "furutalab.plant.disturbances",
    "DesignError": "furutalab.errors",
    "DimensionError": "furutalab.errors",
    "FurutalabError": "furutalab.errors",
    "MissingDependencyError": "furutalab.errors",
    "ParameterError": "furutalab.errors",
    "SimulationError": "furutalab.errors",
    "UsageError": "furutalab.errors",
    "LinearModel": "furutalab.plant.model",
    "energy": "furutalab.plant.model",
    "linearize": "furutalab.plant.model",
    "state_derivative": "furutalab.plant.model",
    "transfer_functions": "furutalab.plant.model",
    "PRESETS": "furutalab.plant.params",
    "PendulumParams": "furutalab.plant.params",
    "RIG_PRESETS": "furutalab.plant.rig",
    "Rig": "furutalab.plant.rig",
    "RigParams": "furutalab.plant.rig",
    "BatchResult": "furutalab.sim.simulate",
    "Scenario": "furutalab.sim.simulate",
    "SimResult": "furutalab.sim.simulate",
    "simulate": "furutalab.sim.simulate",
    "simulate_batch": "furutalab.sim.simulate",
    "plot_results": "furutalab.viz.plots",
}
_SUBMODULES = {"dob", "lq", "ofsmc"}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'furutalab' has no attribute {name!r}")
    mod = importlib.import_module(module)
    value = mod if name in _SUBMODULES else getattr(mod, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


if TYPE_CHECKING:
    from furutalab.catalog import CONTROLLER_NAMES
    from furutalab.control import dob, lq, ofsmc
    from furutalab.control.controllers import BuiltinController, Controller, build, build_lq, build_ofsmc
    from furutalab.errors import (
        DesignError,
        DimensionError,
        FurutalabError,
        MissingDependencyError,
        ParameterError,
        SimulationError,
        UsageError,
    )
    from furutalab.plant.disturbances import Profile, Step, Tap
    from furutalab.plant.model import LinearModel, energy, linearize, state_derivative, transfer_functions
    from furutalab.plant.params import PRESETS, PendulumParams
    from furutalab.plant.rig import RIG_PRESETS, Rig, RigParams
    from furutalab.sim.simulate import BatchResult, Scenario, SimResult, simulate, simulate_batch
    from furutalab.viz.plots import plot_results
