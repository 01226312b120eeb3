"""Environment throughput in 1 ms physics steps per second: the single environment, Gymnasium's SyncVectorEnv
over it, and the native vector environment (N = 1024), on the nominal plant and on the rig, side by side.
Run: ``python benchmarks/bench_envs.py`` (needs ``furutalab[gym]``)."""

from __future__ import annotations

import os
import platform
import time

import gymnasium as gym
import numpy as np

from furutalab.envs.core import FurutaEnv, FurutaVectorEnv


def rate(env, steps: int, n: int) -> float:
    env.reset(seed=0)
    a = np.zeros((n, 1), np.float32) if n > 1 else np.zeros(1, np.float32)
    env.step(a)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(a)
    dt = time.perf_counter() - t0
    per = env.physics_steps_per_step if hasattr(env, "physics_steps_per_step") else 10
    return steps * n * per / dt


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    for rig in (None, "paper-rig"):
        label = rig or "nominal"
        single = rate(FurutaEnv("Balance", rig=rig), 2000 if rig is None else 200, 1)
        sync = rate(gym.vector.SyncVectorEnv([lambda r=rig: FurutaEnv("Balance", rig=r) for _ in range(8)]),
                    300 if rig is None else 30, 8)  # fmt: skip
        native = rate(FurutaVectorEnv("Balance", 1024, rig=rig), 300 if rig is None else 3, 1024)
        print(f"{label:9s}: single {single:12,.0f}  SyncVectorEnv(8) {sync:12,.0f}  native(1024) {native:14,.0f} "
              "physics steps/s (agent at 100 Hz: 10 physics steps per agent step)")  # fmt: skip
    n1k = rate(FurutaVectorEnv("Balance", 1024, agent_rate_hz=1000), 2000, 1024) / 1.0
    print(f"nominal  : native(1024) at a 1 kHz agent rate (1 physics step per step): {n1k:,.0f} steps/s")


if __name__ == "__main__":
    main()
