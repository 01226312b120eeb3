"""Parameter estimation by the signal compression method (docs/identification.md), friction staircase and free
oscillation: identify a rig's Table 1 from recorded data.

* **Signal compression (Aoshima 1981).** A band-limited *time-stretched pulse* (TSP): flat magnitude on the
  band, quadratic (linear TSP) or logarithmic phase, so its energy is spread over a long period with a low
  crest factor. The periodic response is "compressed" back by dividing spectra, H(k) = Y(k)/X(k), on the
  excited bins, after synchronous averaging over periods. A constant bias torque keeps the arm turning one
  way, so Coulomb friction is a constant and drops out of the frequency response.
* **Fits.** J_arm and c: output-error least squares in frequency against the exact ZOH-sampled model
  ``1/(J s^2 + c s)`` times the known actuator lag (and computation delay), weighted by the FRF's standard
  errors. T_c and c: ``tau = T_c sgn(v) + c v`` from a velocity staircase. J_pen and b_p: a damped cosine fitted
  to the free oscillation of the hanging pendulum with the arm locked. Every fit reports its estimate, a 95 %
  confidence interval from the Jacobian at the solution, and its residuals.
"""

from __future__ import annotations

from furutalab.ident.compression import FRF, TSP, compress, tsp
from furutalab.ident.configs import arm_locked, arm_only
from furutalab.ident.experiments import (
    Identification,
    fit_pendulum_viscous,
    frf_from_recording,
    identify_frf,
    identify_rig,
    run_free_oscillation,
    run_staircase,
    run_tsp,
    staircase_from_recording,
)
from furutalab.ident.fits import Estimate, arm_model, fit_arm_frf, fit_staircase, identify_params
from furutalab.ident.recording import Recording, estimates_summary, read_recording, write_recording

__all__ = [
    "TSP",
    "tsp",
    "FRF",
    "compress",
    "Estimate",
    "arm_model",
    "fit_arm_frf",
    "fit_staircase",
    "fit_pendulum_viscous",
    "identify_params",
    "Recording",
    "write_recording",
    "read_recording",
    "estimates_summary",
    "arm_only",
    "arm_locked",
    "run_staircase",
    "staircase_from_recording",
    "run_tsp",
    "run_free_oscillation",
    "frf_from_recording",
    "Identification",
    "identify_frf",
    "identify_rig",
]
