"""The tuner's robust objective, measured through the batch engine on the rig (docs/tuning.md).

One evaluation runs ``runs`` closed loops on the rig, each with its own +-``spread`` random error on every
mechanical parameter (the controller is designed on the nominal ones) and its own sensor-noise stream, from the
task's start (exact rest for a swing-up), and scores them::

    J = W_FAIL (1 - success) + catch_time / t_final + W_ARM mean(max(|theta|max / range - ARM_MARGIN, 0))
        + u_rms / torque_limit

A run succeeds when it ends balanced (the last second within 0.1 rad of upright) with the arm inside its range
and never where the safety layer's envelope test trips (:func:`envelope_tripped`: the arm past, or unable to stop
at full torque before, the hard limit :data:`~furutalab.sim.metrics.ENVELOPE_MARGIN` inside the range);
``catch_time`` is the first switch to balance (``t_final`` if never); ``u_rms`` the torque's RMS over the last
second, where the noise drives it. Lower is better.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from furutalab._validate import real_scalar
from furutalab.control.swingup import ARM_MARGIN, DEFAULT_ARM_RANGE, arm_range, build_swingup
from furutalab.errors import ParameterError
from furutalab.plant.rig import Rig, RigParams, min_substeps
from furutalab.sim.metrics import ENVELOPE_MARGIN, arm_decel, past_envelope, wrap_angle
from furutalab.sim.simulate import Scenario, simulate_batch

__all__ = ["Task", "evaluate", "envelope_tripped", "W_FAIL", "W_ARM", "RIG_PERIOD"]

#: weight of a failed run [chosen: one failure costs more than any catch time]
W_FAIL = 10.0
#: weight of the arm's excursion past ARM_MARGIN of its range [chosen]
W_ARM = 10.0
#: a run is balanced when |wrap(phi)| stays below this over its last second [rad]
UPRIGHT_BAND = 0.1
#: the period a rig's computation delay is counted in (``RigParams.delay_samples`` at 1 kHz) [s]
RIG_PERIOD = 1e-3
#: RK4 sub-steps per ``RIG_PERIOD`` at the least (the plant step is at most 0.2 ms, and at most the actuator's time
#: constant: :func:`~furutalab.plant.rig.min_substeps`; the same step at every sample time)
SUBSTEPS_PER_PERIOD = 5


@dataclass(frozen=True)
class Task:
    """What one evaluation runs.

    Parameters
    ----------
    runs : int
        Closed loops per evaluation.
    t_final : float
        Their length [s].
    phi0 : float
        The pendulum's start angle [rad] (the arm at rest).
    spread : float
        Relative half-width of each run's random parameter error [-].
    seed : int
        Seed of the parameter draws and of the noise.
    extra_starts : tuple of float
        More start angles [rad]: the runs take ``(phi0, *extra_starts)`` in turn.
    dt : float
        The controller's sample time [s], a whole number of :data:`RIG_PERIOD` (1 ms, the rate the shipped
        designs were tuned at; 0.01 for an agent acting at 100 Hz, docs/tuning.md). The rig's computation delay
        is then rounded to whole samples (:meth:`hardware`), as ``envs.policies.ControllerPolicy`` does.

    Raises
    ------
    ParameterError
        A ``dt`` that is not a whole number of milliseconds in [1, 20] ms, or a ``t_final`` that is not a whole
        number of samples.

    Examples
    --------
    >>> from furutalab import Rig
    >>> from furutalab.tune.objective import Task
    >>> t = Task(dt=0.01)
    >>> t.scenario(Rig.preset("qube-servo-3")).substeps  # the plant's RK4 step as at 1 ms (7 sub-steps)
    70
    >>> t.hardware(Rig.preset("qube-servo-3")).delay_samples  # 1 ms of delay: 0 samples of 10 ms
    0
    """

    runs: int = 8
    t_final: float = 6.0
    phi0: float = float(np.pi)
    spread: float = 0.1
    seed: int = 0
    extra_starts: tuple[float, ...] = ()
    dt: float = RIG_PERIOD

    def __post_init__(self) -> None:
        dt = real_scalar("Task.dt", self.dt, positive=True)
        k = round(dt / RIG_PERIOD)
        if not (1 <= k <= 20 and abs(k * RIG_PERIOD - dt) < 1e-12):
            raise ParameterError(f"Task.dt must be a whole number of milliseconds in [0.001, 0.02] s, got {dt}")
        n = round(self.t_final / dt)
        if n < 1 or abs(n * dt - self.t_final) > 1e-9 * max(self.t_final, 1.0):
            raise ParameterError(f"Task.t_final must be a whole number of samples of dt = {dt} s, got {self.t_final}")

    def hardware(self, rig: Rig) -> RigParams:
        """The rig's hardware at the task's sample time.

        Parameters
        ----------
        rig : Rig
            The rig.

        Returns
        -------
        RigParams
            Its hardware, the computation delay (``delay_samples`` periods of :data:`RIG_PERIOD`) rounded to whole
            samples of ``dt`` (unchanged at 1 ms).
        """
        hw = rig.hardware
        if self.dt == RIG_PERIOD:
            return hw
        return hw.replace(delay_samples=round(hw.delay_samples * RIG_PERIOD / self.dt))

    def starts(self) -> np.ndarray:
        """The start states of the runs.

        Returns
        -------
        ndarray, shape (runs, 4)
            Run ``i`` from the ``i``-th of ``(phi0, *extra_starts)`` in turn, the arm at rest.
        """
        phis = (self.phi0, *self.extra_starts)
        return np.array([[0.0, phis[i % len(phis)], 0.0, 0.0] for i in range(self.runs)])

    def plants(self, rig: Rig) -> list[Rig]:
        """The perturbed rigs of the task (the same for every evaluation).

        Parameters
        ----------
        rig : Rig
            The nominal rig.

        Returns
        -------
        list of Rig
            One per run (with :meth:`hardware`).
        """
        hw = self.hardware(rig)
        return [Rig(rig.params.perturb(self.seed * 100003 + i, self.spread), hw, rig.payload)
                for i in range(self.runs)]  # fmt: skip

    def scenario(self, rig: Rig) -> Scenario:
        """The scenario of the runs on ``rig``.

        Parameters
        ----------
        rig : Rig
            The rig (its RK4 sub-steps).

        Returns
        -------
        Scenario
            ``t_final`` s from ``phi0`` at the sample time ``dt``, no fall status, the task's seed.
        """
        periods = round(self.dt / RIG_PERIOD)  # the plant step of the 1 ms tuning at every sample time
        sub = periods * max(min_substeps(rig.hardware, RIG_PERIOD), SUBSTEPS_PER_PERIOD)
        return Scenario(x0=(0.0, self.phi0, 0.0, 0.0), t_final=self.t_final, dt=self.dt, substeps=sub,
                        fall_angle=None, seed=self.seed)  # fmt: skip


def envelope_tripped(rig: Rig, x: np.ndarray) -> np.ndarray:
    """Whether the safety layer's envelope test (:class:`furutalab.hw.safety.Safety`) would trip on each run.

    The test of :func:`~furutalab.sim.metrics.past_envelope` with the rig's torque limit (``K_t I_max``), the
    braking of :func:`~furutalab.sim.metrics.arm_decel` on the nominal parameters (as the safety layer has them)
    and the hard limit :data:`~furutalab.sim.metrics.ENVELOPE_MARGIN` inside the arm's range; on the simulated
    arm speed (the safety layer estimates it over its last samples).

    Parameters
    ----------
    rig : Rig
        The nominal rig.
    x : ndarray, shape (runs, N, 4)
        The runs' states.

    Returns
    -------
    ndarray of bool, shape (runs,)
        True where the run would have tripped.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import Rig
    >>> rig = Rig.preset("qube-servo-3")
    >>> x = np.zeros((2, 3, 4))
    >>> x[1, 1, 0], x[1, 1, 2] = 1.5, 60.0  # fast outwards at 1.5 rad: it cannot stop before 2.26 rad
    >>> envelope_tripped(rig, x).tolist()
    [False, True]
    """
    decel = arm_decel(rig.params, rig.hardware.torque_limit)
    hard = arm_range(rig, DEFAULT_ARM_RANGE) - ENVELOPE_MARGIN
    return np.asarray(np.any(past_envelope(x[..., 0], x[..., 2], decel, hard), axis=-1))


def evaluate(rig: Rig, controller: str, swing: Any, task: Task, plants: list[Rig] | None = None,
             balance: Any = None) -> dict[str, float]:  # fmt: skip
    """The swing-up objective's breakdown (module docstring).

    Parameters
    ----------
    rig : Rig
        The rig preset.
    controller : str
        The balance law behind the catch.
    swing : SwingUpDesign
        The candidate swing-up.
    task : Task
        The runs.
    plants : list of Rig, optional
        The perturbed rigs (default ``task.plants(rig)``).
    balance : BalanceDesign, optional
        The balance law's tuned parameters (default its design rules).

    Returns
    -------
    dict of str to float
        ``success``, ``catch_time_s``, ``arm_excursion`` (of the range), ``u_rms_nm``, ``envelope_trips`` (the
        fraction of runs :func:`envelope_tripped`) and ``total``.
    """
    ctrl = build_swingup(controller, rig.params, rig=task.hardware(rig), swing=swing, dt=task.dt,
                         balance_design=balance, shipped=False)  # fmt: skip
    sc = task.scenario(rig)
    b = simulate_batch(task.plants(rig) if plants is None else plants, ctrl, sc, x0=task.starts(), record_every=1)
    last = b.t >= task.t_final - 1.0
    up = np.all(np.abs(wrap_angle(b.x[:, last, 1])) < UPRIGHT_BAND, axis=1)
    rng = arm_range(rig, DEFAULT_ARM_RANGE)
    th = np.max(np.abs(b.x[:, :, 0]), axis=1) / rng
    tripped = envelope_tripped(rig, b.x)
    ok = up & (th < 1.0) & ~tripped & np.array([s == "ok" for s in b.status])
    mode = b.signals["mode"]
    caught = mode > 0.5
    first = np.where(caught.any(axis=1), b.t[np.argmax(caught, axis=1)], task.t_final)
    lim = float(ctrl.description["swingup"]["torque_limit"])
    u_rms = float(np.sqrt(np.mean(b.u[:, last] ** 2)))
    out = {
        "success": float(np.mean(ok)),
        "catch_time_s": float(np.mean(first)),
        "arm_excursion": float(np.max(th)),
        "u_rms_nm": u_rms,
        "envelope_trips": float(np.mean(tripped)),
    }
    arm_pen = float(np.mean(np.maximum(th - ARM_MARGIN, 0.0)))
    out["total"] = W_FAIL * (1 - out["success"]) + out["catch_time_s"] / task.t_final + W_ARM * arm_pen + u_rms / lim
    return out
