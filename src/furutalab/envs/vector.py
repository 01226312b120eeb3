"""The native vector environment: ``num_envs`` tasks stepped, reset and scored in one compiled call, with
Gymnasium's vector ``info`` format, ``reset_mask`` and both autoreset modes (docs/envs.md, "The native vector
environment")."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode

from furutalab.envs.batch import Batch
from furutalab.envs.core import ResetNeededError, observation_space
from furutalab.envs.kernels import C_K, CAUSES
from furutalab.errors import DimensionError, ParameterError

__all__ = ["FurutaVectorEnv"]

#: the termination causes by code, and None (the entry of an environment not stepped) after them
_CAUSES = np.array((*CAUSES, None), dtype=object)


def _masked(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``values`` (a fresh array: it may be returned, or changed) where ``mask``, zeros (None for objects)
    elsewhere; the fewer rows written the better (boolean indexing costs per row)."""
    if mask.all():
        return values
    if values.dtype != object and 2 * np.count_nonzero(mask) < mask.size:
        out = np.zeros_like(values)
        out[mask] = values[mask]
        return out
    values[~mask] = None if values.dtype == object else 0
    return values


def _restrict(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """A vector ``info`` of one level (keys and their ``_key`` masks) restricted to the environments of ``mask``."""
    return {k: (v & mask if k.startswith("_") else _masked(v.copy(), mask)) for k, v in info.items()}


def _merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Two vector ``info`` dicts of disjoint environments as one (as Gymnasium's ``_add_info`` builds it)."""
    out = {**a, **b}
    for k in a.keys() & b.keys():
        if k.startswith("_"):
            out[k] = a[k] | b[k]
        elif isinstance(a[k], dict):
            out[k] = _merge(a[k], b[k])
        else:  # b's entries where b's mask, a's elsewhere: write the fewer rows
            mb = b[f"_{k}"]
            if 2 * np.count_nonzero(mb) < mb.size:
                out[k] = a[k].copy()
                out[k][mb] = b[k][mb]
            else:
                out[k] = b[k].copy()
                out[k][~mb] = a[k][~mb]
    return out


class FurutaVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` copies of a task (the keywords of :class:`~furutalab.envs.core.FurutaEnv`) in one batch.

    Sub-environment ``i`` equals ``FurutaEnv`` seeded ``seed + i`` under ``SyncVectorEnv`` bit for bit, ``info``
    included (a test checks it). ``max_episode_steps`` truncates (the registry's by default); ``autoreset_mode``
    is ``NEXT_STEP`` (Gymnasium's default) or ``SAME_STEP``; ``render_mode="rgb_array"`` renders the first
    ``render_envs`` sub-environments.

    Parameters
    ----------
    task : {"Balance", "SwingUp", "SwingUpBalance"}
        The task.
    num_envs : int
        The number of sub-environments.
    max_episode_steps : int, optional
        Truncation [agent steps]; default the task's horizon.
    autoreset_mode : AutoresetMode or str
        ``NEXT_STEP`` or ``SAME_STEP``.
    render_mode : {None, "rgb_array"}
        With ``"rgb_array"``, :meth:`render` returns frames.
    render_envs : int
        How many sub-environments :meth:`render` draws.
    rig, agent_rate_hz, normalize_actions, domain_randomization
        As for :class:`~furutalab.envs.core.FurutaEnv`.
    parallel : bool, optional
        Step over the cores; None: the faster kernel, measured while stepping (:class:`~furutalab.envs.batch.Batch`).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 100.0}

    def __init__(
        self, task: str = "Balance", num_envs: int = 1, *, max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, render_mode: str | None = None,
        render_envs: int = 4, rig: str | None = None, agent_rate_hz: float | None = None,
        normalize_actions: bool = True, domain_randomization: dict[str, Any] | None = None,
        parallel: bool | None = None,
    ) -> None:  # fmt: skip
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ParameterError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        mode = AutoresetMode(autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ParameterError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode}")
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.num_envs = int(num_envs)
        self.b = Batch(task, self.num_envs, rig=rig, agent_rate_hz=agent_rate_hz,
                       domain_randomization=domain_randomization, parallel=parallel)  # fmt: skip
        self.max_episode_steps = self.b.horizon if max_episode_steps is None else int(max_episode_steps)
        if self.max_episode_steps < 1:
            raise ParameterError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        self.metadata = {**type(self).metadata, "autoreset_mode": mode, "render_fps": self.b.rate_hz}
        self.autoreset_mode = mode
        self.render_mode, self.render_envs = render_mode, max(1, min(int(render_envs), self.num_envs))
        self.normalize = bool(normalize_actions)
        self.single_observation_space = observation_space()
        a = 1.0 if self.normalize else self.b.limit
        self.single_action_space = gymnasium.spaces.Box(-a, a, shape=(1,), dtype=np.float32)
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._all = np.ones(self.num_envs, dtype=np.bool_)
        self._started = False

    @property
    def physics_steps_per_step(self) -> int:
        """The 1 ms physics periods per agent step."""
        return self.b.nphys

    @property
    def limit(self) -> float:
        """The torque limit [N m]."""
        return self.b.limit

    def _seeds(self, seed: int | list[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, int | np.integer):
            return [int(seed) + i for i in range(self.num_envs)]
        if len(seed) != self.num_envs:
            raise ParameterError(f"seed must be an int or {self.num_envs} seeds, got {len(seed)}")
        return list(seed)

    def _reset_envs(self, mask: np.ndarray, seeds: list[int | None] | None, x0: Any = None) -> dict[str, Any]:
        """Reset the masked sub-environments (in one kernel call; randomised plants drawn per environment)."""
        b = self.b
        drawn: dict[int, dict[str, float]] = {}
        if b.dr or seeds is not None or not b.seeded[mask].all():
            for i in map(int, np.flatnonzero(mask)):
                s = None if seeds is None else seeds[i]
                rng = self._rngs[i]
                if s is not None or rng is None:
                    rng = self._rngs[i] = seeding.np_random(s)[0]
                    b.seed(i, rng)
                drawn[i] = b.draw(i, rng)
        b.reset(mask, x0)
        info: dict[str, Any] = {"state": _masked(b.X.copy(), mask), "_state": mask.copy()}
        if b.dr:
            rnd: dict[str, Any] = {}
            for k in b.dr:
                rnd[k] = np.array([drawn[i][k] if i in drawn else 0.0 for i in range(self.num_envs)])
                rnd[f"_{k}"] = mask.copy()
            info["randomized"], info["_randomized"] = rnd, mask.copy()
        return info

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict]:  # fmt: skip
        """Reset every sub-environment, or those of a reset mask.

        Parameters
        ----------
        seed : int or list, optional
            An int seeds sub-environment ``i`` with ``seed + i``; a list gives one seed (or None) each.
        options : dict, optional
            ``reset_mask``: a bool array of shape ``(num_envs,)`` (the first reset resets all);
            ``x0``: start states ``(num_envs, 4)``, rows of NaN keep the drawn start.

        Returns
        -------
        observations : ndarray, shape (num_envs, 6)
            The observations (of every sub-environment; the others' are unchanged).
        info : dict
            Gymnasium's vector info: ``state`` and, with randomisation, ``randomized``, each with its mask.
        """
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        if mask is None:
            mask = self._all
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise ParameterError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},) with a "
                                     f"True entry, got {mask.dtype} {mask.shape}")  # fmt: skip
        x0 = opts.pop("x0", None)
        if x0 is not None:
            x0 = np.asarray(x0, dtype=np.float64)
            if x0.shape != (self.num_envs, 4):
                raise DimensionError(f"options['x0'] must have shape ({self.num_envs}, 4), got {x0.shape}")
        if opts:
            raise ParameterError(f"reset options: unknown {sorted(opts)} (known: reset_mask, x0)")
        if not self._started and not mask.all():
            raise ResetNeededError("the first reset() must reset every sub-environment (no reset_mask)")
        info = self._reset_envs(mask, self._seeds(seed), x0)
        self._autoreset[mask] = False
        self._started = True
        return self.b.OBS.copy(), info

    def _actions(self, actions: Any) -> None:
        """Check the actions and write them, in [-1, 1], into the batch's ``U`` (no temporary arrays)."""
        a = np.asarray(actions)
        if a.shape not in ((self.num_envs,), (self.num_envs, 1)) or not np.issubdtype(a.dtype, np.number):
            raise DimensionError(f"actions must have shape ({self.num_envs}, 1), got {a.shape} ({a.dtype})")
        u = self.b.U
        np.copyto(u, a.reshape(self.num_envs))  # in float64, as the single environment takes it
        if not self.normalize:
            np.divide(u, self.b.limit, out=u)
        if not np.isfinite(u).all():
            j = int(np.flatnonzero(~np.isfinite(u))[0])
            raise ParameterError(f"actions must be finite, got {a.reshape(-1)[j]} for sub-environment {j}")
        np.clip(u, -1.0, 1.0, out=u)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict]:
        """Step every sub-environment (see the class docstring for the autoreset modes).

        Parameters
        ----------
        actions : array_like, shape (num_envs, 1) or (num_envs,)
            Finite actions; clipped to the action space.

        Returns
        -------
        observations : ndarray, shape (num_envs, 6)
            The next observations.
        rewards : ndarray, shape (num_envs,)
            The rewards.
        terminated, truncated : ndarray of bool, shape (num_envs,)
            The episodes that ended.
        info : dict
            Gymnasium's vector info: ``state``, ``is_success``, ``termination`` (and ``final_obs``,
            ``final_info`` in ``SAME_STEP`` mode).
        """
        if not self._started:
            raise ResetNeededError("call reset() before step()")
        b = self.b
        self._actions(actions)
        resets = self._autoreset  # replaced, not changed, below
        any_reset = bool(resets.any())
        info: dict[str, Any] = {}
        if any_reset:
            info = self._reset_envs(resets, None)
            b.U[resets] = 0.0
        live = ~resets
        b.step(live)
        obs = b.OBS.copy()
        cause = b.OUT[:, 1].astype(np.int64)
        rew = b.OUT[:, 0].copy()
        if any_reset:
            cause[resets], rew[resets] = 0, 0.0
        term = cause != 0
        trunc = live & (b.CNT[:, C_K] >= self.max_episode_steps) & ~term
        step_info = self._step_info(live, cause)
        done = term | trunc
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = obs[i].copy()
            final = {"final_obs": final_obs, "_final_obs": done.copy(), "final_info": _restrict(step_info, done),
                     "_final_info": done.copy()}  # fmt: skip
            info = {**_merge(_restrict(step_info, ~done), self._reset_envs(done, None)), **final}
            obs[done] = b.OBS[done]
        else:
            info = _merge(info, step_info)
            self._autoreset = done
        return obs, rew, term, trunc, info

    def _step_info(self, live: np.ndarray, cause: np.ndarray) -> dict[str, Any]:
        b = self.b
        term = _CAUSES[np.where(live, cause, len(CAUSES))]
        return {
            "state": _masked(b.X.copy(), live), "_state": live.copy(),
            "is_success": (b.OUT[:, 2] > 0.5) & live, "_is_success": live.copy(),
            "termination": term, "_termination": live.copy(),
        }  # fmt: skip

    def render(self) -> tuple[np.ndarray, ...] | None:
        """Frames of the first ``render_envs`` sub-environments (``render_mode="rgb_array"``).

        Returns
        -------
        tuple of ndarray
            One ``(H, W, 3)`` uint8 frame per sub-environment drawn.
        """
        from furutalab.envs.render import draw

        if self.render_mode is None:
            raise ParameterError("render() needs render_mode='rgb_array', got render_mode=None")
        if not self._started:
            raise ResetNeededError("call reset() before render()")
        return tuple(draw(self.b.X[i], self.b.params[i]) for i in range(self.render_envs))
