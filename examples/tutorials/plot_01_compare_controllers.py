"""
Simulate and compare controllers
================================

The three controllers of the paper, on the Table 1 model and on a simulated rig, with a tap on the pendulum:

* ``lq``: the LQ state feedback (on the nominal plant it is fed the true state, a baseline);
* ``ofsmc``: output-feedback sliding-mode control on the two encoder angles only (:doc:`/ofsmc`);
* ``ofsmc_do``: the same plus the disturbance observer (:doc:`/dob`).

Everything here goes through :func:`furutalab.build` and :func:`furutalab.simulate`.
"""

# %%
# The plant and the controllers
# -----------------------------
# :meth:`furutalab.PendulumParams.preset` holds Table 1; :func:`furutalab.build` designs a named controller
# with its default tuning for those parameters and returns a compiled block the engine runs.
import matplotlib.pyplot as plt
import numpy as np

import furutalab as fl

p = fl.PendulumParams.preset("paper")
names = ["lq", "ofsmc", "ofsmc_do"]
controllers = {name: fl.build(name, p) for name in names}
print("open-loop poles of Eq. (2):", np.round(np.sort(np.linalg.eigvals(fl.linearize(p).A).real), 3))

# %%
# Release from 0.37 rad, then a tap
# ---------------------------------
# A :class:`furutalab.Scenario` holds what to simulate: the start, the duration, the 1 ms control period,
# the actuator's limit and disturbances. Here the pendulum starts 0.37 rad (21 degrees) from upright and,
# once caught, gets a 20 ms half-sine tap (:class:`furutalab.Tap`) of 4 mN m s at t = 3 s.
tap = fl.Tap(axis="pendulum", t_start=3.0, impulse=4e-3, width=0.02)
scenario = fl.Scenario(x0=(0.0, 0.37, 0.0, 0.0), t_final=6.0, disturbances=(tap,))
results = {name: fl.simulate(p, ctrl, scenario) for name, ctrl in controllers.items()}

for name, res in results.items():
    m = res.metrics()
    print(
        f"{name:9s} {res.status:4s}  IAE of phi {m['phi_iae_rad_s']:.3f} rad s, "
        f"max |theta| {m['theta_max_abs_rad']:.2f} rad, "
        f"peak |u| {m['u_peak_nm']:.2f} N m"
    )

# %%
# :meth:`furutalab.SimResult.metrics` gives the usual figures of a run (settling, overshoot, IAE, peaks).
# The time series are arrays on the result: ``t``, the state ``x`` (columns theta, phi, theta_dot, phi_dot),
# the measurement ``y`` and the torque ``u``.
fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True, layout="constrained")
for name, res in results.items():
    axes[0].plot(res.t, res.x[:, 1], label=name)
    axes[1].plot(res.t, res.x[:, 0], label=name)
    axes[2].plot(res.t, res.u, label=name, lw=0.8)
axes[0].set_ylabel("pendulum phi [rad]")
axes[1].set_ylabel("arm theta [rad]")
axes[2].set_ylabel("torque u [N m]")
axes[2].set_xlabel("t [s]")
axes[0].axvline(tap.t_start, color="k", lw=0.5, ls=":")
axes[0].legend()
fig.suptitle("Table 1 plant: release from 0.37 rad, tap at 3 s")

# %%
# A constant disturbance: what the observer is for
# ------------------------------------------------
# A constant torque on the arm (:class:`furutalab.Step`, 0.1 N m from t = 1 s, a Coulomb-like offset). The
# sliding-mode controller keeps the pendulum up but the arm drifts to a new equilibrium; the disturbance
# observer estimates the torque and cancels it, so the arm comes back.
step = fl.Step(axis="arm", t_start=1.0, amplitude=0.1)
sc_step = fl.Scenario(x0=(0.0, 0.1, 0.0, 0.0), t_final=6.0, disturbances=(step,))
fig, ax = plt.subplots(figsize=(7, 3), layout="constrained")
for name in ("ofsmc", "ofsmc_do"):
    res = fl.simulate(p, controllers[name], sc_step)
    ax.plot(res.t, res.x[:, 0], label=name)
    print(f"{name:9s} arm angle at 6 s: {res.x[-1, 0]:+.3f} rad")
ax.set_xlabel("t [s]")
ax.set_ylabel("arm theta [rad]")
ax.legend()
ax.set_title("0.1 N m step on the arm from t = 1 s")

# %%
# On a simulated rig
# ------------------
# A :class:`furutalab.Rig` adds what a real bench has: encoder quantisation, a sensor filter, a one-sample
# computation delay, the motor's lag and limits, friction (:doc:`/rig`). The controllers are built for the
# rig (``rig=``), so they know about its delay and filter. Rig runs integrate with smaller sub-steps.
# The first rig simulation of a controller compiles its kernels (cached on disk afterwards).
rig = fl.Rig.preset("paper-rig")
sc_rig = fl.Scenario(
    x0=(0.0, 0.1, 0.0, 0.0), t_final=4.0, substeps=10, disturbances=(fl.Tap("pendulum", 2.0, 2e-3),)
)
fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True, layout="constrained")
for name in ("lq", "ofsmc_do"):
    res = fl.simulate(rig, fl.build(name, rig.params, rig=rig), sc_rig)
    print(
        f"{name:9s} on the rig: {res.status}, phi peak-to-peak after the tap "
        f"{np.ptp(res.x[res.t > 2.0, 1]):.3f} rad"
    )
    axes[0].plot(res.t, res.x[:, 1], label=name)
    axes[1].plot(res.t, res.u, label=name, lw=0.6)
axes[0].set_ylabel("phi [rad]")
axes[1].set_ylabel("u [N m]")
axes[1].set_xlabel("t [s]")
axes[0].legend()
fig.suptitle("paper-rig: release from 0.1 rad, tap at 2 s")

# %%
# Next: design OFSMC/DO for a system of your own (:doc:`plot_02_design_ofsmc`), or a campaign over many
# starts and plants (:doc:`plot_04_campaign`).
