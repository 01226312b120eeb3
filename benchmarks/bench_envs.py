"""Environment throughput beside Gymnasium's own, in one run with default settings (docs/envs.md, "Speed").

Agent steps per second of: Gymnasium's Pendulum-v1 and furutalab/Balance-v2 through ``gymnasium.make`` (the same
wrappers), both under ``SyncVectorEnv(8)``; CartPole-v1's native vector env and furutalab's (1024 and 4096
environments); the paper rig's native vector env; and the serial against the parallel kernel by batch size, the
nominal plant and the paper rig (which sets ``furutalab.envs.batch.PARALLEL_MIN``). furutalab's agent step is 10
physics steps of 1 ms (agent at 100 Hz), so its physics steps/s are ten times its agent steps/s.

Each line gives the wall-clock rate and the rate per CPU-second of the process (``time.process_time``: all its
threads). On a machine shared with other CPU-bound processes the wall-clock rates fall with the load and the
ratios are the figures to read; the per-CPU-second rate of a one-thread run is what one core delivers when it runs
the process, and that of a parallel run is its rate per core used.
Run: ``python benchmarks/bench_envs.py`` (needs ``furutalab[gym]``).
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import gymnasium as gym
import numba

import furutalab.envs  # noqa: F401 - registers the tasks
from furutalab.envs.vector import FurutaVectorEnv


def rate(env: Any, seconds: float = 1.0, n: int = 1) -> tuple[float, float]:
    """Agent steps per second (summed over the ``n`` sub-environments) over about ``seconds`` of wall clock, and
    per CPU-second of the process."""
    env.reset(seed=0)
    a = env.action_space.sample() * 0
    env.step(a)
    steps, t0, c0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        for _ in range(20):
            _, _, term, trunc, _ = env.step(a)
            if n == 1 and (term or trunc):
                env.reset()
        steps += 20
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return steps * n / wall, steps * n / max(cpu, 1e-9)


def _m(agent_rate: float) -> str:
    return f"{10 * agent_rate / 1e6:6.2f} M"


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, "
          f"Python {platform.python_version()}, gymnasium {gym.__version__}, numba threads "
          f"{numba.get_num_threads()}; agent steps/s, wall clock / per CPU-second (furutalab: x10 physics "
          "steps/s)")  # fmt: skip
    pend = rate(gym.make("Pendulum-v1"))
    ours = rate(gym.make("furutalab/Balance-v2"))
    print(f"single (gym.make)     : Pendulum-v1 {pend[0]:12,.0f} / {pend[1]:12,.0f}  Balance-v2 {ours[0]:12,.0f} / "
          f"{ours[1]:12,.0f}  ratio {ours[0] / pend[0]:5.2f}")  # fmt: skip
    sp = rate(gym.vector.SyncVectorEnv([lambda: gym.make("Pendulum-v1") for _ in range(8)]), n=8)
    so = rate(gym.vector.SyncVectorEnv([lambda: gym.make("furutalab/Balance-v2") for _ in range(8)]), n=8)
    print(f"SyncVectorEnv(8)      : Pendulum-v1 {sp[0]:12,.0f} / {sp[1]:12,.0f}  Balance-v2 {so[0]:12,.0f} / "
          f"{so[1]:12,.0f}  ratio {so[0] / sp[0]:5.2f}")  # fmt: skip
    for n in (1024, 4096):
        cp = rate(gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point"), n=n)
        fv = rate(FurutaVectorEnv("Balance", n), n=n)
        print(f"native({n:4d})          : CartPole-v1 {cp[0]:12,.0f} / {cp[1]:12,.0f}  Balance-v2 {fv[0]:12,.0f} / "
              f"{fv[1]:12,.0f}  ratio {fv[0] / cp[0]:5.2f}  (Balance-v2 physics steps/s: {_m(fv[0])} / "
              f"{_m(fv[1])})")  # fmt: skip
    rig = rate(FurutaVectorEnv("Balance", 1024, rig="paper-rig"), n=1024)
    print(f"native(1024) paper rig: Balance-v2 {rig[0]:12,.0f} / {rig[1]:12,.0f}  (physics steps/s: {_m(rig[0])} / "
          f"{_m(rig[1])})")  # fmt: skip
    th = numba.get_num_threads()
    print(f"serial (1 thread) vs parallel ({th} threads) kernel, Balance-v2, physics steps/s wall / per CPU-second:")
    for rig_name, sizes in ((None, (16, 128, 1024, 4096)), ("paper-rig", (128, 1024))):
        for n in sizes:
            out = [rate(FurutaVectorEnv("Balance", n, rig=rig_name, parallel=par), 0.5, n=n) for par in (False, True)]
            print(f"  {rig_name or 'nominal':9s} N = {n:4d}: serial {_m(out[0][0])} / {_m(out[0][1])}  parallel "
                  f"{_m(out[1][0])} / {_m(out[1][1])}  parallel/serial (wall) "
                  f"{out[1][0] / out[0][0]:5.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
