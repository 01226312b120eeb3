"""``tune``: differential evolution (scipy) over the swing-up gains and the catch region of one rig (docs/tuning.md).

The search space is in units that carry over between rigs: the energy law's acceleration as a fraction of what
the actuator can always give (:func:`furutalab.control.swingup.guaranteed_accel`), its gain relative to the
default, the arm PD, the catch level, the target energy in units of ``2 m g l`` and the barrier's rate gain.
The untuned design is one member of the first population, so the result is never worse than it.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from furutalab._validate import integer
from furutalab._version import __version__
from furutalab.control.swingup import SwingUpDesign, actuator_limit, design, guaranteed_accel
from furutalab.errors import ParameterError
from furutalab.plant.rig import Rig
from furutalab.tune.design_file import Design
from furutalab.tune.objective import Task, evaluate

__all__ = ["tune", "SPACE", "decode", "encode"]

#: (name, lower, upper) of each search coordinate [chosen]
SPACE = (
    ("accel_fraction", 0.1, 1.6),
    ("log10_gain_factor", 0.0, 1.5),
    ("k_theta", 0.0, 20.0),
    ("k_theta_dot", 0.0, 8.0),
    ("log2_catch_level", 1.0, 6.0),
    ("energy_target", -0.05, 0.3),
    ("k_v", 5.0, 60.0),
)


def _base(rig: Rig) -> tuple[SwingUpDesign, float]:
    lim, _ = actuator_limit(rig.hardware, rig.hardware.torque_limit)
    return design(rig.params, rig=rig), guaranteed_accel(rig.params, lim)


def decode(rig: Rig, x: np.ndarray) -> SwingUpDesign:
    """The swing-up design at search point ``x`` (coordinates of :data:`SPACE`)."""
    base, a_g = _base(rig)
    p = rig.params
    cl = float(2.0 ** x[4])
    return replace(
        base,
        a_max=float(x[0] * a_g),
        k_E=float(base.k_E * 10.0 ** x[1]),
        k_theta=float(x[2]),
        k_theta_dot=float(x[3]),
        catch_level=cl,
        fall_level=4.0 * cl,
        E_ref=float(x[5] * 2 * p.m * p.g * p.l),
        k_v=float(x[6]),
    )


def encode(rig: Rig, sw: SwingUpDesign) -> np.ndarray:
    """The search point of ``sw`` (clipped into :data:`SPACE`)."""
    base, a_g = _base(rig)
    p = rig.params
    x = [sw.a_max / a_g, np.log10(sw.k_E / base.k_E), sw.k_theta, sw.k_theta_dot, np.log2(sw.catch_level),
         sw.E_ref / (2 * p.m * p.g * p.l), sw.k_v]  # fmt: skip
    lo = np.array([s[1] for s in SPACE])
    hi = np.array([s[2] for s in SPACE])
    return np.clip(np.array(x, dtype=np.float64), lo, hi)


def tune(
    rig_name: str,
    controller: str,
    *,
    seed: int = 0,
    generations: int = 10,
    popsize: int = 4,
    task: Task | None = None,
    progress: bool = True,
) -> Design:
    """Tune the swing-up of ``controller`` on the rig preset ``rig_name``; returns the design with its
    objective's breakdown (tuned and untuned) and provenance.

    ``generations`` and ``popsize`` are scipy's ``maxiter`` and ``popsize``: ``(generations + 1) * popsize *
    len(SPACE)`` evaluations, each a batch of ``task.runs`` runs. Reproducible for a seed (the optimiser's and
    the task's draws both come from it).
    """
    from scipy.optimize import differential_evolution
    from tqdm import tqdm

    from furutalab.control.controllers import CONTROLLER_NAMES

    if controller not in CONTROLLER_NAMES:
        raise ParameterError(f"controller must be one of {CONTROLLER_NAMES}, got {controller!r}")
    s = integer("seed", seed, minimum=0)
    gens = integer("generations", generations, minimum=1)
    pop = integer("popsize", popsize, minimum=2)
    rig = Rig.preset(rig_name)
    tk = Task(seed=s) if task is None else replace(task, seed=s)
    plants = tk.plants(rig)
    base, _ = _base(rig)
    untuned = evaluate(rig, controller, base, tk, plants)
    bar = tqdm(total=(gens + 1) * pop * len(SPACE), desc=f"tune {controller} on {rig_name}", disable=not progress)

    def f(x: np.ndarray) -> float:
        bar.update(1)
        return evaluate(rig, controller, decode(rig, x), tk, plants)["total"]

    bounds = [(lo, hi) for _, lo, hi in SPACE]
    try:
        res = differential_evolution(f, bounds, seed=s, maxiter=gens, popsize=pop, polish=False, tol=0.0,
                                     x0=encode(rig, base), init="latinhypercube")  # fmt: skip
    finally:
        bar.close()
    best = decode(rig, res.x)
    tuned = evaluate(rig, controller, best, tk, plants)
    objective: dict[str, Any] = {**tuned, **{f"untuned_{k}": v for k, v in untuned.items()}}
    provenance = {
        "tool": "furutalab tune",
        "version": __version__,
        "rig": rig_name,
        "controller": controller,
        "seed": s,
        "optimiser": "scipy.optimize.differential_evolution",
        "generations": gens,
        "popsize": pop,
        "evaluations": int(res.nfev),
        "runs_per_evaluation": tk.runs,
        "t_final_s": tk.t_final,
        "phi0_rad": tk.phi0,
        "parameter_spread": tk.spread,
        "search_space": "; ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in SPACE),
    }
    return Design(rig_name, controller, best, objective, provenance)
