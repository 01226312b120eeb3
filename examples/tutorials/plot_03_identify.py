"""
Identify a rig from recordings
==============================

Two ways to get a model's parameters from measurements (:doc:`/identification`):

1. the **signal compression** method on the arm: a time-stretched pulse (TSP) is played into the motor, the
   recorded response is compressed into a frequency response, and ``J_arm`` and ``c`` are fitted to it.
   Here the "hardware" is a simulated rig whose true values we know, so the estimates can be checked;
2. a **real recording**: the free oscillation of a Quanser QUBE-Servo 3 pendulum shipped with furutalab,
   fitted by output error through the simulated rig, then replayed.
"""

# %%
# An excitation, and a recording of it
# ------------------------------------
# :func:`furutalab.ident.tsp` makes a band-limited TSP, flat from 0.2 to 10 Hz, repeated for several periods.
# :func:`furutalab.ident.run_tsp` plays it on a rig with the pendulum removed and returns a
# :class:`~furutalab.ident.Recording` (commands and encoder angles), exactly what a logger on real hardware
# would write; we save it as CSV and read it back, as you would with your own file.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import furutalab as fl
from furutalab import ident
from furutalab.data import qube_servo_3
from furutalab.ident.quarc import read_quarc
from furutalab.ident.realfits import fit_pendulum
from furutalab.ident.replay import replay

rig = fl.Rig.preset("paper-rig")
exc = ident.tsp(n=4096, periods=4, peak=1.0, kind="log")
rec = ident.run_tsp(rig, exc, bias=0.4, seed=1)  # a bias torque keeps the arm turning one way
with tempfile.TemporaryDirectory() as tmp:
    path = ident.write_recording(Path(tmp) / "tsp.csv", rec)
    print("\n".join(path.read_text().splitlines()[:9]))
    rec = ident.read_recording(path)

fig, axes = plt.subplots(2, 1, figsize=(7, 4.5), sharex=True, layout="constrained")
axes[0].plot(rec.t, rec.u, lw=0.5)
axes[0].set_ylabel("torque u [N m]")
axes[1].plot(rec.t, rec.theta)
axes[1].set_ylabel("arm theta [rad]")
axes[1].set_xlabel("t [s]")
fig.suptitle("a logarithmic TSP with a bias torque, and the arm's response")

# %%
# Compression and the fit
# -----------------------
# :func:`furutalab.ident.identify_frf` compresses the recording (drops the first period, averages the others,
# divides spectra on the excited bins) and fits ``1/(J s^2 + c s)``, sampled exactly and with the rig's
# actuator lag and delay from the recording's metadata. Each :class:`~furutalab.ident.Estimate` carries a
# 95 % interval.
p = rig.params
J, c, frf = ident.identify_frf(rec, true=(p.J_arm, p.c))
for e in (J, c):
    lo, hi = e.ci95
    print(
        f"{e.name:6s} {e.value:.5g}  95 % [{lo:.5g}, {hi:.5g}]  true {e.true:.5g}  "
        f"({100 * (e.value / e.true - 1):+.2f} %)"
    )

model = ident.arm_model(
    J.value, c.value, frf.f, frf.dt, lag=rec.meta["actuator_lag_s"], delay=int(rec.meta["delay_samples"])
)
fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True, layout="constrained")
axes[0].loglog(frf.f, np.abs(frf.G), ".", ms=3, label="compressed FRF")
axes[0].loglog(frf.f, np.abs(model), label="fitted model")
axes[0].set_ylabel("|theta/u| [rad/(N m)]")
axes[0].legend()
axes[1].semilogx(frf.f, np.degrees(np.unwrap(np.angle(frf.G))), ".", ms=3)
axes[1].semilogx(frf.f, np.degrees(np.unwrap(np.angle(model))))
axes[1].set_ylabel("phase [deg]")
axes[1].set_xlabel("f [Hz]")
fig.suptitle("the arm's frequency response and the fit")

# %%
# A real QUBE-Servo 3: the free oscillation
# -----------------------------------------
# :func:`furutalab.data.qube_servo_3` gives the shipped recordings (QUARC CSV files);
# :func:`furutalab.ident.quarc.read_quarc` reads them, checking the angle unit against the encoder's steps.
# :func:`furutalab.ident.realfits.fit_pendulum` fits ``J_pen`` and the bearing friction by output error
# through the simulated rig (arm held), starting from the datasheet preset.
free = read_quarc(qube_servo_3("free-oscillation"), "free-oscillation")
base = fl.Rig.preset("qube-servo-3")
fit = fit_pendulum(free, base, friction="viscous")
for name, e in fit.estimates().items():
    if name in ("J_pen", "b_p"):
        print(
            f"{name:6s} {e.value:.4g}  95 % [{e.ci95[0]:.4g}, {e.ci95[1]:.4g}]  "
            f"(datasheet {getattr(base.params, name):.4g})"
        )

# %%
# Replay: the recording against the datasheet rig and the fitted one
# ------------------------------------------------------------------
# :func:`furutalab.ident.replay.replay` simulates the experiment from the recorded start and scores it
# (100 % is a perfect fit, 0 % no better than the mean).
v = fit.values()
fitted = fl.Rig(base.params.replace(J_pen=v["J_pen"], b_p=v["b_p"]), base.hardware)
fig, ax = plt.subplots(figsize=(7, 3.2), layout="constrained")
for name, r in (
    ("datasheet", replay(free, base, rig_name="datasheet")),
    ("fitted", replay(free, fitted, rig_name="fitted")),
):
    if name == "datasheet":
        ax.plot(r.t, r.recorded["alpha"], "k", lw=1.5, label="recorded")
    ax.plot(r.t, r.simulated["alpha"], lw=0.9, label=f"{name}: fit {r.fit['alpha']:.0f} %")
    print(r.summary())
ax.set_xlim(r.t[0], r.t[0] + 6)
ax.set_xlabel("t [s]")
ax.set_ylabel("pendulum alpha [rad]")
ax.legend()
ax.set_title("QUBE-Servo 3, free oscillation (first 6 s)")
