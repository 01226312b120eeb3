"""Reference policies: the package's controllers as observation -> action maps at the agent's rate."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["LQPolicy", "ControllerPolicy", "SpinningPolicy", "state_from_obs", "episode_return", "shipped_swing"]


def state_from_obs(obs: np.ndarray) -> np.ndarray:
    """The state ``[theta, phi, theta', phi']`` of an observation (the angles wrapped to (-pi, pi]).

    Parameters
    ----------
    obs : array_like, shape (6,)
        ``[cos theta, sin theta, cos phi, sin phi, theta', phi']``.

    Returns
    -------
    ndarray, shape (4,)
        [rad, rad, rad/s, rad/s].

    Examples
    --------
    >>> state_from_obs([1.0, 0.0, 0.0, 1.0, 0.5, -0.5])
    array([ 0.        ,  1.57079633,  0.5       , -0.5       ])
    """
    o = np.asarray(obs, dtype=np.float64)
    return np.array([np.arctan2(o[1], o[0]), np.arctan2(o[3], o[2]), o[4], o[5]])


class LQPolicy:
    """LQ balance as a policy: ``u = -K x`` in the environment's action units.

    The discrete LQ design for the agent's sample time on the nominal model, with the default weights for the
    environment's torque limit.

    Parameters
    ----------
    env : FurutaEnv or a wrapper of one
        The environment the policy acts in.
    """

    def __init__(self, env: Any) -> None:
        from furutalab import lq
        from furutalab.plant.model import linearize

        e = getattr(env, "unwrapped", env)
        dt = e.physics_steps_per_step * 1e-3
        self.K = lq.design(linearize(e.b.base), *lq.default_weights(e.limit), dt=dt).K.ravel()
        self.scale = 1.0 / e.limit if e.normalize else 1.0
        self.limit = e.limit

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action for observation ``obs`` (in the environment's action units)."""
        u = -float(self.K @ state_from_obs(obs))
        return np.array([np.clip(u, -self.limit, self.limit) * self.scale], dtype=np.float32)


def shipped_swing(rig: str, controller: str, dt: float = 1e-3) -> tuple[Any, Any, str | None]:
    """The swing-up design shipped for ``rig``, ``controller`` and the sample time ``dt``.

    Found by :func:`furutalab.control.tuned.shipped_design`: the design tuned at ``dt``
    (``furutalab/data/designs/RIG--CONTROLLER--RATEhz.toml``, made by ``furutalab tune --dt``), else the rig's
    ``--lq`` file at that rate, else the same two tuned at 1 kHz; none: the design rule of
    :func:`furutalab.control.swingup.design` applies.

    Parameters
    ----------
    rig : str
        A rig preset (``"qube-servo-3"``, ...).
    controller : str
        The balance law (``"lq"``, ``"ofsmc_do"``, ...).
    dt : float
        The agent's sample time [s].

    Returns
    -------
    swing : SwingUpDesign or None
        The tuned swing-up gains and catch region (docs/tuning.md).
    balance : BalanceDesign or None
        The file's tuned balance law when it was tuned for ``controller`` (else None: its design rules).
    name : str or None
        The file's name.

    Examples
    --------
    >>> from furutalab.control.tuned import DESIGNS_DIR
    >>> from furutalab.tune.design_file import load_design
    >>> sw, bal, name = shipped_swing("qube-servo-3", "ofsmc", dt=0.001)  # no ofsmc file: the rig's lq file
    >>> name, sw == load_design(DESIGNS_DIR / name).swing, bal
    ('qube-servo-3--lq.toml', True, None)
    >>> shipped_swing("qube-servo-3", "lq", dt=0.01)[2]  # tuned for an agent at 100 Hz
    'qube-servo-3--lq--100hz.toml'
    >>> shipped_swing("no-such-rig", "lq")
    (None, None, None)
    """
    from furutalab.control.swingup import parse_swing
    from furutalab.control.tuned import parse_balance, shipped_design

    found = shipped_design(rig, controller, dt)
    if found is None:
        return None, None, None
    path, data = found
    own = data.get("design", {}).get("controller") == controller and "balance" in data
    bal = parse_balance(data["balance"], str(path)) if own else None
    return parse_swing(data.get("swingup"), str(path)), bal, path.name


def _rig_program(ctrl: Any, dt: float) -> Any:
    """``ctrl`` without its sensor-filter front end, fed the full state: the rig environment's observation is
    already the output of the rig's sensor filter (angles and rates), so the policy does not filter it again."""
    from furutalab.control.blocks import BLK_LPF
    from furutalab.control.controllers import BuiltinController

    blocks = [b for b in ctrl.blocks if b.code != BLK_LPF]
    return BuiltinController(ctrl.name, blocks, dt=dt, sensor="full-state", description=ctrl.description)


