"""Environment throughput beside Gymnasium's own, in one run with default settings (docs/envs.md, "Speed").

Agent steps per second of: Gymnasium's Pendulum-v1 and furutalab/Balance-v2 through ``gymnasium.make`` (the same
wrappers), both under ``SyncVectorEnv(8)``; CartPole-v1's native vector env and furutalab's (1024 and 4096
environments); the paper rig's native vector env; and the serial against the parallel kernel by batch size
(which sets ``furutalab.envs.batch.PARALLEL_MIN``). furutalab's agent step is 10 physics steps of 1 ms (agent at
100 Hz), so its physics steps/s are ten times its agent steps/s.
Run: ``python benchmarks/bench_envs.py`` (needs ``furutalab[gym]``).
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import gymnasium as gym

import furutalab.envs  # noqa: F401 - registers the tasks
from furutalab.envs.vector import FurutaVectorEnv


def rate(env: Any, seconds: float = 1.0, n: int = 1) -> float:
    """Agent steps per second (summed over the ``n`` sub-environments) over about ``seconds``."""
    env.reset(seed=0)
    a = env.action_space.sample() * 0
    env.step(a)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(20):
            _, _, term, trunc, _ = env.step(a)
            if n == 1 and (term or trunc):
                env.reset()
        steps += 20
    return steps * n / (time.perf_counter() - t0)


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"gymnasium {gym.__version__}; agent steps/s (furutalab: x10 physics steps/s)")  # fmt: skip
    pend = rate(gym.make("Pendulum-v1"))
    ours = rate(gym.make("furutalab/Balance-v2"))
    print(f"single (gym.make)     : Pendulum-v1 {pend:12,.0f}  Balance-v2 {ours:12,.0f}  ratio {ours / pend:5.2f}")
    sp = rate(gym.vector.SyncVectorEnv([lambda: gym.make("Pendulum-v1") for _ in range(8)]), n=8)
    so = rate(gym.vector.SyncVectorEnv([lambda: gym.make("furutalab/Balance-v2") for _ in range(8)]), n=8)
    print(f"SyncVectorEnv(8)      : Pendulum-v1 {sp:12,.0f}  Balance-v2 {so:12,.0f}  ratio {so / sp:5.2f}")
    for n in (1024, 4096):
        cp = rate(gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point"), n=n)
        fv = rate(FurutaVectorEnv("Balance", n), n=n)
        print(f"native({n:4d})          : CartPole-v1 {cp:12,.0f}  Balance-v2 {fv:12,.0f}  ratio {fv / cp:5.2f}  "
              f"(Balance-v2: {10 * fv / 1e6:5.1f} M physics steps/s)")  # fmt: skip
    rig = rate(FurutaVectorEnv("Balance", 1024, rig="paper-rig"), n=1024)
    print(f"native(1024) paper rig: Balance-v2 {rig:12,.0f}  ({10 * rig / 1e6:5.2f} M physics steps/s)")
    print("serial vs parallel kernel (nominal Balance-v2, agent steps/s):")
    for n in (16, 128, 1024, 4096):
        out = [rate(FurutaVectorEnv("Balance", n, parallel=par), 0.5, n=n) for par in (False, True)]
        print(f"  N = {n:4d}: serial {out[0]:12,.0f}  parallel {out[1]:12,.0f}  parallel/serial {out[1] / out[0]:5.2f}")


if __name__ == "__main__":
    main()
