"""A task on a hardware device (``furutalab/Real-v1``): the simulated tasks' spaces, rewards and ``info`` over a
:class:`furutalab.hw.devices.Device` (the simulated device, the serial rig, the QUBE) behind the safety layer
(docs/envs.md, "Sim-to-real").

Every 1 ms period of an agent step (paced on the wall clock unless the device runs in lock-step) reads the
device, runs the safety layer's checks and limits on the command, writes it, and filters the encoder angles with
the paper's sensor filter (the simulated rig's observation). A safety trip zeroes the command, disables the
amplifier and ends the episode (``termination="safety"``, the cause in ``info["safety_trip"]``). Each reset
closes and re-opens the device, which calibrates with the pendulum hanging at rest, and runs the safety layer's
start-up check before enabling the amplifier.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from furutalab.envs import kernels as kn
from furutalab.envs.batch import PHYS_DT, TASK_CODES, THETA_MAX, check_rate
from furutalab.envs.core import ResetNeededError, check_action, observation_space
from furutalab.envs.tasks import TASKS
from furutalab.errors import ParameterError

__all__ = ["FurutaRealEnv", "make_real"]


class FurutaRealEnv(gymnasium.Env):
    """``task`` on ``device`` (a :class:`~furutalab.hw.devices.Device`); see the module docstring.

    Parameters
    ----------
    device : Device
        An unopened device; its ``torque_limit`` is the action's scale.
    task, agent_rate_hz, normalize_actions
        As for :class:`~furutalab.envs.core.FurutaEnv`.
    safety : SafetyConfig, optional
        Default: ``SafetyConfig(device.torque_limit, on_fall="swingup")`` (``"stop"`` for Balance).
    startup_samples : int
        Samples of the start-up check at every reset.
    """

    metadata = {"render_modes": [], "render_fps": 100.0}

    def __init__(self, device: Any = None, task: str = "SwingUpBalance", *, agent_rate_hz: float | None = None,
                 normalize_actions: bool = True, safety: Any = None, startup_samples: int = 20) -> None:  # fmt: skip
        from furutalab.hw.devices import Device
        from furutalab.hw.safety import SafetyConfig

        if device is None:
            raise ParameterError("furutalab/Real-v1 needs device=: a furutalab.hw device (SimDevice, SerialDevice...)")
        if not isinstance(device, Device):
            raise ParameterError(f"device must be a furutalab.hw Device (open, read, write, ...), got {device!r}")
        if task not in TASKS:
            raise ParameterError(f"task must be one of {sorted(TASKS)}, got {task!r}")
        self.device, self.t, self.code = device, TASKS[task], TASK_CODES[task]
        self.nphys = check_rate(agent_rate_hz, self.t)
        self.horizon = round(self.t.horizon_s * 1000.0 / self.nphys)
        self.limit = float(device.torque_limit)
        on_fall = "stop" if task == "Balance" else "swingup"
        self.safety_cfg = safety if safety is not None else SafetyConfig(self.limit, on_fall=on_fall)
        self.startup_samples = int(startup_samples)
        self.metadata = {**type(self).metadata, "render_fps": 1000.0 / self.nphys}
        self.observation_space = observation_space()
        self.normalize = bool(normalize_actions)
        a = 1.0 if self.normalize else self.limit
        self.action_space = spaces.Box(-a, a, shape=(1,), dtype=np.float32)
        self._M, self._U = np.zeros((1, 4)), np.zeros(1)
        self._SEN, self._CNT = np.zeros((1, kn.N_SEN)), np.zeros((1, 4), dtype=np.int64)
        self._OUT, self._OBS = np.zeros((1, 3)), np.zeros((1, 6), dtype=np.float32)
        self._started = False
        self._open = False
        self._paced = False
        self._t0 = 0.0

    def _sample(self) -> Any:
        if self._paced:  # a real-time device: each period on the wall clock, as the hardware loop runs them
            wait = self._t0 + self._kk * PHYS_DT - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
        s = self.device.read()
        self.filt.step(self._kk * PHYS_DT, np.array([s.theta, s.phi]))
        g = self.filt.signals()
        self._M[0] = g["theta_f"], g["phi_f"], g["theta_dot_f"], g["phi_dot_f"]
        return s

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        """Re-open the device (calibrating it), run the start-up check, enable the amplifier.

        Parameters
        ----------
        seed : int, optional
            Seeds the environment's generator (:meth:`gymnasium.Env.reset`).
        options : dict, optional
            Not used (the device starts where it is).

        Returns
        -------
        observation : ndarray, shape (6,)
            The first observation (the filtered encoders).
        info : dict
            ``state``: the filtered measured state.
        """
        from furutalab.control.controllers import BuiltinController, lpf_block
        from furutalab.hw.safety import Safety

        super().reset(seed=seed)
        dev = self.device
        if self._open:
            dev.close()
        dev.open()
        self._open = True
        self.safety = Safety(self.safety_cfg, PHYS_DT)
        self.safety.startup(dev.startup_samples(self.startup_samples))
        self.filt = BuiltinController("lpf", [lpf_block(100.0, 0.7, PHYS_DT)], dt=PHYS_DT, sensor="encoders")
        self.filt.reset()
        self._kk = 0
        self._paced = not bool(getattr(dev, "lockstep", False))
        self._t0 = time.perf_counter()
        dev.enable()
        self._last = self._sample()
        self._CNT[0, kn.C_K] = 0
        kn.measured_observation(self._M, self._SEN, self._CNT, self._OBS)
        self._started = True
        return self._OBS[0].copy(), {"state": self._M[0].copy()}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """One agent step: ``physics_steps_per_step`` device periods with the action held behind the safety layer.

        Parameters
        ----------
        action : array_like of shape (1,)
            In ``[-1, 1]`` of the device's torque limit (or N m without normalised actions).

        Returns
        -------
        observation : ndarray, shape (6,)
            The next observation.
        reward : float
            As in the simulated task, from the measured state.
        terminated : bool
            The task ended, or the safety layer tripped (the amplifier is then disabled).
        truncated : bool
            Always False (:func:`make_real`'s ``TimeLimit`` truncates).
        info : dict
            ``state``, ``is_success``, ``termination`` (``"safety"`` on a trip) and ``safety_trip`` (its cause).
        """
        if not self._started:
            raise ResetNeededError("call reset() before step()")
        v = check_action(action)
        self._U[0] = min(max(v if self.normalize else v / self.limit, -1.0), 1.0)
        sf, s = self.safety, self._last
        for _ in range(self.nphys):
            u, _flags = sf.limit(float(self._U[0]) * self.limit, s, s.t)
            self.device.write(u)
            self._kk += 1
            s = self._sample()
            sf.check(s, s.t, 0)
            if sf.trip is not None:
                self.device.write(0.0)
                self.device.disable()
                break
        self._last = s
        kn.measured_step(self.code, self._M, self._U, True, THETA_MAX, self.horizon, self._SEN, self._CNT,
                        self._OUT, self._OBS)  # fmt: skip
        cause = kn.CAUSE_SAFETY if sf.trip is not None else int(self._OUT[0, 1])
        info = {"state": self._M[0].copy(), "is_success": bool(self._OUT[0, 2]), "termination": kn.CAUSES[cause]}
        if sf.trip is not None:
            info["safety_trip"] = sf.trip
            self._started = False
        elif cause != 0:
            self.device.write(0.0)
            self.device.disable()
            self._started = False
        return self._OBS[0].copy(), float(self._OUT[0, 0]), cause != 0, False, info

    @property
    def physics_steps_per_step(self) -> int:
        """The device's 1 ms periods per agent step."""
        return self.nphys

    def close(self) -> None:
        """Disable the amplifier and close the device."""
        if self._open:
            self.device.close()
        self._open = self._started = False


def make_real(device: Any, task: str = "SwingUpBalance", **kwargs: Any) -> gymnasium.Env:
    """``gymnasium.make("furutalab/Real-v1", device=..., task=...)`` with the task's ``TimeLimit``.

    Parameters
    ----------
    device : Device
        An unopened :mod:`furutalab.hw` device.
    task : {"Balance", "SwingUp", "SwingUpBalance"}
        The task.
    **kwargs : Any
        The other keywords of :class:`FurutaRealEnv`.

    Returns
    -------
    gymnasium.Env
        The environment, truncated at the task's horizon.
    """
    env = gymnasium.make("furutalab/Real-v1", device=device, task=task, **kwargs)
    return gymnasium.wrappers.TimeLimit(env, env.unwrapped.horizon)  # type: ignore[attr-defined]
