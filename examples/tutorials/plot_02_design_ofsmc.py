"""
Design OFSMC/DO for your own system
===================================

:func:`furutalab.ofsmc.design` takes **any** linear triple ``(A, B, C)`` that meets the method's assumptions
(:doc:`/ofsmc`): ``rank C B = m``, minimum phase, controllable. This tutorial designs one for a small
system of its own, checks the design's certificates, runs the controller, and then does the same for a
pendulum whose parameters are not Table 1's, with the disturbance observer (:doc:`/dob`) added.
"""

# %%
# A system of your own
# --------------------
# Two carts coupled by a spring, with a force on the first. Measured by their positions alone they would
# have ``C B = 0`` (relative degree two from the force to a position, the pendulum's case below); here the
# sensors are the first cart's *speed* (a tachometer) and the second cart's position, which makes
# ``rank C B = 1``. States ``[x1, x2, v1, v2]``, outputs ``[v1, x2]``.
import matplotlib.pyplot as plt
import numpy as np
from scipy.linalg import expm

import furutalab as fl

k, c, m1, m2 = 4.0, 0.2, 1.0, 0.5
A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-k / m1, k / m1, -c / m1, 0], [k / m2, -k / m2, 0, -c / m2]])
B = np.array([[0.0], [0.0], [1 / m1], [0.0]])
C = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
print("C B =", (C @ B).ravel(), " invariant zeros:", fl.ofsmc.invariant_zeros(A, B, C))

# %%
# The design
# ----------
# With ``n = 4, m = 1, p = 2`` and ``r`` invariant zeros, the designer asks for ``n - m - r`` sliding poles
# and ``q = n - p - r`` compensator poles (the compensator is a reduced-order observer of what is not
# measured). ``rho`` is the unit-vector gain, in units of the input (N here).
r = fl.ofsmc.invariant_zeros(A, B, C).size
design = fl.ofsmc.design(
    A,
    B,
    C,
    sliding_poles=[-1.5 + 1j, -1.5 - 1j, -2.0][: 4 - 1 - r],
    compensator_poles=[-6.0, -7.0][: 4 - 2 - r],
    rho=2.0,
    delta=5e-3,
)
print(f"n={design.n} m={design.m} p={design.p} r={design.r} q={design.q}")

# %%
# Certificates
# ------------
# The design computes the eigenvalues of the sliding motion and of the linear closed loop independently
# from the original-coordinate matrices and stores, for each requested eigenvalue, the residual
# ``sigma_min(M - lambda I) / ||M||``: near machine precision when the eigenvalue is really there. We check
# one of them again ourselves from :meth:`~furutalab.control.ofsmc.OFSMCDesign.closed_loop_matrix`.
print(f"largest sliding residual:     {design.sliding_residuals.max():.1e}")
print(f"largest closed-loop residual: {design.closed_loop_residuals.max():.1e}")
A_cl = design.closed_loop_matrix()
got = np.sort_complex(np.linalg.eigvals(A_cl))
print("closed-loop eigenvalues:", np.round(got, 3))
assert np.all(got.real < 0), "the linear closed loop must be stable"
assert design.closed_loop_residuals.max() < 1e-8

# %%
# Running the controller
# ----------------------
# :func:`furutalab.build_ofsmc` discretises the compensator and compiles the law into a controller block;
# ``extension=False`` because this system needs no integrator in front of its input. Its ``step(t, y)``
# is the same compiled code that the engine runs, so a plain loop can drive any plant. Here the plant is
# the exact ZOH discretisation of ``(A, B)`` at 1 ms, with a matched disturbance, a 0.3 N force from
# t = 4 s. The sliding mode rejects it (the invariance property) up to a small offset: the smoothed unit
# vector (``delta > 0``, Eq. 29) leaves ``s`` of the order of ``delta xi / rho``, and the offset shrinks with
# ``delta``.
dt = 1e-3
ctrl = fl.build_ofsmc(design, dt=dt, torque_limit=5.0, extension=False, velocity_index=None)
M = expm(np.block([[A, B], [np.zeros((1, 5))]]) * dt)
Ad, Bd = M[:4, :4], M[:4, 4:]
x = np.array([0.3, -0.2, 0.0, 0.0])
ctrl.reset()
t = np.arange(0.0, 10.0, dt)
X, U = np.empty((t.size, 4)), np.empty(t.size)
for i, ti in enumerate(t):
    u = float(np.ravel(ctrl.step(ti, C @ x))[0])
    xi = 0.3 if ti >= 4.0 else 0.0
    X[i], U[i] = x, u
    x = Ad @ x + (Bd * (u + xi)).ravel()

fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True, layout="constrained")
axes[0].plot(t, X[:, 0], label="x1")
axes[0].plot(t, X[:, 1], label="x2")
axes[0].set_ylabel("position [m]")
axes[0].legend()
axes[1].plot(t, U, lw=0.8)
axes[1].set_ylabel("force u [N]")
axes[1].set_xlabel("t [s]")
fig.suptitle("OFSMC of two coupled carts; a 0.3 N matched disturbance from t = 4 s")
print("positions at 10 s:", np.round(X[-1, :2], 4), f" mean force over the last second: {U[t > 9].mean():.3f} N")

# %%
# Your own pendulum
# -----------------
# With the encoder angles as outputs a pendulum has ``C B = 0``: the design refuses it, naming the
# assumption that failed.
p = fl.PendulumParams.preset("paper").replace(m=0.095, l=0.13, R=0.085, J_arm=5.7e-3, J_pen=1.4e-4, c=0.02)
lin = fl.linearize(p)
try:
    fl.ofsmc.design(lin.A, lin.B, lin.C, sliding_poles=[-3.0, -4.0, -5.0])
except fl.DesignError as e:
    print("DesignError:", e)

# %%
# :func:`furutalab.ofsmc.extend_with_integrator` puts a software integrator ``zeta' = v`` in front of the
# motor and measures it: the extended triple has ``n = 5, m = 1, p = 3`` and ``rank C B = 1``. The four
# sliding poles are the pendulum's closed loop on the surface; here the poles of an LQ design for this
# plant (:func:`furutalab.lq.design`), as :func:`furutalab.ofsmc.design_pendulum` uses by default.
Aa, Ba, Ca = fl.ofsmc.extend_with_integrator(lin.A, lin.B, lin.C)
poles = fl.lq.design(lin, np.diag([5.0, 20.0, 0.05, 0.05]), 10.0).poles
w = np.abs(poles).max()
mine = fl.ofsmc.design(
    Aa, Ba, Ca, sliding_poles=poles, compensator_poles=[-3.0 * w, -3.6 * w], rho=5.0, delta=1e-3
)
print("sliding poles:", np.round(np.sort_complex(mine.sliding_poles), 2))
print(f"certificates: {mine.sliding_residuals.max():.1e} {mine.closed_loop_residuals.max():.1e}")

# %%
# The disturbance observer for the same parameters (:func:`furutalab.dob.design`, the paper's Q filter
# by default), and the two controllers built and simulated with a constant 0.02 N m torque on the arm.
dob = fl.dob.design(p)
ofsmc = fl.build_ofsmc(mine, torque_limit=1.0, name="ofsmc")
ofsmc_do = fl.build_ofsmc(mine, torque_limit=1.0, dob=dob, name="ofsmc_do")
sc = fl.Scenario(
    x0=(0.0, 0.15, 0.0, 0.0),
    t_final=6.0,
    torque_limit=1.0,
    disturbances=(fl.Step(axis="arm", t_start=2.0, amplitude=0.02),),
)
fig, ax = plt.subplots(figsize=(7, 3), layout="constrained")
for ctrl in (ofsmc, ofsmc_do):
    res = fl.simulate(p, ctrl, sc)
    ax.plot(res.t, res.x[:, 0], label=f"{ctrl.name}: theta")
    ax.plot(res.t, res.x[:, 1], ls="--", label=f"{ctrl.name}: phi")
    print(f"{ctrl.name:9s} {res.status}: arm at 6 s {res.x[-1, 0]:+.3f} rad")
ax.set_xlabel("t [s]")
ax.set_ylabel("[rad]")
ax.legend(ncol=2)
ax.set_title("your pendulum: 0.02 N m on the arm from t = 2 s")
