"""The real-time loop's overhead per sample and its jitter, with the in-process simulated device at 1 kHz.

Prints the loop's own cost (the period's work minus the controller and the device, measured side by side in the
same run), the start-error percentiles and the deadline misses. Run: ``python benchmarks/bench_loop.py``.
"""

from __future__ import annotations

import platform
import time

import numpy as np

import furutalab as fl
from furutalab.hw.devices import SimDevice
from furutalab.hw.loop import run_loop
from furutalab.hw.safety import SafetyConfig


def main() -> None:
    rig = fl.Rig.preset("paper-rig")
    ctrl = fl.build("ofsmc_do", rig.params, rig=rig.hardware)
    dev = SimDevice(rig, x0=(0.0, 0.05, 0.0, 0.0), lockstep=False)
    res = run_loop(dev, ctrl, duration=10.0, safety=SafetyConfig(rig.hardware.torque_limit), log=None)
    # the controller step and the device read/write alone, timed the same way
    dev2 = SimDevice(rig, x0=(0.0, 0.05, 0.0, 0.0), lockstep=True)
    dev2.open()
    dev2.enable()
    ctrl.reset()
    t_parts = []
    for k in range(5000):
        t0 = time.perf_counter()
        s = dev2.read()
        u = ctrl.step(k * 1e-3, np.array([s.theta, s.phi]))
        dev2.write(u)
        t_parts.append(time.perf_counter() - t0)
    parts = float(np.median(t_parts)) * 1e6
    s = res.summary
    print(f"machine: {platform.machine()}, {platform.python_version()}")
    print(f"10 s at 1 kHz, in-process simulated rig, OFSMC/DO: {s['samples']} samples, trip {s['trip']}")
    print(f"  period's work p50 {s['compute_us']['p50']:.1f} us = controller + device {parts:.1f} us "
          f"+ loop and safety {s['compute_us']['p50'] - parts:.1f} us")  # fmt: skip
    se = s["start_error_us"]
    print(f"  start error p50 {se['p50']:.1f} us, p99 {se['p99']:.1f} us, max {se['max']:.0f} us; "
          f"deadline misses {s['deadline_misses']}")  # fmt: skip


if __name__ == "__main__":
    main()
