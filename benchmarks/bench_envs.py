"""Environment throughput beside Gymnasium's own, in one run with default settings (docs/envs.md, "Speed").

Agent steps per second of: Gymnasium's Pendulum-v1 and furutalab/Balance-v2 through ``gymnasium.make`` (the same
wrappers), both under ``SyncVectorEnv(8)``; CartPole-v1's native vector env and furutalab's (1024 and 4096
environments); the paper rig's native vector env; and the serial against the parallel kernel by batch size, the
nominal plant and the paper rig, beside the default (``parallel=None``: the batch measures the two kernels on its
own calls and keeps the faster, ``furutalab.envs.choice.KernelChoice``; each native line says which kernel the
default ran). furutalab's agent step is 10 physics steps of 1 ms (agent at 100 Hz), so its physics steps/s are ten
times its agent steps/s. Every rate starts after 15 untimed steps (for the default native env: its first
measurement of the two kernels, 12 calls, which also loads the parallel one). The environments compared on one line
run in interleaved windows (5 of 0.2 s each; 3 of 0.2 s for the table by size), so that a load that changes
meanwhile falls on them alike.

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


class Meter:
    """Steps one environment in windows of wall-clock time, summing its agent steps (over its ``n``
    sub-environments), wall-clock and CPU time (``time.process_time``)."""

    def __init__(self, env: Any, n: int = 1) -> None:
        self.env, self.n = env, n
        env.reset(seed=0)
        self.a = env.action_space.sample() * 0
        for _ in range(15):
            self._step()
        self.steps, self.wall, self.cpu = 0, 0.0, 0.0

    def _step(self) -> None:
        _, _, term, trunc, _ = self.env.step(self.a)
        if self.n == 1 and (term or trunc):
            self.env.reset()

    def run(self, seconds: float) -> None:
        t0, c0, k = time.perf_counter(), time.process_time(), 0
        while time.perf_counter() - t0 < seconds:
            self._step()
            k += 1
        self.steps += k * self.n
        self.wall += time.perf_counter() - t0
        self.cpu += time.process_time() - c0


def rates(envs: list[tuple[Any, int]], seconds: float = 1.0, rounds: int = 5) -> list[tuple[float, float]]:
    """Agent steps per second, wall clock and per CPU-second, of each ``(env, n)`` over about ``seconds`` each, in
    ``rounds`` interleaved windows, each round in another order (so that a load that changes meanwhile falls on all of
    them alike)."""
    meters = [Meter(env, n) for env, n in envs]
    for r in range(rounds):
        for m in meters[r % len(meters) :] + meters[: r % len(meters)]:  # each round in another order
            m.run(seconds / rounds)
    return [(m.steps / m.wall, m.steps / max(m.cpu, 1e-9)) for m in meters]


def _m(agent_rate: float) -> str:
    return f"{10 * agent_rate / 1e6:6.2f} M"


def _kernel(env: FurutaVectorEnv) -> str:
    """Which kernel the default batch ran (the share of its calls)."""
    ch = getattr(env.b, "choice", None)
    if ch is None:
        return "serial"
    return f"parallel {ch.calls[1] / max(sum(ch.calls), 1):4.0%}"


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, "
          f"Python {platform.python_version()}, gymnasium {gym.__version__}, numba threads "
          f"{numba.config.NUMBA_NUM_THREADS}; agent steps/s, wall clock / per CPU-second (furutalab: x10 physics "
          "steps/s)")  # fmt: skip
    pend, ours = rates([(gym.make("Pendulum-v1"), 1), (gym.make("furutalab/Balance-v2"), 1)])
    print(f"single (gym.make)     : Pendulum-v1 {pend[0]:12,.0f} / {pend[1]:12,.0f}  Balance-v2 {ours[0]:12,.0f} / "
          f"{ours[1]:12,.0f}  ratio {ours[0] / pend[0]:5.2f}")  # fmt: skip
    sp, so = rates([(gym.vector.SyncVectorEnv([lambda name=name: gym.make(name) for _ in range(8)]), 8)
                    for name in ("Pendulum-v1", "furutalab/Balance-v2")])  # fmt: skip
    print(f"SyncVectorEnv(8)      : Pendulum-v1 {sp[0]:12,.0f} / {sp[1]:12,.0f}  Balance-v2 {so[0]:12,.0f} / "
          f"{so[1]:12,.0f}  ratio {so[0] / sp[0]:5.2f}")  # fmt: skip
    native = {}
    for n in (1024, 4096):
        env = FurutaVectorEnv("Balance", n)
        cp, fv = rates([(gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point"), n),
                        (env, n)])  # fmt: skip
        native[n] = fv
        print(f"native({n:4d})          : CartPole-v1 {cp[0]:12,.0f} / {cp[1]:12,.0f}  Balance-v2 {fv[0]:12,.0f} / "
              f"{fv[1]:12,.0f}  ratio {fv[0] / cp[0]:5.2f}  (Balance-v2 physics steps/s: {_m(fv[0])} / "
              f"{_m(fv[1])}; {_kernel(env)})")  # fmt: skip
    env = FurutaVectorEnv("Balance", 1024, rig="paper-rig")
    (rig,) = rates([(env, 1024)])
    print(f"native(1024) paper rig: Balance-v2 {rig[0]:12,.0f} / {rig[1]:12,.0f}  (physics steps/s: {_m(rig[0])} / "
          f"{_m(rig[1])}; {_kernel(env)})")  # fmt: skip
    print(f"targets (wall clock): single {ours[0] / pend[0]:.2f} x Pendulum-v1 (>= 0.8); native(1024) "
          f"{_m(native[1024][0])} (>= 10 M); paper rig {_m(rig[0])} (>= 2 M); native(4096) / native(1024) "
          f"{native[4096][0] / native[1024][0]:.2f} (> 1)")  # fmt: skip
    th = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    print(f"serial (1 thread), parallel ({th} threads) and default kernel, Balance-v2, physics steps/s wall / per "
          "CPU-second (interleaved):")  # fmt: skip
    for rig_name, sizes in ((None, (16, 128, 1024, 4096)), ("paper-rig", (16, 128, 1024))):
        for n in sizes:
            envs = [FurutaVectorEnv("Balance", n, rig=rig_name, parallel=par) for par in (False, True, None)]
            out = rates([(e, n) for e in envs], 0.6, rounds=3)
            print(f"  {rig_name or 'nominal':9s} N = {n:4d}: serial {_m(out[0][0])} / {_m(out[0][1])}  parallel "
                  f"{_m(out[1][0])} / {_m(out[1][1])}  parallel/serial (wall) {out[1][0] / out[0][0]:5.2f}  default "
                  f"{_m(out[2][0])} / {_m(out[2][1])} ({_kernel(envs[2])}; default/serial "
                  f"{out[2][0] / out[0][0]:4.2f})")  # fmt: skip


if __name__ == "__main__":
    main()
