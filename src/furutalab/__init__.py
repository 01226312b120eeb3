"""furutalab: robust control of rotary (Furuta) inverted pendulums.

Implements Choi & Kim (2003), "Robust Control for Rotational Inverted Pendulums Using Output
Feedback Sliding Mode Controller and Disturbance Observer": the model of Eq. (1), the full-state LQ
baseline, a fast sampled-data simulator and the tools around them.
"""

from __future__ import annotations

__version__ = "0.1.0"

from . import lq  # noqa: E402
from .controllers import BuiltinController, Controller, build_lq  # noqa: E402
from .disturbances import Profile, Step, Tap  # noqa: E402
from .errors import (  # noqa: E402
    DesignError,
    DimensionError,
    FurutalabError,
    MissingDependencyError,
    ParameterError,
    SimulationError,
)
from .model import LinearModel, energy, linearize, state_derivative, transfer_functions  # noqa: E402
from .params import PRESETS, PendulumParams  # noqa: E402
from .simulate import BatchResult, Scenario, SimResult, simulate, simulate_batch  # noqa: E402

__all__ = [
    "__version__",
    "lq",
    "BuiltinController",
    "Controller",
    "build_lq",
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
    "BatchResult",
    "Scenario",
    "SimResult",
    "simulate",
    "simulate_batch",
]
