"""``tune``: differential evolution (scipy) over the swing-up gains and the catch region of one rig, and over
the balance law's parameters (:mod:`furutalab.tune.balance`) (docs/tuning.md).

The search space is in units that carry over between rigs: the energy law's acceleration as a fraction of what
the actuator can always give (:func:`furutalab.control.swingup.guaranteed_accel`), its gain relative to the
default, the arm PD, the catch level, the target energy in units of ``2 m g l`` and the barrier's rate gain.
The untuned design is one member of the first population, so the result is never worse than it.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from furutalab._validate import integer
from furutalab._version import __version__
from furutalab.control.swingup import SwingUpDesign, actuator_limit, design, guaranteed_accel
from furutalab.control.tuned import BalanceDesign
from furutalab.errors import ParameterError
from furutalab.plant.rig import Rig
from furutalab.plant.rig_file import load_rig, rig_label
from furutalab.tune.design_file import Design
from furutalab.tune.objective import Task, evaluate

__all__ = ["tune", "SPACE", "WHAT", "decode", "encode"]

#: (name, lower, upper) of each search coordinate [chosen]
SPACE = (
    ("accel_fraction", 0.1, 1.6),
    ("log10_gain_factor", 0.0, 1.5),
    ("k_theta", 0.0, 20.0),
    ("k_theta_dot", 0.0, 8.0),
    ("log2_catch_level", 1.0, 6.0),
    ("energy_target", -0.05, 0.3),
    ("k_v", 5.0, 60.0),
    ("log2_fall_ratio", 1.0, 4.0),
)


def _base(rig: Rig) -> tuple[SwingUpDesign, float]:
    lim, _ = actuator_limit(rig.hardware, rig.hardware.torque_limit)
    return design(rig.params, rig=rig), guaranteed_accel(rig.params, lim)


def decode(rig: Rig, x: np.ndarray) -> SwingUpDesign:
    """The swing-up design at search point ``x``.

    Parameters
    ----------
    rig : Rig
        The rig (its default design and actuator).
    x : ndarray
        A point in the coordinates of :data:`SPACE`.

    Returns
    -------
    SwingUpDesign
        The design.
    """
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
        fall_level=float(2.0 ** x[7]) * cl,
        E_ref=float(x[5] * 2 * p.m * p.g * p.l),
        k_v=float(x[6]),
    )


def encode(rig: Rig, sw: SwingUpDesign) -> np.ndarray:
    """The search point of ``sw``, the inverse of :func:`decode`.

    Parameters
    ----------
    rig : Rig
        The rig.
    sw : SwingUpDesign
        The design.

    Returns
    -------
    ndarray
        Its coordinates, clipped into :data:`SPACE`.
    """
    base, a_g = _base(rig)
    p = rig.params
    x = [sw.a_max / a_g, np.log10(sw.k_E / base.k_E), sw.k_theta, sw.k_theta_dot, np.log2(sw.catch_level),
         sw.E_ref / (2 * p.m * p.g * p.l), sw.k_v, np.log2(sw.fall_level / sw.catch_level)]  # fmt: skip
    lo = np.array([s[1] for s in SPACE])
    hi = np.array([s[2] for s in SPACE])
    return np.clip(np.array(x, dtype=np.float64), lo, hi)


#: what ``tune`` may tune
WHAT = ("swingup", "balance", "both")


def _search(f: Any, space: Any, x0: np.ndarray, seed: int, gens: int, pop: int, desc: str, progress: bool) -> Any:
    """Differential evolution of ``f`` over ``space`` from ``x0`` (one member of the first population)."""
    from scipy.optimize import differential_evolution
    from tqdm import tqdm

    lo, hi = np.array([b[1] for b in space]), np.array([b[2] for b in space])
    x0 = np.clip(x0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))  # scipy's rescaling must not round it out
    bar = tqdm(total=(gens + 1) * pop * len(space), desc=desc, disable=not progress)

    def g(x: np.ndarray) -> float:
        bar.update(1)
        return float(f(x))

    try:
        return differential_evolution(g, [(lo, hi) for _, lo, hi in space], seed=seed, maxiter=gens, popsize=pop,
                                      polish=False, tol=0.0, x0=x0, init="latinhypercube")  # fmt: skip
    finally:
        bar.close()


def tune(
    rig_name: str | Path,
    controller: str,
    *,
    what: str = "swingup",
    base: Design | None = None,
    seed: int = 0,
    generations: int = 10,
    popsize: int = 4,
    task: Task | None = None,
    progress: bool = True,
) -> Design:
    """Tune ``controller`` on the rig ``rig_name`` (a preset or a rig file) by differential evolution.

    Reproducible for a seed (the optimiser's and the task's draws both come from it).

    Parameters
    ----------
    rig_name : str or Path
        The rig: a preset's name or a rig file (:func:`~furutalab.plant.rig_file.load_rig`; the design names a
        file by its absolute path).
    controller : str
        The balance law.
    what : {"swingup", "balance", "both"}
        Tune the swing-up and catch, the balance law (:mod:`furutalab.tune.balance`), or both (the balance law
        first, then the swing-up behind it).
    base : Design, optional
        A design for the same rig and controller: it supplies what is not tuned (its swing-up when only the
        balance law is tuned, its balance law when only the swing-up is) and the starting point.
    seed : int
        Seed of the optimiser and of the task's draws.
    generations : int
        scipy's ``maxiter``.
    popsize : int
        scipy's ``popsize``: ``(generations + 1) * popsize * dimensions`` evaluations per search, each a batch
        of ``task.runs`` runs.
    task : Task, optional
        The runs of an evaluation (default :class:`~furutalab.tune.objective.Task`), with the controller's sample
        time ``task.dt`` (1 ms by default; the design is for that rate).
    progress : bool
        Show a progress bar.

    Returns
    -------
    Design
        The design, with its objective's breakdown (tuned and untuned; the balance law's prefixed
        ``balance_``) and its provenance.

    Raises
    ------
    ParameterError
        An unknown controller or ``what``, a ``base`` for another rig or controller, or a bad budget.
    """
    from furutalab.control.controllers import CONTROLLER_NAMES
    from furutalab.tune.balance import balance_space, balance_task, decode_balance, encode_balance, evaluate_balance

    if controller not in CONTROLLER_NAMES:
        raise ParameterError(f"controller must be one of {CONTROLLER_NAMES}, got {controller!r}")
    if what not in WHAT:
        raise ParameterError(f"what must be one of {WHAT}, got {what!r}")
    rig = load_rig(rig_name, "rig")
    rig_name = rig_label(rig_name)
    if base is not None and (base.rig, base.controller) != (rig_name, controller):
        raise ParameterError(
            f"base must be a design for rig {rig_name!r} and controller {controller!r}, "
            f"got one for {base.rig!r} and {base.controller!r}"
        )
    s = integer("seed", seed, minimum=0)
    gens = integer("generations", generations, minimum=1)
    pop = integer("popsize", popsize, minimum=2)
    tk = Task(seed=s) if task is None else replace(task, seed=s)
    plants = tk.plants(rig)
    swing_rule, _ = _base(rig)
    swing0 = base.swing if base is not None and base.swing is not None else swing_rule
    bal = base.balance if base is not None else None
    objective: dict[str, Any] = {}
    evals = 0
    if what in ("balance", "both"):
        btk = balance_task(tk)
        bplants = btk.plants(rig)
        start = bal if bal is not None else BalanceDesign()
        space = balance_space(controller)

        def fb(x: np.ndarray) -> float:
            return evaluate_balance(rig, controller, decode_balance(controller, x), btk, bplants)["total"]

        res = _search(fb, space, encode_balance(controller, start), s, gens, pop, f"tune {controller}'s balance "
                      f"on {rig_name}", progress)  # fmt: skip
        evals += int(res.nfev)
        bal = decode_balance(controller, res.x)
        untuned_b = evaluate_balance(rig, controller, BalanceDesign(), btk, bplants)
        tuned_b = evaluate_balance(rig, controller, bal, btk, bplants)
        objective.update({f"balance_{k}": v for k, v in tuned_b.items()})
        objective.update({f"balance_untuned_{k}": v for k, v in untuned_b.items()})
    best = swing0 if base is not None and base.swing is not None else None
    if what in ("swingup", "both"):

        def f(x: np.ndarray) -> float:
            return evaluate(rig, controller, decode(rig, x), tk, plants, bal)["total"]

        res = _search(f, SPACE, encode(rig, swing0), s, gens, pop, f"tune {controller} on {rig_name}", progress)
        evals += int(res.nfev)
        best = decode(rig, res.x)
    if best is not None:
        untuned = evaluate(rig, controller, swing_rule, tk, plants)
        objective.update(evaluate(rig, controller, best, tk, plants, bal))
        objective.update({f"untuned_{k}": v for k, v in untuned.items()})
    provenance = {
        "tool": "furutalab tune",
        "version": __version__,
        "rig": rig_name,
        "controller": controller,
        "tuned": what,
        "seed": s,
        "optimiser": "scipy.optimize.differential_evolution",
        "generations": gens,
        "popsize": pop,
        "evaluations": evals,
        "runs_per_evaluation": tk.runs,
        "t_final_s": tk.t_final,
        "phi0_rad": tk.phi0,
        **({"extra_starts_rad": ", ".join(repr(v) for v in tk.extra_starts)} if tk.extra_starts else {}),
        "parameter_spread": tk.spread,
        "dt_s": tk.dt,
    }
    if what != "balance":
        provenance["search_space"] = "; ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in SPACE)
    if what != "swingup":
        provenance["balance_phi0_rad"] = balance_task(tk).phi0
        provenance["balance_search_space"] = "; ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in
                                                       balance_space(controller))  # fmt: skip
    if base is not None:  # how the part kept from the base was made
        provenance.update({f"base_{k}": v for k, v in base.provenance.items()})
        if what == "swingup":
            objective.update({k: v for k, v in base.objective.items() if k.startswith("balance_")})
    return Design(rig_name, controller, best, objective, provenance, bal)
