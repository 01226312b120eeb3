"""The balance law's search space and robust objective (docs/tuning.md, "Tuning the balance law").

A candidate :class:`~furutalab.control.tuned.BalanceDesign` is scored on the rig by

* its eigenvalue certificate: the stability degree ``sigma = max Re(ln z) / dt`` over the eigenvalues ``z`` of
  the sampled closed loop (:func:`furutalab.control.analysis.sampled_loop_matrix`, the runtime controller
  linearised with the rig's cable, damping, back-EMF and delay) on the nominal plant, which must be negative (a
  design whose nominal loop is not stable, or that cannot be designed, scores :data:`INVALID`), and on each
  corner of the task's parameter box (:func:`box_vertices`), where ``sigma`` above ``-SIGMA_REQUIRED`` is
  penalised;
* the batch engine's runs from ``phi0`` on the perturbed plants (quantisation, friction, end stops, the voltage
  drive): success (the last second within 0.1 rad of upright), the residual ``|phi|`` and the torque's RMS::

      J = 10 (1 - success) + W_CERT mean(max(sigma_i + SIGMA_REQUIRED, 0)) / SIGMA_REQUIRED
          + mean |phi| (last second) / 0.1 + u_rms / torque_limit
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from furutalab.control.tuned import BalanceDesign
from furutalab.errors import DesignError
from furutalab.plant.rig import Rig
from furutalab.sim.metrics import wrap_angle
from furutalab.sim.simulate import simulate_batch

__all__ = ["balance_space", "decode_balance", "encode_balance", "evaluate_balance", "stability_degree",
           "balance_task", "box_vertices", "SIGMA_REQUIRED", "W_CERT", "INVALID"]  # fmt: skip

#: the stability degree [1/s] every perturbed plant's sampled loop should have (its slowest mode decays at
#: least as e^(-t)) [chosen]
SIGMA_REQUIRED = 1.0
#: weight of the certificate's penalty [chosen: a plant without the required degree costs as much as a failure]
W_CERT = 10.0
#: the score of a design that cannot be built or whose nominal loop is not stable
INVALID = 100.0
#: a run is balanced when |wrap(phi)| stays below this over its last second [rad]
UPRIGHT_BAND = 0.1

_LQ = (("log10_q_theta", -1.0, 1.0), ("log10_q_phi", -1.0, 1.0), ("log10_q_theta_dot", -1.0, 1.0),
       ("log10_q_phi_dot", -1.0, 1.0))  # fmt: skip
_SMC = (("log10_rho", -1.0, 1.0), ("log10_delta", -1.0, 1.0))
_DOB = (("q_alpha", 0.3, 1.5), ("q_beta", 10.0, 100.0))


def balance_space(controller: str) -> tuple[tuple[str, float, float], ...]:
    """The search coordinates ``(name, lower, upper)`` of the balance law ``controller``.

    Parameters
    ----------
    controller : str
        The balance law.

    Returns
    -------
    tuple of (str, float, float)
        The LQ weights' factors (log10; also the OFSMC's sliding poles), for ``ofsmc*`` rho's and delta's factors
        (log10), for ``*_do`` the Q filter's alpha and beta [rad/s] (Eq. 32).

    Examples
    --------
    >>> from furutalab.tune.balance import balance_space
    >>> [n for n, _, _ in balance_space("ofsmc_do")][-2:]
    ['q_alpha', 'q_beta']
    """
    base, *mods = controller.split("_")
    return _LQ + (_SMC if base == "ofsmc" else ()) + (_DOB if "do" in mods else ())


def decode_balance(controller: str, x: np.ndarray) -> BalanceDesign:
    """The balance design at search point ``x``.

    Parameters
    ----------
    controller : str
        The balance law.
    x : ndarray
        A point in the coordinates of :func:`balance_space`.

    Returns
    -------
    BalanceDesign
        The design.
    """
    v = dict(zip([n for n, _, _ in balance_space(controller)], np.asarray(x, dtype=np.float64), strict=True))
    out = {k[len("log10_"):]: float(10.0 ** val) for k, val in v.items() if k.startswith("log10_")}
    out.update({k: float(val) for k, val in v.items() if not k.startswith("log10_")})
    return BalanceDesign(**out)


def encode_balance(controller: str, b: BalanceDesign) -> np.ndarray:
    """The search point of ``b``, the inverse of :func:`decode_balance`.

    Parameters
    ----------
    controller : str
        The balance law.
    b : BalanceDesign
        The design.

    Returns
    -------
    ndarray
        Its coordinates, clipped into :func:`balance_space`.
    """
    space = balance_space(controller)
    x = [np.log10(getattr(b, n[len("log10_"):])) if n.startswith("log10_") else getattr(b, n) for n, _, _ in space]
    return np.clip(np.array(x, dtype=np.float64), [s[1] for s in space], [s[2] for s in space])


#: the parameters whose +-spread box corners the certificate checks (the inertias and geometry; the damping
#: coefficients only add damping) [chosen]
VERTEX_PARAMETERS = ("J_arm", "J_pen", "m", "R", "l")


def box_vertices(rig: Rig, spread: float) -> list[Rig]:
    """The corners of the parameter box the tuner's runs draw from.

    Parameters
    ----------
    rig : Rig
        The nominal rig.
    spread : float
        The relative half-width of the box [-].

    Returns
    -------
    list of Rig
        The rig with each of :data:`VERTEX_PARAMETERS` at ``1 +- spread`` times its value (32 rigs).
    """
    import itertools

    p = rig.params
    out = []
    for signs in itertools.product((-1.0, 1.0), repeat=len(VERTEX_PARAMETERS)):
        vals = {n: getattr(p, n) * (1.0 + sg * spread) for n, sg in zip(VERTEX_PARAMETERS, signs, strict=True)}
        out.append(Rig(replace(p, **vals), rig.hardware, rig.payload))
    return out


def stability_degree(params: Any, ctrl: Any, hardware: Any) -> float:
    """The stability degree of the sampled loop of ``ctrl`` on a rig.

    Parameters
    ----------
    params : PendulumParams
        The plant's parameters.
    ctrl : BuiltinController
        The runtime controller.
    hardware : RigParams
        The rig's hardware (cable, damping, back-EMF, delay: :func:`~furutalab.control.analysis.sampled_loop_matrix`).

    Returns
    -------
    float
        ``max Re(ln z) / dt`` [1/s] over the eigenvalues ``z`` of the loop; negative when it is stable.
    """
    from furutalab.control.analysis import sampled_loop_matrix

    z = np.linalg.eigvals(sampled_loop_matrix(params, ctrl, hardware=hardware))
    return float(np.max(np.log(np.maximum(np.abs(z), 1e-300)))) / ctrl.dt


def _build(rig: Rig, controller: str, b: BalanceDesign, dt: float = 1e-3, hardware: Any = None) -> Any:
    from furutalab.control.controllers import build

    hw = rig.hardware if hardware is None else hardware
    return build(controller, rig.params, dt=dt, rig=hw, **b.options(hw.torque_limit))


def evaluate_balance(rig: Rig, controller: str, b: BalanceDesign, task: Any, plants: list[Rig] | None = None,
                     cert_plants: list[Rig] | None = None) -> dict[str, float]:  # fmt: skip
    """The balance objective's breakdown (module docstring).

    Parameters
    ----------
    rig : Rig
        The rig preset.
    controller : str
        The balance law.
    b : BalanceDesign
        The candidate.
    task : Task
        Its ``phi0``, runs, length, spread, seed and sample time ``dt`` (:class:`~furutalab.tune.objective.Task`;
        the controller is designed and certified at ``dt`` with the delay of ``task.hardware(rig)``).
    plants : list of Rig, optional
        The perturbed rigs of the runs (default ``task.plants(rig)``).
    cert_plants : list of Rig, optional
        The rigs of the certificate (default :func:`box_vertices`).

    Returns
    -------
    dict of str to float
        ``total`` (:data:`INVALID` for a design that cannot be built or is not stable nominally), ``success``,
        ``sigma_nominal`` and ``sigma_worst`` [1/s], ``phi_residual_rad``, ``u_rms_nm``.
    """
    plants = task.plants(rig) if plants is None else plants
    cert = box_vertices(rig, task.spread) if cert_plants is None else cert_plants
    hw = task.hardware(rig)  # the computation delay in whole samples of the task's dt
    try:
        ctrl = _build(rig, controller, b, task.dt, hw)
        s_nom = stability_degree(rig.params, ctrl, hw)
    except DesignError:
        return {"total": INVALID, "sigma_nominal": float("nan")}
    if not s_nom < 0.0:
        return {"total": INVALID, "sigma_nominal": s_nom}
    sig = np.array([stability_degree(q.params, ctrl, hw) for q in cert])
    res = simulate_batch(plants, ctrl, task.scenario(rig), record_every=max(1, round(0.01 / task.dt)))
    last = res.t >= task.t_final - 1.0
    phi = np.abs(wrap_angle(res.x[:, last, 1]))
    ok = np.all(phi < UPRIGHT_BAND, axis=1) & np.array([s == "ok" for s in res.status])
    u_rms = float(np.sqrt(np.mean(res.u[:, last] ** 2)))
    out = {
        "success": float(np.mean(ok)),
        "sigma_nominal": s_nom,
        "sigma_worst": float(np.max(sig)),
        "phi_residual_rad": float(np.mean(phi)),
        "u_rms_nm": u_rms,
    }
    cert_pen = float(np.mean(np.maximum(sig + SIGMA_REQUIRED, 0.0))) / SIGMA_REQUIRED
    out["total"] = (10.0 * (1 - out["success"]) + W_CERT * cert_pen + out["phi_residual_rad"] / UPRIGHT_BAND
                    + u_rms / rig.hardware.torque_limit)  # fmt: skip
    return out


def balance_task(task: Any, phi0: float = 0.2) -> Any:
    """``task`` for the balance law.

    Parameters
    ----------
    task : Task
        The tuner's task.
    phi0 : float
        The balance start [rad] (the benchmark's).

    Returns
    -------
    Task
        ``task`` from ``phi0`` alone, with the same draws.
    """
    return replace(task, phi0=phi0, extra_starts=())

