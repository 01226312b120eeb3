"""Analyses of a campaign: success rates with Wilson intervals, regions of attraction, the uncertainty radius,
and a worst-case search (docs/campaigns.md, "Analyses")."""

from __future__ import annotations

import copy
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from furutalab.campaign.spec import PARAMS, parse_spec

__all__ = ["wilson", "success_rates", "roa_map", "plot_roa", "uncertainty_radius", "worst_case"]


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (95 % for z = 1.96).

    Examples
    --------
    >>> lo, hi = wilson(99, 100)
    >>> round(lo, 4), round(hi, 4)
    (0.9455, 0.9982)
    """
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (mid - half, mid + half)


def success_rates(res: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Per controller: runs, caught, the rate and its Wilson 95 % interval, and the falls."""
    out = {}
    for c in sorted(set(res["controller"])):
        w = res["controller"] == c
        n, k = int(w.sum()), int(res["caught"][w].sum())
        lo, hi = wilson(k, n)
        out[str(c)] = {"runs": n, "caught": k, "rate": k / n, "ci_lo": lo, "ci_hi": hi,
                       "fell": int((res["status"][w] == "fell").sum())}  # fmt: skip
    return out


def roa_map(res: dict[str, np.ndarray], controller: str, x: str = "phi0", y: str = "phi_dot0") -> tuple[Any, ...]:
    """The caught/fell grid of one controller over two gridded start states: (xs, ys, caught[ny, nx])."""
    w = res["controller"] == controller
    xs, ys = np.unique(res[x][w]), np.unique(res[y][w])
    grid = np.full((ys.size, xs.size), np.nan)
    ix = np.searchsorted(xs, res[x][w])
    iy = np.searchsorted(ys, res[y][w])
    grid[iy, ix] = res["caught"][w].astype(float)
    return xs, ys, grid


def plot_roa(
    res: dict[str, np.ndarray], path: str | Path, *, x: str = "phi0", y: str = "phi_dot0", title: str = ""
) -> Path:
    """One panel per controller: caught (green) and fell (grey) starts, the boundary drawn at 0.5."""
    from furutalab.viz.plots import new_figure, save_figure

    ctrls = sorted(set(res["controller"]))
    fig, axes = new_figure(1, len(ctrls), (4.2 * len(ctrls), 3.8), squeeze=False)
    for ax, c in zip(axes[0], ctrls, strict=True):
        xs, ys, g = roa_map(res, c, x, y)
        ax.pcolormesh(xs, ys, g, cmap="Greens", vmin=-0.3, vmax=1.0, shading="nearest")
        if xs.size > 1 and ys.size > 1:
            ax.contour(xs, ys, g, levels=[0.5], colors="k", linewidths=1.2)
        ax.set_title(f"{c}: {np.nanmean(g) * 100:.0f} % caught")
        ax.set_xlabel(x.replace("0", "(0)"))
        ax.set_ylabel(y.replace("0", "(0)"))
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def _rate_at(spec_data: dict[str, Any], label: str, r: float, samples: int) -> float:
    from furutalab.campaign.run import load_results, run_campaign

    d = copy.deepcopy(spec_data)
    d["controllers"] = [
        c for c in d["controllers"] if (c if isinstance(c, str) else c.get("label", c["name"])) == label
    ]
    d["uncertainty"] = {k: {"relative": r} for k in PARAMS if k != "b_p"}
    d["samples"] = samples
    d["name"] = f"radius-{label}-{r:.4f}"
    with tempfile.TemporaryDirectory() as tmp:
        run_campaign(parse_spec(d), tmp, progress=False)
        res = load_results(tmp)
    return float(res["caught"].mean())


def uncertainty_radius(
    spec_data: dict[str, Any], label: str, *, target: float = 0.99, samples: int = 300, tol: float = 0.01
) -> float:
    """The largest uniform +-r on every parameter at which ``label`` still catches >= ``target`` of the runs,
    by bisection on r over small campaigns (``samples`` plants each, the spec's start and run length)."""
    lo, hi = 0.0, 0.8
    if _rate_at(spec_data, label, hi, samples) >= target:
        return hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if _rate_at(spec_data, label, mid, samples) >= target:
            lo = mid
        else:
            hi = mid
    return lo


def worst_case(
    spec_data: dict[str, Any], label: str, *, seed: int = 0, maxiter: int = 15, popsize: int = 8
) -> dict[str, Any]:
    """Search the spec's uncertainty box for the plant that breaks ``label`` worst:
    :func:`scipy.optimize.differential_evolution` maximising the cost (1 + time fallen early for a fall,
    otherwise phi's peak-to-peak), seeded and reproducible. Returns the breaking plant's errors and cost."""
    import json

    from scipy.optimize import differential_evolution

    from furutalab.campaign.run import _controller, _scenario
    from furutalab.campaign.spec import group_values
    from furutalab.plant.params import PendulumParams
    from furutalab.sim.metrics import wrap_angle
    from furutalab.sim.simulate import simulate

    spec = parse_spec(spec_data)
    idx = [c["label"] for c in spec.controllers].index(label)
    ctrl = _controller(json.dumps(spec_data, sort_keys=True), idx)
    names = [k for k, v in spec.uncertainty.items() if "relative" in v]
    bounds = [(-spec.uncertainty[k]["relative"], spec.uncertainty[k]["relative"]) for k in names]
    sc = _scenario(spec, group_values(spec)[0])
    x0 = tuple(float(spec.initial.get(s, 0.0)) if not isinstance(spec.initial.get(s, 0.0), dict) else 0.0
               for s in ("theta", "phi", "theta_dot", "phi_dot"))  # fmt: skip
    base = PendulumParams.preset("paper")

    def cost(e: np.ndarray) -> float:
        p = base.replace(**{k: getattr(base, k) * (1 + v) for k, v in zip(names, e, strict=True)})
        r = simulate(p, ctrl, sc.replace(x0=x0))
        if r.status != "ok":
            return 1.0 + 1.0
        phi = wrap_angle(r.x[:, 1])
        return float(np.ptp(phi))

    res = differential_evolution(lambda e: -cost(e), bounds, seed=seed, maxiter=maxiter, popsize=popsize, tol=1e-6,
                                 polish=False)  # fmt: skip
    return {"controller": label, "errors": dict(zip(names, map(float, res.x), strict=True)), "cost": -float(res.fun),
            "fell": -float(res.fun) >= 2.0, "evaluations": int(res.nfev)}  # fmt: skip
