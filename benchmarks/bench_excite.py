"""The D-optimal excitation against the shipped pulse, on the simulated QUBE-Servo 3 (issue 29, item 6).

For each target the designed multisine (:func:`furutalab.ident.design.design_excitation`, the shipped pulse's
duration and sample time) and the shipped 7 V pulse are both played on the simulated rig
(:func:`furutalab.ident.synthetic.coverage_truth`), and the 95 % half-widths that a fit of the target's
combinations would get are computed the same way for both (:func:`furutalab.ident.design.expected_widths`:
finite-difference sensitivities of the simulated channels, white sensor noise). The pulse is scored twice: over
its flight (what the identification fits for ``E``) and over the whole recording (the impact and the swings
after it included, with the stop taken as known: a bound that favours the pulse). Prints the widths and the
ratios shipped / designed.

Run:  nice -n 10 .venv/bin/python benchmarks/bench_excite.py
"""

from __future__ import annotations

import numpy as np

from furutalab.data import qube_servo_3
from furutalab.ident.design import design_excitation, expected_widths
from furutalab.ident.pulsefits import flight_window
from furutalab.ident.quarc import read_quarc
from furutalab.ident.synthetic import coverage_truth


def main() -> None:
    rig = coverage_truth()
    pulse = read_quarc(qube_servo_3("voltage-pulse"), "voltage-pulse")
    fw = flight_window(pulse)[0]
    print(f"expected 95 % half-widths (relative), {pulse.t.size} samples at {pulse.dt:g} s each signal")
    print(
        f"  {'target':7s} {'parameter':9s} {'designed':>10s} {'pulse flight':>12s} {'pulse whole':>12s}"
        f" {'ratio flight':>12s} {'ratio whole':>12s}"
    )
    for target in ("arm", "motor"):
        exc = design_excitation(rig, target, duration=pulse.t.size * pulse.dt, dt=pulse.dt)
        d = expected_widths(rig, exc.volts, exc.dt, target)
        f = expected_widths(rig, pulse.data["Vm"], pulse.dt, target, window=(fw.i0, fw.i1))
        w = expected_widths(rig, pulse.data["Vm"], pulse.dt, target)
        for k in d:
            print(
                f"  {target:7s} {k:9s} {d[k]:10.3g} {f[k]:12.3g} {w[k]:12.3g} {f[k] / d[k]:12.3g} {w[k] / d[k]:12.3g}"
            )
        lines = ", ".join(f"{fi:.3g} Hz {a:.2g} V" for fi, a in zip(exc.freqs, exc.amplitudes, strict=True) if a > 1e-6)
        print(f"  {target}: peak {np.max(np.abs(exc.volts)):.3g} V; lines {lines}")


if __name__ == "__main__":
    main()
