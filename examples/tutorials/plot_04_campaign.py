"""
A robustness campaign
=====================

"Robust" is a claim about many runs: where each controller catches the pendulum, and how much parameter
error it survives. A campaign (:doc:`/campaigns`) is a spec of controllers, start states, parameter
uncertainty and disturbances, expanded into runs that go through the compiled batch engine in chunks and are
stored as Parquet files. This tutorial runs two small ones through :mod:`furutalab.campaign`'s functions,
the same that ``furutalab campaign spec.toml --out DIR`` calls.
"""

# %%
# A region-of-attraction map
# --------------------------
# A spec is a dict (what a TOML file parses to). This one releases the pendulum from a 13 x 13 grid of
# ``(phi(0), phi_dot(0))`` with the arm at rest, for 2 s, with three controllers: 507 runs.
# :func:`~furutalab.campaign.spec.parse_spec` validates it; each problem would be reported on one line.
import tempfile

import matplotlib.pyplot as plt
import numpy as np

from furutalab.campaign.analysis import roa_map, success_rates
from furutalab.campaign.run import load_results, run_campaign
from furutalab.campaign.spec import expand, parse_spec

roa = {
    "name": "roa-tutorial",
    "plant": "nominal",
    "t_final": 2.0,
    "controllers": ["lq", "ofsmc", "ofsmc_do"],
    "initial": {"phi": {"grid": [-1.2, 1.2, 13]}, "phi_dot": {"grid": [-6.0, 6.0, 13]}},
}
spec = parse_spec(roa)
print("runs:", expand(spec).n)

# %%
# :func:`~furutalab.campaign.run.run_campaign` writes ``DIR/chunks/chunk-NNNNN.parquet`` atomically, one per
# chunk (a killed campaign resumes with ``resume=True``), and
# :func:`~furutalab.campaign.run.load_results` reads them back as columns.
with tempfile.TemporaryDirectory() as out:
    print(run_campaign(spec, out, progress=False))
    res = load_results(out)
print("columns:", sorted(res)[:12], "...")

fig, axes = plt.subplots(1, 3, figsize=(10, 3.4), sharey=True, layout="constrained")
for ax, name in zip(axes, ["lq", "ofsmc", "ofsmc_do"], strict=True):
    xs, ys, caught, _runs = roa_map(res, name)  # the caught rate per start cell, and the runs in each
    ax.pcolormesh(xs, ys, caught, cmap="Greens", vmin=-0.3, vmax=1.0, shading="nearest")
    ax.contour(xs, ys, caught, levels=[0.5], colors="k", linewidths=1.0)
    ax.set_title(f"{name}: {100 * np.nanmean(caught):.0f} % caught")
    ax.set_xlabel("phi(0) [rad]")
axes[0].set_ylabel("phi_dot(0) [rad/s]")
fig.suptitle("where each controller catches the pendulum (green), Table 1 plant, 4 N m")

# %%
# Parameter uncertainty
# ---------------------
# Now one start, ``phi(0) = 0.5 rad``, and 150 plants whose inertias, mass, length and friction are drawn uniformly
# within +-50 % of Table 1 (the controllers are designed for Table 1). A run is *caught* when it ends near
# upright and at rest without falling; :func:`~furutalab.campaign.analysis.success_rates` gives the rate with a
# Wilson 95 % interval.
sweep = {
    "name": "uncertainty-tutorial",
    "plant": "nominal",
    "t_final": 3.0,
    "samples": 150,
    "seed": 1,
    "controllers": ["lq", "ofsmc", "ofsmc_do"],
    "initial": {"phi": 0.5},
    "uncertainty": {k: {"relative": 0.5} for k in ("J_arm", "J_pen", "m", "l", "c")},
}
with tempfile.TemporaryDirectory() as out:
    run_campaign(parse_spec(sweep), out, progress=False)
    res2 = load_results(out)
rates = success_rates(res2)
# On the nominal plant ``lq`` is fed the true state (a baseline no encoder-only controller can match), while
# ``ofsmc`` and ``ofsmc_do`` see only the two angles and estimate the rates with their compensator, designed
# for Table 1: with +-50 % errors their estimates are off too.
for name, r in rates.items():
    print(
        f"{name:9s} caught {r['caught']:3d}/{r['runs']}  rate {r['rate']:.3f}  "
        f"95 % [{r['ci_lo']:.3f}, {r['ci_hi']:.3f}]"
    )

fig, ax = plt.subplots(figsize=(6, 3), layout="constrained")
names = list(rates)
mid = np.array([rates[n]["rate"] for n in names])
err = np.array(
    [[rates[n]["rate"] - rates[n]["ci_lo"], rates[n]["ci_hi"] - rates[n]["rate"]] for n in names]
).T
ax.errorbar(names, mid, yerr=err, fmt="o", capsize=4)
ax.set_ylim(0, 1.05)
ax.set_ylabel("caught (Wilson 95 %)")
ax.set_title("150 plants within +-50 % of Table 1, phi(0) = 0.5 rad")
