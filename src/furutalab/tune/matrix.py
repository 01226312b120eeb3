"""Every controller on every rig: the success matrix of balance and swing-up (docs/tuning.md, "Every rig").

Rigs x controllers x tasks {balance from phi0 = 0.2 rad; swing-up from exact rest; swing-up from pi - 0.05}. A
cell runs ``runs`` closed loops through the batch engine on the rig, each with its own +-10 % random error on
every mechanical parameter (the controller designed on the nominal ones) and its own noise stream. A run succeeds
when its last second stays within 0.1 rad of upright and the arm never leaves the rig's range (its end stops
where modelled, else the QUBE's +-135 deg). ``benchmarks/bench_every_rig.py`` prints it; the paper report
(``furutalab reproduce``) computes it with a small budget.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from furutalab.control.controllers import build
from furutalab.control.swingup import DEFAULT_ARM_RANGE, SwingUpDesign, arm_range, build_swingup
from furutalab.control.tuned import BalanceDesign, parse_balance, preset_name, shipped_design
from furutalab.plant.rig import Rig, min_substeps
from furutalab.sim.metrics import wrap_angle
from furutalab.sim.simulate import Scenario, simulate_batch

__all__ = ["RIGS", "CONTROLLERS", "TASKS", "cell", "every_rig"]

#: the rigs of the matrix
RIGS = ("paper-rig", "qube-servo-2", "qube-servo-3", "qube-servo-3-identified")
#: the balance laws of the matrix
CONTROLLERS = ("lq", "ofsmc", "ofsmc_do")
#: task name -> (start angle phi0 [rad], swing-up)
TASKS = {"balance 0.2": (0.2, False), "swing rest": (float(np.pi), True), "swing pi-0.05": (float(np.pi) - 0.05, True)}


def _shipped_balance(rig_name: str, kind: str) -> BalanceDesign | None:
    found = shipped_design(rig_name, kind)
    if found is None or found[1].get("design", {}).get("controller") != kind or "balance" not in found[1]:
        return None
    return parse_balance(found[1]["balance"], str(found[0]))


def cell(rig: Rig, kind: str, phi0: float, swing: bool, *, runs: int = 20, t_final: float = 10.0, seed: int = 0,
         sw: SwingUpDesign | None = None, bal: BalanceDesign | None = None,
         shipped: bool = True) -> dict[str, Any]:  # fmt: skip
    """One cell of the matrix.

    Parameters
    ----------
    rig : Rig
        The rig (a preset, for ``shipped``).
    kind : str
        The balance law.
    phi0 : float
        Start angle of the pendulum [rad] (the arm at rest).
    swing : bool
        Swing-up (:func:`~furutalab.control.swingup.build_swingup`) or the balance law alone.
    runs, t_final, seed : int, float, int
        Runs per cell, their length [s], and the seed of their parameter errors and noise.
    sw, bal : SwingUpDesign, BalanceDesign, optional
        Designs to use; without them, with ``shipped``, the shipped tuned design of a preset
        (:func:`furutalab.control.tuned.shipped_design`), else the design rules.
    shipped : bool
        Whether a shipped design may be used.

    Returns
    -------
    dict
        ``success`` (fraction), ``catch`` (first switch to balance per run [s], NaN if never or a balance task),
        ``theta_max`` (the largest ``max |theta|`` [rad]), ``range`` (the arm's range [rad]) and ``source`` (where the
        design came from).
    """
    p = rig.params
    if swing:
        ctrl = build_swingup(kind, p, rig=rig.hardware, swing=sw, balance_design=bal, shipped=shipped)
        source = str(ctrl.description["swingup"]["source"])
    else:
        b, source = bal, ("given" if bal is not None else "design rule")
        name = preset_name(p, rig.hardware) if b is None and shipped else None
        if name is not None and (b := _shipped_balance(name, kind)) is not None:
            source = f"shipped design {name}--{kind}.toml"
        ctrl = build(kind, p, rig=rig.hardware, **({} if b is None else b.options(rig.hardware.torque_limit)))
    plants = [Rig(p.perturb(seed * 1000 + i, 0.1), rig.hardware, rig.payload) for i in range(runs)]
    sub = max(min_substeps(rig.hardware, 1e-3), 5)
    sc = Scenario(x0=(0.0, phi0, 0.0, 0.0), t_final=t_final, substeps=sub, fall_angle=None, seed=seed)
    b_res = simulate_batch(plants, ctrl, sc, record_every=10)
    last = b_res.t >= t_final - 1.0
    up = np.all(np.abs(wrap_angle(b_res.x[:, last, 1])) < 0.1, axis=1)
    th_max = np.max(np.abs(b_res.x[:, :, 0]), axis=1)
    rng = arm_range(rig, DEFAULT_ARM_RANGE)
    ok = up & (th_max < rng) & np.array([s == "ok" for s in b_res.status])
    catch = np.full(runs, np.nan)
    if swing:
        mode = b_res.signals["mode"] > 0.5
        hit = mode.any(axis=1)
        catch[hit] = b_res.t[np.argmax(mode, axis=1)][hit]
    return {"success": float(np.mean(ok)), "catch": catch, "theta_max": float(np.max(th_max)), "range": rng,
            "source": source}  # fmt: skip


def every_rig(*, runs: int = 20, t_final: float = 10.0, seed: int = 0, rigs: tuple[str, ...] = RIGS,
              controllers: tuple[str, ...] = CONTROLLERS, shipped: bool = True) -> list[dict[str, Any]]:  # fmt: skip
    """The success matrix: one row per rig x controller x task (:data:`TASKS`).

    Parameters
    ----------
    runs, t_final, seed : int, float, int
        Runs per cell, their length [s], and the seed of their parameter errors and noise.
    rigs, controllers : tuple of str
        The rig presets and balance laws.
    shipped : bool
        Use the shipped tuned designs (else the design rules).

    Returns
    -------
    list of dict
        Per cell: ``rig``, ``controller``, ``task``, ``success`` (fraction), ``catch_median_s`` (NaN if none or a
        balance task), ``theta_max`` and ``range`` [rad], ``source``.

    Examples
    --------
    >>> from furutalab.tune.matrix import every_rig
    >>> rows = every_rig(runs=1, t_final=1.0, rigs=("paper-rig",), controllers=("lq",))
    >>> [r["task"] for r in rows]
    ['balance 0.2', 'swing rest', 'swing pi-0.05']
    """
    out = []
    for name in rigs:
        rig = Rig.preset(name)
        for kind in controllers:
            for task, (phi0, swing) in TASKS.items():
                c = cell(rig, kind, phi0, swing, runs=runs, t_final=t_final, seed=seed, shipped=shipped)
                fin = c["catch"][np.isfinite(c["catch"])]
                out.append({"rig": name, "controller": kind, "task": task, "success": c["success"],
                            "catch_median_s": float(np.median(fin)) if fin.size else float("nan"),
                            "theta_max": c["theta_max"], "range": c["range"], "source": c["source"]})  # fmt: skip
    return out
