"""Compile every kernel of the engine into the on-disk cache ahead of use (``furutalab warmup``).

numba compiles a kernel on its first call and keeps the machine code in furutalab's cache (docs/simulation.md,
"Compilation"); a fresh install therefore pays seconds to tens of seconds on the first :func:`simulate` or
:func:`simulate_batch` of each kind. :func:`warmup` makes those first calls on tiny problems, one per loop the
engine has: the nominal plant with the LQ program, with the generic controller program (OFSMC/DOB blocks,
swing-up), with a Python controller; a rig with a current and a voltage actuator, real-rig effects and a
water-filled tip; and the batch loops of each. With a warm cache it only loads the code (seconds).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["warmup", "warmup_cases"]


def _nominal(name: str) -> Callable[[], Any]:
    def run() -> Any:
        from furutalab.control.controllers import build
        from furutalab.plant.params import PendulumParams
        from furutalab.sim.simulate import Scenario, simulate

        p = PendulumParams.preset("paper")
        return simulate(p, build(name, p), Scenario(x0=(0, 0.1, 0, 0), t_final=0.01))

    return run


def _python_controller() -> Any:
    from furutalab.plant.params import PendulumParams
    from furutalab.sim.simulate import Scenario, simulate

    class Zero:
        def reset(self) -> None:
            pass

        def step(self, t: float, y: Any) -> float:
            return 0.0

    return simulate(PendulumParams.preset("paper"), Zero(), Scenario(x0=(0, 0.1, 0, 0), t_final=0.01))


def _swingup(rig_name: str | None) -> Callable[[], Any]:
    def run() -> Any:
        import math

        from furutalab.control.swingup import build_swingup
        from furutalab.plant.params import PendulumParams
        from furutalab.plant.rig import Rig
        from furutalab.sim.simulate import Scenario, simulate

        sc = Scenario(x0=(0, math.pi - 0.05, 0, 0), t_final=0.01, substeps=10)
        if rig_name is None:
            p = PendulumParams.preset("paper")
            return simulate(p, build_swingup("lq", p), sc)
        rig = Rig.preset(rig_name)
        return simulate(rig, build_swingup("lq", rig.params, rig=rig.hardware), sc)

    return run


def _rig(rig_name: str, name: str, batch: bool) -> Callable[[], Any]:
    def run() -> Any:
        from furutalab.control.controllers import build
        from furutalab.plant.rig import Rig
        from furutalab.sim.simulate import Scenario, simulate, simulate_batch

        rig = Rig.preset(rig_name)
        ctrl = build(name, rig.params, rig=rig)
        sc = Scenario(x0=(0, 0.1, 0, 0), t_final=0.01, substeps=10)
        return simulate_batch([rig, rig], ctrl, sc) if batch else simulate(rig, ctrl, sc)

    return run


def _water_tip() -> Any:
    from furutalab.control.controllers import build
    from furutalab.plant.rig import Rig, WaterTip
    from furutalab.sim.simulate import Scenario, simulate

    rig = Rig.preset("paper-rig")
    rig = Rig(rig.params, rig.hardware, payload=WaterTip())
    return simulate(rig, build("ofsmc_do", rig.params, rig=rig), Scenario(x0=(0, 0.1, 0, 0), t_final=0.01, substeps=10))


def _batch_nominal(name: str) -> Callable[[], Any]:
    def run() -> Any:
        from furutalab.control.controllers import build
        from furutalab.plant.params import PendulumParams
        from furutalab.sim.simulate import Scenario, simulate_batch

        p = PendulumParams.preset("paper")
        return simulate_batch([p, p.perturb(1, 0.1)], build(name, p), Scenario(x0=(0, 0.1, 0, 0), t_final=0.01))

    return run


def warmup_cases() -> dict[str, Callable[[], Any]]:
    """The first calls :func:`warmup` makes, by name (each a function of no argument).

    Returns
    -------
    dict
        Name -> callable; every loop of the engine is reached by one of them.
    """
    return {
        "simulate: nominal, LQ": _nominal("lq"),
        "simulate: nominal, OFSMC/DO": _nominal("ofsmc_do"),
        "simulate: nominal, Python controller": _python_controller,
        "simulate: nominal, swing-up": _swingup(None),
        "simulate: paper rig, LQ": _rig("paper-rig", "lq", batch=False),
        "simulate: paper rig, OFSMC/DO": _rig("paper-rig", "ofsmc_do", batch=False),
        "simulate: paper rig, water tip": _water_tip,
        "simulate: QUBE-Servo 3 identified (voltage, cable, stops)": _rig(
            "qube-servo-3-identified", "ofsmc_do", batch=False
        ),
        "simulate: QUBE-Servo 2, swing-up": _swingup("qube-servo-2"),
        "batch: nominal, LQ": _batch_nominal("lq"),
        "batch: nominal, OFSMC/DO": _batch_nominal("ofsmc_do"),
        "batch: paper rig, LQ": _rig("paper-rig", "lq", batch=True),
        "batch: paper rig, OFSMC/DO": _rig("paper-rig", "ofsmc_do", batch=True),
        "batch: QUBE-Servo 3 identified, OFSMC/DO": _rig("qube-servo-3-identified", "ofsmc_do", batch=True),
    }


def warmup(only: str | None = None) -> Iterator[tuple[str, float]]:
    """Make the engine's first calls, one case at a time; yields ``(case, seconds)`` as each finishes.

    Parameters
    ----------
    only : str, optional
        Run only the cases whose name contains this text.

    Yields
    ------
    (str, float)
        The case's name and its wall time [s] (compilation, or loading from the cache).

    Examples
    --------
    >>> [name for name, _ in warmup(only="nominal, LQ")]
    ['simulate: nominal, LQ', 'batch: nominal, LQ']
    """
    for name, case in warmup_cases().items():
        if only is not None and only not in name:
            continue
        t0 = time.perf_counter()
        case()
        yield name, time.perf_counter() - t0
