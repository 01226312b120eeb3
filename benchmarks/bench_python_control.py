"""Engine benchmark: furutalab against the way a python-control user writes the same loop.

Workload (issue 2): the paper's plant, full-state LQ (furutalab's default weights), phi(0) = 0.2 rad,
10 s at 1 ms, RK4 with 4 sub-steps, ZOH torque. Everything is measured side by side in this one run;
the ratios are what to read (the machine is shared and noisy).

Run:  .venv/bin/python benchmarks/bench_python_control.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from furutalab import PendulumParams, Scenario, build_lq, linearize, lq, simulate, simulate_batch
from furutalab.control.controllers import build


def timed(fn, repeat: int) -> tuple[float, object]:
    out = fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def python_control_loops(p: PendulumParams, K: np.ndarray, x0: np.ndarray, t_final: float, dt: float):
    """The two ways a python-control user would write this closed loop."""
    import control as ct

    from furutalab.plant.model import state_derivative

    def f(t, x, u, params):
        return state_derivative(p, x, float(u[0]))

    plant = ct.nlsys(f, None, inputs=["u"], outputs=["th", "ph", "thd", "phd"], states=4, name="plant")
    n = round(t_final / dt)

    def per_sample_loop():
        x = x0.copy()
        xs = [x]
        for k in range(n):
            u = float(np.clip(-K @ x, -4, 4))
            r = ct.input_output_response(plant, [k * dt, (k + 1) * dt], U=u, X0=x)
            x = r.states[:, -1]
            xs.append(x)
        return np.array(xs)

    def rk4_map(t, x, u, params):
        h = dt / 4
        for _ in range(4):
            k1 = state_derivative(p, x, u[0])
            k2 = state_derivative(p, x + 0.5 * h * k1, u[0])
            k3 = state_derivative(p, x + 0.5 * h * k2, u[0])
            k4 = state_derivative(p, x + h * k3, u[0])
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x

    dplant = ct.nlsys(rk4_map, None, inputs=["u"], outputs=["th", "ph", "thd", "phd"], states=4, dt=dt, name="dplant")
    ctrl = ct.nlsys(
        None,
        lambda t, x, u, params: np.clip(-K @ u, -4, 4),
        inputs=["th", "ph", "thd", "phd"],
        outputs=["u"],
        dt=dt,
        name="ctrl",
    )
    loop = ct.interconnect([dplant, ctrl], inplist=[], outlist=["th", "ph", "thd", "phd"], dt=dt)

    def discrete_interconnect():
        T = np.arange(n + 1) * dt
        r = ct.input_output_response(loop, T, X0=np.concatenate([x0]))
        return r.states.T

    return per_sample_loop, discrete_interconnect


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="shorter python-control runs (1 s, scaled x10)")
    ap.add_argument("--runs", type=int, default=1000)
    args = ap.parse_args()

    p = PendulumParams.preset("paper")
    d = lq.design(linearize(p))
    ctrl = build_lq(d)
    sc = Scenario(x0=(0, 0.2, 0, 0), t_final=10.0, dt=1e-3, substeps=4)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}, numpy {np.__version__}")
    print("workload: 10 s at 1 ms, RK4 x4 sub-steps, full-state LQ, phi(0) = 0.2 rad\n")

    t_fast, r_fast = timed(lambda: simulate(p, ctrl, sc), 30)
    print(f"furutalab simulate(), LQ       : {t_fast * 1e3:9.2f} ms/run")
    of_ctrl = build("ofsmc", p)
    t_of, _ = timed(lambda: simulate(p, of_ctrl, sc), 30)
    print(f"furutalab simulate(), OFSMC    : {t_of * 1e3:9.2f} ms/run   (OFSMC / LQ = {t_of / t_fast:.2f})")

    pc_T = 1.0 if args.quick else 10.0
    scale = 10.0 / pc_T
    per_sample, interconnect = python_control_loops(p, d.K[0], np.array(sc.x0), pc_T, sc.dt)
    t0 = time.perf_counter()
    x_pc = per_sample()
    t_pc = (time.perf_counter() - t0) * scale
    t0 = time.perf_counter()
    x_ic = interconnect()
    t_ic = (time.perf_counter() - t0) * scale
    n_pc = x_pc.shape[0]
    err_pc = np.max(np.abs(x_pc - r_fast.x[:n_pc]))
    err_ic = np.max(np.abs(x_ic - r_fast.x[:n_pc]))
    note = " (1 s run x10)" if args.quick else ""
    print(f"python-control per-sample loop : {t_pc * 1e3:9.0f} ms/run{note}   max|dx| vs furutalab {err_pc:.1e}")
    print(f"python-control interconnect    : {t_ic * 1e3:9.0f} ms/run{note}   max|dx| vs furutalab {err_ic:.1e}")
    print(f"ratio per-sample loop / furutalab : {t_pc / t_fast:9.0f}x")
    print(f"ratio interconnect / furutalab    : {t_ic / t_fast:9.0f}x\n")

    plants = [p.perturb(s, 0.2) for s in range(args.runs)]
    simulate_batch(plants[:4], ctrl, sc, record_every=10)  # compile / warm
    t_b, b = timed(lambda: simulate_batch(plants, ctrl, sc, record_every=10), 3)
    print(
        f"Monte Carlo, {args.runs} runs, every parameter +-20 %: {t_b:.2f} s = {args.runs / t_b:.0f} runs/s "
        f"({b.fell_rate * 100:.1f} % fell)"
    )


if __name__ == "__main__":
    main()
