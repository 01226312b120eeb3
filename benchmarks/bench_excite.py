"""The designed excitations against the shipped kind of experiment, end to end on the simulated QUBE-Servo 3
(issue 29, item 6).

Each design (:func:`furutalab.ident.design.design_excitation`, made on the ``qube-servo-3-identified`` preset,
not on the truth) is recorded on the simulated rig with the real-rig effects
(:func:`furutalab.ident.excitefit.simulate_excitation`: cable, end stops, back-EMF and inductance, friction,
2048-count encoder, current noise) and fitted (:func:`furutalab.ident.excitefit.fit_excitation`); the shipped
kind of experiment (free oscillation, cable return, 7 V pulse into the stop) is recorded on the same rig with
the same seeds and identified by the shipped pipeline (:func:`furutalab.ident.coverage.score_seed`). Printed
side by side per target quantity: the median 95 % half-widths (relative to the truth), their ratio, and how
many seeds' intervals cover the simulated truth. Then the expected half-widths of the design from sensitivities
alone (white sensor noise, :func:`furutalab.ident.design.expected_widths`) for comparison.

Run:  nice -n 10 .venv/bin/python benchmarks/bench_excite.py [N_SEEDS] [WORKERS]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from furutalab.ident.design import design_excitation, expected_widths
from furutalab.ident.excitefit import compare_experiments, comparison_table
from furutalab.ident.synthetic import coverage_truth
from furutalab.plant.rig import Rig


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    workers = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    base = Rig.preset("qube-servo-3-identified")
    designs = [design_excitation(base, t) for t in ("arm", "motor")]
    for exc in designs:
        on = exc.amplitudes > 1e-6
        lines = ", ".join(f"{f:.3g} Hz {a:.2g} V" for f, a in zip(exc.freqs[on], exc.amplitudes[on], strict=True))
        print(f"{exc.target}: {exc.volts.size * exc.dt:.3f} s, peak {np.max(np.abs(exc.volts)):.3g} V; lines {lines}")
    t0 = time.perf_counter()
    res = compare_experiments(designs, range(n), workers=workers)
    took = time.perf_counter() - t0
    print(f"\nend to end over {n} seeds (95 % half-widths relative to the truth, medians; {took:.0f} s):")
    print(comparison_table(res))
    truth = coverage_truth()
    for exc in designs:
        w = expected_widths(truth, exc.volts, exc.dt, exc.target)
        print(
            f"  {exc.target} expected from sensitivities (white noise): "
            + ", ".join(f"{k} {100 * v:.3g} %" for k, v in w.items())
        )


if __name__ == "__main__":
    main()