class ControllerPolicy:
    """A built-in controller as a policy at the agent's rate, optionally behind the swing-up supervisor.

    ``name`` (``"ofsmc_do"``, ``"lq"``, ...) is designed with the agent's sample time, behind the energy swing-up
    supervisor of :func:`furutalab.control.swingup.build_swingup` with ``swingup``.

    On the nominal plant: the full-state design on the nominal model with the environment's torque limit, fed the
    observed state. On a rig (``rig=...``): the library's design for that rig (:func:`furutalab.control.
    controllers.build` with the rig, its actuator, torque limit and computation delay in whole agent samples;
    the swing-up with the rig's shipped design tuned for the agent's sample time if there is one, else the one
    tuned at 1 kHz, and the file's tuned balance law when it was tuned for ``name``: :func:`shipped_swing`),
    without its own sensor filter: the observation is the rig's filtered state. It acts at the agent's rate like
    any agent (docs/envs.md, "Reference policies"). The pendulum angle is unwrapped across steps, as an encoder
    counts it; call :meth:`reset` at the start of every episode.

    Parameters
    ----------
    env : FurutaEnv or a wrapper of one
        The environment the policy acts in.
    name : str
        The balance controller (:data:`furutalab.control.controllers.CONTROLLER_NAMES`).
    swingup : bool
        Behind the swing-up supervisor (from the hanging position).

    Attributes
    ----------
    design : str or None
        The shipped design file the swing-up took (None: the design rule, or no swing-up).
    """

    def __init__(self, env: Any, name: str = "ofsmc_do", *, swingup: bool = False) -> None:
        from furutalab.control.controllers import build
        from furutalab.control.swingup import build_swingup

        e = getattr(env, "unwrapped", env)
        dt = e.physics_steps_per_step * 1e-3
        p, rig = e.b.base, e.b.rig
        self.design: str | None = None
        if rig is None:
            self.ctrl = build_swingup(name, p, dt=dt) if swingup else build(name, p, dt=dt, torque_limit=e.limit)
        else:
            hw = rig.hardware
            hw = hw.replace(delay_samples=round(hw.delay_samples / e.physics_steps_per_step))
            if swingup:
                sw, bal, self.design = shipped_swing(e.b.rig_name, name, dt)
                c = build_swingup(name, p, rig=hw, swing=sw, dt=dt, balance_design=bal)
            else:
                c = build(name, p, dt=dt, rig=hw)
            self.ctrl = _rig_program(c, dt)
        self.full = self.ctrl.sensor == "full-state"
        self.dt, self.limit = dt, e.limit
        self.scale = 1.0 / e.limit if e.normalize else 1.0
        self.reset()

    def reset(self) -> None:
        """Return the controller to its initial state (at the start of an episode)."""
        self.ctrl.reset()
        self.k = 0
        self._phi: float | None = None
        self._turns = 0.0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action for observation ``obs`` (in the environment's action units)."""
        x = state_from_obs(obs)
        if self._phi is not None:
            self._turns -= 2 * np.pi * np.round((x[1] - self._phi) / (2 * np.pi))
        self._phi = float(x[1])
        x[1] += self._turns
        u = float(np.atleast_1d(self.ctrl.step(self.k * self.dt, x if self.full else x[:2]))[0])
        self.k += 1
        return np.array([np.clip(u, -self.limit, self.limit) * self.scale], dtype=np.float32)


def episode_return(env: Any, policy: Any, seed: int) -> tuple[float, bool]:
    """Run one episode of a policy until it terminates or is truncated.

    Parameters
    ----------
    env : gymnasium.Env
        The environment, with a ``TimeLimit`` (``gymnasium.make``).
    policy : callable
        ``policy(obs) -> action``; its ``reset()``, if it has one, is called first.
    seed : int
        The episode's ``env.reset(seed=seed)``.

    Returns
    -------
    total : float
        The episode's return.
    terminated : bool
        Whether it ended terminated (not truncated).
    """
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    total, term, trunc = 0.0, False, False
    while not (term or trunc):
        obs, r, term, trunc, _ = env.step(policy(obs))
        total += float(r)
    return total, bool(term)


class SpinningPolicy:
    """The policy a gamed swing-up reward pays for: it keeps the pendulum spinning.

    It pumps the pendulum's energy (:func:`pendulum_energy <furutalab.control.swingup.pendulum_energy>`, 0
    upright) towards ``energy_ratio m g l`` above upright, with the arm held near the centre by a PD term. The
    rewards of docs/envs.md must score it below the reference swing-up.

    Parameters
    ----------
    env : FurutaEnv or a wrapper of one
        The environment the policy acts in.
    energy_ratio : float
        The energy aimed at, in ``m g l`` above upright.
    gain : float
        The energy law's gain [1/J, of the torque].
    pump : float
        The largest pumping torque, a fraction of the torque limit.
    kp, kd : float
        The arm's PD gains, fractions of the torque limit per rad and per rad/s.
    """

    def __init__(self, env: Any, energy_ratio: float = 0.3, *, gain: float = 20.0, pump: float = 0.3,
                 kp: float = 1.0, kd: float = 0.05) -> None:  # fmt: skip
        e = getattr(env, "unwrapped", env)
        p = e.b.base
        self.p, self.target = p, energy_ratio * p.m * p.g * p.l
        self.gain, self.limit = gain, e.limit
        self.pump, self.kp, self.kd = pump * e.limit, kp * e.limit, kd * e.limit
        self.scale = 1.0 / e.limit if e.normalize else 1.0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action for observation ``obs`` (in the environment's action units)."""
        from furutalab.control.swingup import pendulum_energy

        th, ph, thd, phd = state_from_obs(obs)
        en = float(pendulum_energy(self.p, ph, phd))
        pump = np.clip(self.gain * (self.target - en) * np.tanh(phd * np.cos(ph) / 0.1), -self.pump, self.pump)
        u = np.clip(pump - self.kp * th - self.kd * thd, -self.limit, self.limit)
        return np.array([u * self.scale], dtype=np.float32)
