"""The real-time loop as ``furutalab run`` runs it (the log on), at 1 kHz, on three devices.

1. the serial rig through the firmware emulator (in its own process) on a pseudo-terminal, 30 s;
2. the same with one frame in seven corrupted;
3. the in-process simulated rig in real time, 30 s.

For each it prints whether the pendulum balanced, the start-error percentiles, the deadline misses, stale periods
and the link's counters, and the real-time measures the loop could apply. The machine is shared: with other
CPU-bound processes running the figures are pessimistic. Run: ``python benchmarks/bench_loop.py [SECONDS]``.
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

import furutalab as fl
from furutalab.hw.devices import SimDevice
from furutalab.hw.emulator import Faults, RigEmulator
from furutalab.hw.loop import run_loop
from furutalab.hw.safety import SafetyConfig
from furutalab.hw.serial_rig import SerialDevice
from furutalab.ident import read_recording

RIG = fl.Rig.preset("paper-rig")


def _steal() -> int:
    """The machine's stolen CPU time so far [ticks] (a virtual machine's CPUs taken by the hypervisor)."""
    with open("/proc/stat") as f:
        return int(f.readline().split()[8])


def _report(label: str, res, log: Path, steal: int) -> None:
    s = res.summary
    with warnings.catch_warnings():  # skipped periods make the time step non-uniform, as they should
        warnings.simplefilter("ignore")
        rec = read_recording(log)
    tail = rec.phi[-min(rec.phi.size, 2000) :]
    up = np.abs(tail - 2 * np.pi * np.round(tail / (2 * np.pi)))
    balanced = s["trip"] is None and float(np.max(up)) < 0.1
    se = s["start_error_us"]
    n = max(s["samples"], 1)
    print(f"{label}: {s['samples']} samples, {'balances' if balanced else 'DOES NOT BALANCE'}; trip {s['trip']}")
    print(f"  start error p50/p99/max {se['p50']:.0f}/{se['p99']:.0f}/{se['max']:.0f} us; deadline misses "
          f"{s['deadline_misses']} ({100 * s['deadline_misses'] / n:.2f} %); stale periods "
          f"{s['stale_periods']}; skipped periods {s['skipped_periods']} (longest stall "
          f"{s['longest_skip_periods']} periods); log rows {rec.t.size}; CPU time stolen from this VM meanwhile "
          f"{(_steal() - steal) * 10} ms")  # fmt: skip
    if s["device_counters"]:
        print("  link: " + ", ".join(f"{k} {v}" for k, v in s["device_counters"].items()))
    if "realtime" in s:
        print(f"  real-time measures: {s['realtime']}")


def _serial(duration: float, faults: Faults | None, tmp: Path, label: str) -> None:
    ctrl = fl.build("ofsmc_do", RIG.params, rig=RIG.hardware)
    steal = _steal()
    with RigEmulator(RIG, x0=(0.0, 0.05, 0.0, 0.0), lockstep=False, process=True, faults=faults) as emu:
        dev = SerialDevice(emu.port, k_t=RIG.hardware.K_t, torque_limit=RIG.hardware.torque_limit)
        log = tmp / f"{label}.csv"
        res = run_loop(dev, ctrl, duration=duration, safety=SafetyConfig(RIG.hardware.torque_limit), log=log)
    _report(label, res, log, steal)


def _sim(duration: float, tmp: Path) -> None:
    ctrl = fl.build("ofsmc_do", RIG.params, rig=RIG.hardware)
    dev = SimDevice(RIG, x0=(0.0, 0.05, 0.0, 0.0), lockstep=False)
    steal = _steal()
    log = tmp / "sim.csv"
    res = run_loop(dev, ctrl, duration=duration, safety=SafetyConfig(RIG.hardware.torque_limit), log=log)
    _report("simulated rig, real time", res, log, steal)


def main() -> None:
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}, "
        f"Python {platform.python_version()}; 1 kHz, {duration:g} s each, OFSMC/DO on the paper rig, log on"
    )
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        _serial(duration, None, tmp, "serial rig via emulator on a pty")
        _serial(duration, Faults(corrupt_every=7), tmp, "serial rig, 1 frame in 7 corrupted")
        _sim(duration, tmp)


if __name__ == "__main__":
    main()
