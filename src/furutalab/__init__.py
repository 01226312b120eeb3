"""furutalab: robust control of rotary (Furuta) inverted pendulums.

Implements Choi & Kim (2003), "Robust Control for Rotational Inverted Pendulums Using Output
Feedback Sliding Mode Controller and Disturbance Observer": the model of Eq. (1), the full-state LQ
baseline, a fast sampled-data simulator and the tools around them.
"""

from __future__ import annotations

__version__ = "0.1.0"


def _configure_numba_cache() -> None:
    """Key numba's on-disk cache by a hash of this package's sources.

    numba's ``cache=True`` does not notice when a compiled function calls a function of *another*
    module that has changed, so a stale cache could silently run old code after an update. A cache
    directory per source hash makes every change compile afresh. ``NUMBA_CACHE_DIR`` set by the user
    wins.
    """
    import hashlib
    import os
    from pathlib import Path

    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba

    h = hashlib.sha1(numba.__version__.encode())
    for f in sorted(Path(__file__).parent.glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "furutalab"
    numba.config.CACHE_DIR = str(base / f"numba-{h.hexdigest()[:16]}")  # type: ignore[attr-defined]


_configure_numba_cache()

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
