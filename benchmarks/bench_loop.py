"""The real-time loop as ``furutalab run`` runs it (the log on), at 1 kHz, on three devices.

1. the serial rig through the firmware emulator (in its own process) on a pseudo-terminal, 30 s;
2. the same with one frame in seven corrupted;
3. the in-process simulated rig in real time, 30 s.

For each it prints whether the pendulum balanced, the start-error percentiles, the deadline misses, stale periods
and the link's counters, and the real-time measures the loop could apply. The machine is shared: with other
CPU-bound processes running the figures are pessimistic; the load average is printed before each run.
``--hog`` runs one CPU-bound process beside the loop (the rule real-time tests must pass under).
Run: ``python benchmarks/bench_loop.py [SECONDS] [--hog]``.
"""

from __future__ import annotations

import os
import platform
import subprocess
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


def _report(label: str, res, log: Path, steal: int, load: float) -> None:
    s = res.summary
    try:
        with warnings.catch_warnings():  # skipped periods make the time step non-uniform, as they should
            warnings.simplefilter("ignore")
            phi = read_recording(log).phi
    except fl.ParameterError:  # a run that tripped at once: too few rows for a recording
        phi = np.array([np.pi])
    tail = phi[-min(phi.size, 2000) :]
    up = np.abs(tail - 2 * np.pi * np.round(tail / (2 * np.pi)))
    balanced = s["trip"] is None and float(np.max(up)) < 0.1
    se = s["start_error_us"]
    n = max(s["samples"], 1)
    print(f"{label}: {s['samples']} samples, {'balances' if balanced else 'DOES NOT BALANCE'}; trip {s['trip']}; "
          f"load average {load:.1f} before, {os.getloadavg()[0]:.1f} after")  # fmt: skip
    print(f"  start error p50/p99/max {se['p50']:.0f}/{se['p99']:.0f}/{se['max']:.0f} us; deadline misses "
          f"{s['deadline_misses']} ({100 * s['deadline_misses'] / n:.2f} %); stale periods "
          f"{s['stale_periods']} (longest run {s['longest_stale_periods']}); skipped periods "
          f"{s['skipped_periods']} (longest stall {s['longest_skip_periods']} periods); log rows {s.get('log_rows')}; "
          f"CPU time stolen from this VM meanwhile {(_steal() - steal) * 10} ms")  # fmt: skip
    if s["device_counters"]:
        print("  link: " + ", ".join(f"{k} {v}" for k, v in s["device_counters"].items()))
    if "realtime" in s:
        print(f"  real-time measures: {s['realtime']}")


def _serial(duration: float, faults: Faults | None, tmp: Path, label: str) -> None:
    ctrl = fl.build("ofsmc_do", RIG.params, rig=RIG.hardware)
    steal, load = _steal(), os.getloadavg()[0]
    with RigEmulator(RIG, x0=(0.0, 0.05, 0.0, 0.0), lockstep=False, process=True, faults=faults) as emu:
        dev = SerialDevice(emu.port, k_t=RIG.hardware.K_t, torque_limit=RIG.hardware.torque_limit)
        log = tmp / f"{label}.csv"
        res = run_loop(dev, ctrl, duration=duration, safety=SafetyConfig(RIG.hardware.torque_limit), log=log)
    _report(label, res, log, steal, load)


def _sim(duration: float, tmp: Path) -> None:
    ctrl = fl.build("ofsmc_do", RIG.params, rig=RIG.hardware)
    dev = SimDevice(RIG, x0=(0.0, 0.05, 0.0, 0.0), lockstep=False)
    steal, load = _steal(), os.getloadavg()[0]
    log = tmp / "sim.csv"
    res = run_loop(dev, ctrl, duration=duration, safety=SafetyConfig(RIG.hardware.torque_limit), log=log)
    _report("simulated rig, real time", res, log, steal, load)


def _hog() -> subprocess.Popen:
    """One CPU-bound process (a busy loop), on any CPU, at the default priority."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def main() -> None:
    args = [a for a in sys.argv[1:] if a != "--hog"]
    duration = float(args[0]) if args else 30.0
    hog = _hog() if "--hog" in sys.argv else None
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}, "
        f"Python {platform.python_version()}; 1 kHz, {duration:g} s each, OFSMC/DO on the paper rig, log on"
        f"{'; one CPU-bound process beside' if hog else ''}"
    )
    try:
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            _serial(duration, None, tmp, "serial rig via emulator on a pty")
            _serial(duration, Faults(corrupt_every=7), tmp, "serial rig, 1 frame in 7 corrupted")
            _sim(duration, tmp)
    finally:
        if hog:
            hog.kill()
            hog.wait()


if __name__ == "__main__":
    main()
