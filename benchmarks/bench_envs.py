"""Environment throughput beside Gymnasium's own, in one run with default settings (docs/envs.md, "Speed").

Agent steps per second of: Gymnasium's Pendulum-v1 and furutalab/Balance-v2 through ``gymnasium.make`` (the same
wrappers), both under ``SyncVectorEnv(8)``; CartPole-v1's native vector env and furutalab's (1024 and 4096
environments); the paper rig's native vector env; and the serial against the parallel kernel by batch size, the
nominal plant and the paper rig, beside the default (``parallel=None``: the batch measures the two kernels on its
own calls and keeps the faster, ``furutalab.envs.choice.KernelChoice``; each native line says which kernel the
default ran). furutalab's agent step is 10 physics steps of 1 ms (agent at 100 Hz), so its physics steps/s are ten
times its agent steps/s. Every rate starts after 15 untimed steps (for the default native env: its first
measurement of the two kernels, 12 calls, which also loads the parallel one).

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
    for _ in range(15):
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


def _kernel(env: FurutaVectorEnv) -> str:
    """Which kernel the default batch ran (the share of its calls)."""
    ch = env.b.choice
    if ch is None:
        return "serial"
    return f"parallel {ch.calls[1] / max(sum(ch.calls), 1):4.0%}"


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, "
          f"Python {platform.python_version()}, gymnasium {gym.__version__}, numba threads "
          f"{numba.config.NUMBA_NUM_THREADS}; agent steps/s, wall clock / per CPU-second (furutalab: x10 physics "
          "steps/s)")  # fmt: skip
    pend = rate(gym.make("Pendulum-v1"))
    ours = rate(gym.make("furutalab/Balance-v2"))
    print(f"single (gym.make)     : Pendulum-v1 {pend[0]:12,.0f} / {pend[1]:12,.0f}  Balance-v2 {ours[0]:12,.0f} / "
          f"{ours[1]:12,.0f}  ratio {ours[0] / pend[0]:5.2f}")  # fmt: skip
    sp = rate(gym.vector.SyncVectorEnv([lambda: gym.make("Pendulum-v1") for _ in range(8)]), n=8)
    so = rate(gym.vector.SyncVectorEnv([lambda: gym.make("furutalab/Balance-v2") for _ in range(8)]), n=8)
    print(f"SyncVectorEnv(8)      : Pendulum-v1 {sp[0]:12,.0f} / {sp[1]:12,.0f}  Balance-v2 {so[0]:12,.0f} / "
          f"{so[1]:12,.0f}  ratio {so[0] / sp[0]:5.2f}")  # fmt: skip
    native = {}
    for n in (1024, 4096):
        cp = rate(gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point"), n=n)
        env = FurutaVectorEnv("Balance", n)
        fv = native[n] = rate(env, n=n)
        print(f"native({n:4d})          : CartPole-v1 {cp[0]:12,.0f} / {cp[1]:12,.0f}  Balance-v2 {fv[0]:12,.0f} / "
              f"{fv[1]:12,.0f}  ratio {fv[0] / cp[0]:5.2f}  (Balance-v2 physics steps/s: {_m(fv[0])} / "
              f"{_m(fv[1])}; {_kernel(env)})")  # fmt: skip
    env = FurutaVectorEnv("Balance", 1024, rig="paper-rig")
    rig = rate(env, n=1024)
    print(f"native(1024) paper rig: Balance-v2 {rig[0]:12,.0f} / {rig[1]:12,.0f}  (physics steps/s: {_m(rig[0])} / "
          f"{_m(rig[1])}; {_kernel(env)})")  # fmt: skip
    print(f"targets (wall clock): single {ours[0] / pend[0]:.2f} x Pendulum-v1 (>= 0.8); native(1024) "
          f"{_m(native[1024][0])} (>= 10 M); paper rig {_m(rig[0])} (>= 2 M); native(4096) / native(1024) "
          f"{native[4096][0] / native[1024][0]:.2f} (> 1)")  # fmt: skip
    th = numba.config.NUMBA_NUM_THREADS
    print(f"serial (1 thread), parallel ({th} threads) and default kernel, Balance-v2, physics steps/s wall / per "
          "CPU-second:")  # fmt: skip
    for rig_name, sizes in ((None, (16, 128, 1024, 4096)), ("paper-rig", (16, 128, 1024))):
        for n in sizes:
            out = [rate(FurutaVectorEnv("Balance", n, rig=rig_name, parallel=par), 0.5, n=n) for par in (False, True)]
            auto = FurutaVectorEnv("Balance", n, rig=rig_name)
            d = rate(auto, 0.5, n=n)
            print(f"  {rig_name or 'nominal':9s} N = {n:4d}: serial {_m(out[0][0])} / {_m(out[0][1])}  parallel "
                  f"{_m(out[1][0])} / {_m(out[1][1])}  parallel/serial (wall) {out[1][0] / out[0][0]:5.2f}  default "
                  f"{_m(d[0])} / {_m(d[1])} ({_kernel(auto)})")  # fmt: skip


if __name__ == "__main__":
    main()
