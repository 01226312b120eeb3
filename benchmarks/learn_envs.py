"""Can a stock RL algorithm learn the tasks? SB3's PPO with default settings on the native vector env
(``FurutaSB3VecEnv``, 8 environments) for a stated budget of agent steps per task (default 100,000 on
Balance-v2, 300,000 on SwingUpBalance-v2), then evaluated
deterministically over 20 seeds beside the reference policies and the spinning policy: the mean return, the
fraction of steps upright (``|phi| < 0.2`` rad) and the success rate (``info["is_success"]`` at the episode's end).

Not a test (minutes of CPU). Run: ``python benchmarks/learn_envs.py [--steps-balance N] [--steps-swingup N]``
(needs ``furutalab[rl]``: stable-baselines3 and torch).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np

import furutalab.envs  # noqa: F401 - registers the tasks
from furutalab.envs.policies import ControllerPolicy, LQPolicy, SpinningPolicy


def evaluate(env_id: str, policy: Any, seeds: int = 20) -> tuple[float, float, float, float]:
    """Mean and std of the return, the upright fraction and the success rate of ``policy(obs) -> action``."""
    env = gym.make(env_id)
    rets, up, succ = [], [], []
    for s in range(seeds):
        obs, _ = env.reset(seed=1000 + s)
        if hasattr(policy, "reset"):
            policy.reset()
        total, n, n_up, done, info = 0.0, 0, 0, False, {}
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            ph = env.unwrapped.state[1]
            n_up += abs(ph - 2 * np.pi * np.round(ph / (2 * np.pi))) < 0.2
            total, n, done = total + r, n + 1, term or trunc
        rets.append(total)
        up.append(n_up / n)
        succ.append(bool(info.get("is_success")))
    return float(np.mean(rets)), float(np.std(rets)), float(np.mean(up)), float(np.mean(succ))


def learn(task: str, steps: int, seed: int = 0) -> Any:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from furutalab.envs.sb3 import FurutaSB3VecEnv

    venv = VecMonitor(FurutaSB3VecEnv(task, 8))
    venv.seed(seed)
    model = PPO("MlpPolicy", venv, seed=seed, verbose=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(steps)
    print(f"  PPO on {task}-v2: {steps:,} steps in {time.perf_counter() - t0:.0f} s")

    def act(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    return act


def row(name: str, r: tuple[float, float, float, float]) -> None:
    print(f"  {name:24s} return {r[0]:8.1f} ± {r[1]:6.1f}   upright {100 * r[2]:5.1f} %   success {100 * r[3]:5.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps-balance", type=int, default=100_000)
    ap.add_argument("--steps-swingup", type=int, default=300_000)
    args = ap.parse_args()
    for task, steps in (("Balance", args.steps_balance), ("SwingUpBalance", args.steps_swingup)):
        env_id = f"furutalab/{task}-v2"
        env = gym.make(env_id)
        print(f"{env_id} (horizon {env.spec.max_episode_steps} steps, 20 seeds):")
        if task == "Balance":
            row("LQ", evaluate(env_id, LQPolicy(env)))
        else:
            row("swing-up + LQ", evaluate(env_id, ControllerPolicy(env, "lq", swingup=True)))
            row("spinning", evaluate(env_id, SpinningPolicy(env)))
        row(f"PPO ({steps:,} steps)", evaluate(env_id, learn(task, steps)))


if __name__ == "__main__":
    main()
