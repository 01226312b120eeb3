"""Analyses of a campaign: success rates, regions of attraction, the uncertainty radius with a Clopper-Pearson
statement, and a worst-case search on the campaign's own problem (docs/campaigns.md, "Analyses")."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from furutalab.campaign.batch import metrics, run_seeds, simulate_runs
from furutalab.campaign.spec import PARAMS, STATES, Spec, group_values, parse_spec

__all__ = ["wilson", "clopper_pearson_lower", "success_rates", "roa_map", "plot_roa", "uncertainty_radius",
           "worst_case", "radius_starts", "run_cost", "lq_level_set"]  # fmt: skip


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (95 % for z = 1.96).

    Parameters
    ----------
    k : int
        Successes.
    n : int
        Trials.
    z : float, optional
        The normal quantile of the two-sided confidence (1.96: 95 %).

    Returns
    -------
    lo, hi : float
        The interval's bounds, within [0, 1] (both NaN for ``n = 0``).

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


def clopper_pearson_lower(k: int, n: int, confidence: float = 0.95) -> float:
    """The one-sided Clopper-Pearson lower bound of a success probability after ``k`` successes in ``n`` trials.

    It is the p below which ``k`` or more successes have probability ``1 - confidence``: the beta quantile
    ``Beta(k, n - k + 1)`` at ``1 - confidence`` (exact, not an approximation).

    Parameters
    ----------
    k : int
        Successes, in 0..n.
    n : int
        Trials.
    confidence : float, optional
        The one-sided confidence level, in (0, 1).

    Returns
    -------
    float
        The lower bound (0 for ``k = 0``).

    Examples
    --------
    >>> round(clopper_pearson_lower(300, 300), 5)  # no failure in 300: >= 0.99 with 95 % confidence
    0.99006
    >>> round(clopper_pearson_lower(299, 300), 4)
    0.9843
    """
    from scipy.stats import beta

    return 0.0 if k == 0 else float(beta.ppf(1.0 - confidence, k, n - k + 1))


def success_rates(res: dict[str, np.ndarray], *, random: bool = True) -> dict[str, dict[str, Any]]:
    """Per controller: runs, caught, fell, neither, the caught rate and (random runs only) its Wilson interval.

    A deterministic grid's rate is exact over the grid and gets no interval.

    Parameters
    ----------
    res : dict of str to ndarray
        Campaign results (:func:`furutalab.campaign.store.load_results`): at least the columns ``controller``,
        ``caught`` and ``outcome`` (or, for older results, ``status``).
    random : bool, optional
        Whether the runs are random draws (then the rate is an estimate and gets its 95 % Wilson interval).

    Returns
    -------
    dict of str to dict
        Controller label -> ``runs``, ``caught``, ``fell``, ``neither`` (counts), ``rate`` (caught / runs) and
        ``ci_lo``, ``ci_hi`` (the interval; NaN unless ``random``).

    Examples
    --------
    >>> import numpy as np
    >>> res = {"controller": np.array(["lq"] * 4), "caught": np.array([True, True, True, False]),
    ...        "outcome": np.array(["caught", "caught", "caught", "fell"])}
    >>> r = success_rates(res, random=False)["lq"]
    >>> r["runs"], r["caught"], r["fell"], r["neither"], r["rate"]
    (4, 3, 1, 0, 0.75)
    """
    out = {}
    outcome = res.get("outcome")
    for c in sorted(set(res["controller"])):
        w = res["controller"] == c
        n, k = int(w.sum()), int(res["caught"][w].sum())
        fell = int((outcome[w] == "fell").sum()) if outcome is not None else int((res["status"][w] != "ok").sum())
        lo, hi = wilson(k, n) if random else (float("nan"), float("nan"))
        out[str(c)] = {"runs": n, "caught": k, "fell": fell, "neither": n - k - fell, "rate": k / n,
                       "ci_lo": lo, "ci_hi": hi}  # fmt: skip
    return out


def roa_map(
    res: dict[str, np.ndarray], controller: str, x: str = "phi0", y: str = "phi_dot0"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The caught rate per cell of one controller over two gridded start states.

    Every run whose start falls in a cell counts (other states, groups and plants are aggregated).

    Parameters
    ----------
    res : dict of str to ndarray
        Campaign results (:func:`furutalab.campaign.store.load_results`).
    controller : str
        The controller's label.
    x, y : str, optional
        The start-state columns of the map's axes (``theta0``, ``phi0``, ``theta_dot0`` or ``phi_dot0``).

    Returns
    -------
    xs : ndarray, shape (nx,)
        The distinct values of ``x`` (sorted) [rad or rad/s].
    ys : ndarray, shape (ny,)
        Those of ``y``.
    rate : ndarray, shape (ny, nx)
        The caught fraction per cell (NaN for a cell without runs).
    runs : ndarray, shape (ny, nx)
        The number of runs per cell.

    Examples
    --------
    >>> import numpy as np
    >>> res = {"controller": np.array(["lq"] * 4), "phi0": np.array([0.1, 0.1, 0.2, 0.2]),
    ...        "phi_dot0": np.array([0.0, 0.0, 0.0, 1.0]), "caught": np.array([True, False, True, False])}
    >>> xs, ys, rate, runs = roa_map(res, "lq")
    >>> xs.tolist(), ys.tolist(), rate.tolist(), runs.tolist()
    ([0.1, 0.2], [0.0, 1.0], [[0.5, 1.0], [nan, 0.0]], [[2.0, 1.0], [0.0, 1.0]])
    """
    w = res["controller"] == controller
    xs, ys = np.unique(res[x][w]), np.unique(res[y][w])
    ix, iy = np.searchsorted(xs, res[x][w]), np.searchsorted(ys, res[y][w])
    runs = np.zeros((ys.size, xs.size))
    hits = np.zeros((ys.size, xs.size))
    np.add.at(runs, (iy, ix), 1.0)
    np.add.at(hits, (iy, ix), res["caught"][w].astype(float))
    with np.errstate(invalid="ignore", divide="ignore"):
        return xs, ys, np.where(runs > 0, hits / runs, np.nan), runs


_UNITS = {"theta0": "θ(0) [rad]", "phi0": "φ(0) [rad]", "theta_dot0": "θ'(0) [rad/s]", "phi_dot0": "φ'(0) [rad/s]"}


def plot_roa(
    res: dict[str, np.ndarray], path: str | Path, *, x: str = "phi0", y: str = "phi_dot0", title: str = "",
    level_sets: dict[str, tuple[np.ndarray, float]] | None = None,
) -> Path:  # fmt: skip
    """Plot the region of attraction: one panel per controller, the caught rate per start cell (:func:`roa_map`).

    Each panel shows the boundary at 0.5, a colour bar and, where given, the certified set ``{v' P2 v <= c}``
    dashed red.

    Parameters
    ----------
    res : dict of str to ndarray
        Campaign results (:func:`furutalab.campaign.store.load_results`).
    path : str or Path
        The image file (format from the suffix; written atomically).
    x, y : str, optional
        The start-state columns of the axes.
    title : str, optional
        The figure's title (none when empty).
    level_sets : dict, optional
        Controller label -> ``(P2, c)``: a 2x2 quadratic form in (x, y) and its level (:func:`lq_level_set`).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ParameterError
        ``path`` is a directory or its parent is a file.
    """
    from furutalab.viz.plots import new_figure, save_figure

    ctrls = sorted(set(res["controller"]))
    fig, axes = new_figure(1, len(ctrls), (4.6 * len(ctrls), 3.8), squeeze=False)
    for ax, c in zip(axes[0], ctrls, strict=True):
        xs, ys, g, runs = roa_map(res, c, x, y)
        mesh = ax.pcolormesh(xs, ys, g, cmap="viridis", vmin=0.0, vmax=1.0, shading="nearest")
        if xs.size > 1 and ys.size > 1:
            ax.contour(xs, ys, g, levels=[0.5], colors="w", linewidths=1.2)
        if level_sets and c in level_sets and xs.size > 1 and ys.size > 1:
            P2, lev = level_sets[c]
            X, Y = np.meshgrid(np.linspace(xs[0], xs[-1], 200), np.linspace(ys[0], ys[-1], 200))
            V = P2[0, 0] * X * X + 2 * P2[0, 1] * X * Y + P2[1, 1] * Y * Y
            ax.contour(X, Y, V, levels=[lev], colors="r", linestyles="--", linewidths=1.2)
        rate = float(np.nansum(g * runs) / runs.sum())
        ax.set_title(f"{c}: {rate * 100:.0f} % caught ({int(runs.sum())} runs)")
        ax.set_xlabel(_UNITS.get(x, x))
        ax.set_ylabel(_UNITS.get(y, y))
        fig.colorbar(mesh, ax=ax, label="caught rate per cell")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def lq_level_set(spec: Spec, index: int, axes: tuple[str, str]) -> tuple[np.ndarray, float] | None:
    """The LQ certificate of a controller entry where it applies, as its slice in the map's plane.

    On the linear plant (Eq. 2) without disturbances, an ``lq`` entry with a torque limit ``u`` has the invariant
    set ``{x' P x <= c}``, ``c = u^2 / (K P^-1 K')`` (P the Riccati solution), inside which the command never
    saturates and ``V = x' P x`` decreases (docs/campaigns.md, "Checked against theory").

    Parameters
    ----------
    spec : Spec
        The campaign.
    index : int
        The entry's index in ``spec.controllers``.
    axes : tuple of str
        The map's two states (names of :data:`furutalab.campaign.spec.STATES`;
        :func:`furutalab.campaign.report.map_axes`).

    Returns
    -------
    tuple of (ndarray, float) or None
        The 2x2 block of P on ``axes`` and c; None when the certificate does not apply (another plant or
        controller, disturbances, no saturation, or the other start states not 0).

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab.campaign.spec import parse_spec
    >>> spec = parse_spec({"controllers": ["lq", "ofsmc"], "plant": "linear",
    ...                    "initial": {"phi": {"grid": [-0.2, 0.2, 3]}, "phi_dot": {"grid": [-1.0, 1.0, 3]}}})
    >>> P2, c = lq_level_set(spec, 0, ("phi", "phi_dot"))
    >>> P2.shape, bool(c > 0), bool(np.all(np.linalg.eigvalsh(P2) > 0))
    ((2, 2), True, True)
    >>> lq_level_set(spec, 1, ("phi", "phi_dot")) is None  # no certificate for the sliding-mode controller
    True
    """
    c = spec.controllers[index]
    others = [s for s in STATES if s not in axes]
    if spec.plant != "linear" or c["name"] != "lq" or spec.disturbances or c.get("saturation", True) is False:
        return None
    if any(isinstance(spec.initial.get(s, 0.0), dict) or spec.initial.get(s, 0.0) != 0.0 for s in others):
        return None
    from furutalab.control.lq import default_weights, design
    from furutalab.plant.model import linearize
    from furutalab.plant.params import PendulumParams

    lim = float(c.get("torque_limit", 4.0))
    d = design(linearize(PendulumParams.preset("paper")), *default_weights(lim))
    sat = c.get("saturation", True)
    u = lim if sat is True else float(sat)
    K, P = d.K.ravel(), d.P
    ij = [STATES.index(a) for a in axes]
    return P[np.ix_(ij, ij)], u**2 / float(K @ np.linalg.solve(P, K))


def _index(spec: Spec, controller: int | str) -> int:
    labels = [c["label"] for c in spec.controllers]
    if isinstance(controller, str):
        if controller not in labels:
            from furutalab.errors import ParameterError

            raise ParameterError(f"controller {controller!r} is not in the spec; its entries are {labels}")
        return labels.index(controller)
    return int(controller)


def _range(v: Any) -> tuple[float, float] | None:
    """The [lo, hi] a start entry spans (None for a fixed number)."""
    if not isinstance(v, dict):
        return None
    kind, arg = next(iter(v.items()))
    vals = [arg[0], arg[1]] if kind in ("grid", "uniform") else arg
    return (float(min(vals)), float(max(vals))) if max(vals) > min(vals) else None


def radius_starts(spec: Spec) -> np.ndarray:
    """The fixed starts of the uncertainty-radius search (:func:`uncertainty_radius`).

    The spec's fixed states, and each state it grids or draws at the two points 3/8 and 5/8 along its range
    (+-0.3 rad for a [-1.2, 1.2] range); a product over such states.

    Parameters
    ----------
    spec : Spec
        The campaign.

    Returns
    -------
    ndarray, shape (2**m, 4)
        The starts in the order of :data:`furutalab.campaign.spec.STATES` [rad, rad, rad/s, rad/s], m the number
        of states the spec grids or draws.

    Examples
    --------
    >>> from furutalab.campaign.spec import parse_spec
    >>> spec = parse_spec({"controllers": ["lq"], "initial": {"phi": {"grid": [-1.2, 1.2, 9]}, "theta": 0.5}})
    >>> radius_starts(spec).round(6).tolist()
    [[0.5, -0.3, 0.0, 0.0], [0.5, 0.3, 0.0, 0.0]]
    """
    axes = []
    for s in STATES:
        v = spec.initial.get(s, 0.0)
        r = _range(v)
        if r is None:
            axes.append([float(v) if not isinstance(v, dict) else float(_first(v))])
        else:
            axes.append([r[0] + 0.375 * (r[1] - r[0]), r[0] + 0.625 * (r[1] - r[0])])
    import itertools

    return np.array(list(itertools.product(*axes)))


def _first(v: dict[str, Any]) -> float:
    kind, arg = next(iter(v.items()))
    return float(arg[0])


def _radius_params(spec: Spec) -> list[str]:
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig_file import load_rig

    nominal = spec.plant in ("nominal", "linear")
    base = PendulumParams.preset("paper") if nominal else load_rig(spec.plant, "plant").params
    names = [k for k in PARAMS if k in spec.uncertainty] or list(PARAMS)
    return [k for k in names if getattr(base, k) != 0.0]  # a relative error of a zero parameter changes nothing


def _noisy(spec: Spec) -> bool:
    from furutalab.plant.rig_file import load_rig

    return spec.plant not in ("nominal", "linear") and load_rig(spec.plant, "plant").hardware.noise_std > 0.0


def _trials(spec: Spec, idx: int, errors: np.ndarray, starts: np.ndarray, groups: np.ndarray, first: int) -> np.ndarray:
    """Caught per trial; trial ``first + i`` runs plant errors[i] from starts[i] in disturbance group groups[i],
    with the noise seed of that trial number. Without sensor noise a run is a function of (plant, start, group)
    alone, so identical trials (all of them at r = 0) are run once."""
    if not _noisy(spec):
        rows = np.column_stack([errors, starts, groups])
        uniq, inv = np.unique(rows, axis=0, return_inverse=True)
        if uniq.shape[0] < rows.shape[0]:
            k = errors.shape[1]
            once = _trials(spec, idx, uniq[:, :k], uniq[:, k : k + 4], uniq[:, -1].astype(np.int64), first)
            return once[inv.ravel()]
    caught = np.zeros(errors.shape[0], dtype=bool)
    seeds = run_seeds(spec.seed, first, first + errors.shape[0])
    for g in np.unique(groups):
        w = groups == g
        b, sc = simulate_runs(spec, idx, int(g), starts[w], errors[w], seeds[w])
        caught[w] = metrics(spec, b, sc)["caught"]
    return caught


def uncertainty_radius(
    spec_data: dict[str, Any], controller: int | str, *, target: float = 0.99, confidence: float = 0.95,
    samples: int = 300, tol: float = 0.03, r_max: float = 0.9,
) -> dict[str, Any]:  # fmt: skip
    """The uncertainty radius of one controller entry: how large uniform relative parameter errors it tolerates.

    It is the largest ``r`` found by bisection at which independent uniform relative errors ``U(-r, r)`` on the
    named parameters leave a success probability ``>= target`` with ``confidence`` (one-sided Clopper-Pearson).

    Each step runs ``samples`` trials of the campaign's own problem (its plant or rig, friction, disturbance
    groups, run length and noise): trial i draws its plant's unit errors once (``default_rng(seed)``, the same
    draws at every r: common random numbers) and runs from start ``i mod S`` of :func:`radius_starts` in group
    ``(i div S) mod G``. The parameters are the spec's ``[uncertainty]`` ones, or all of them, less those whose
    nominal value is 0. A step stops early once it has too many failures to pass.

    Parameters
    ----------
    spec_data : dict
        The campaign's ``Spec.data``.
    controller : int or str
        The entry: an index into the spec's controllers, or its label.
    target : float, optional
        The success probability to show, in (0, 1).
    confidence : float, optional
        The one-sided confidence of that statement, in (0, 1).
    samples : int, optional
        Trials per bisection step; at least ``log(1 - confidence) / log(target)`` (299 for the defaults).
    tol : float, optional
        The bisection stops when the radius is known to within this (a fraction).
    r_max : float, optional
        The largest radius tried (a fraction; below 1, so that every parameter stays > 0).

    Returns
    -------
    dict
        ``controller`` (label), ``index``, ``entry``, ``parameters`` (the names varied), ``distribution``,
        ``starts``, ``groups``, ``samples``, ``target``, ``confidence``, ``tol``, ``radius`` (0 when the entry
        fails already without error), ``at`` and ``above`` (the steps at the radius and just above it, each
        ``r``, ``k`` caught of ``n`` run, ``lower`` bound and ``passes``; ``above`` None when ``r_max`` passes),
        ``capped`` (``r_max`` passed), ``steps`` (every step) and ``statement`` (one line).

    Raises
    ------
    ParameterError
        ``samples`` too few for ``target`` and ``confidence`` (or those outside (0, 1)), an unknown controller
        label, or an invalid spec.

    Examples
    --------
    A small search (30 trials a step show a success >= 0.9 at 95 % confidence only if none fails):

    >>> spec = {"controllers": ["lq"], "t_final": 1.0, "initial": {"phi": 0.05},
    ...         "uncertainty": {"m": {"relative": 0.1}}, "samples": 10}
    >>> r = uncertainty_radius(spec, "lq", target=0.9, samples=30, r_max=0.5, tol=0.1)
    >>> r["parameters"], r["radius"], r["capped"], [(s["r"], s["k"], s["n"]) for s in r["steps"]]
    (['m'], 0.5, True, [(0.0, 30, 30), (0.5, 30, 30)])
    """
    need = math.ceil(math.log(1.0 - confidence) / math.log(target)) if 0 < target < 1 and 0 < confidence < 1 else 0
    if need < 1 or samples < need:
        from furutalab.errors import ParameterError

        raise ParameterError(f"uncertainty_radius: samples must be >= {need} to show success >= {target} with "
                             f"{confidence:.0%} confidence (both in (0, 1)), got {samples}")  # fmt: skip
    spec = parse_spec(spec_data)
    idx = _index(spec, controller)
    names = _radius_params(spec)
    starts = radius_starts(spec)
    ng = len(group_values(spec))
    i = np.arange(samples)
    st, gr = starts[i % len(starts)], (i // len(starts)) % ng
    unit = np.random.default_rng(spec.seed).uniform(-1.0, 1.0, size=(samples, len(names)))
    cols = [PARAMS.index(k) for k in names]

    k_min = next(k for k in range(samples + 1) if clopper_pearson_lower(k, samples, confidence) >= target)

    def test(r: float) -> dict[str, Any]:
        """The trials at r, in quarters: once more than ``samples - k_min`` fail, the step fails whatever the rest
        do, so the rest is not run (the statement then counts the trials run)."""
        err = np.zeros((samples, len(PARAMS)))
        err[:, cols] = r * unit
        k = n = 0
        for part in np.array_split(np.arange(samples), 4):
            k += int(_trials(spec, idx, err[part], st[part], gr[part], part[0]).sum())
            n += part.size
            if n - k > samples - k_min:
                break
        lo = clopper_pearson_lower(k, samples, confidence) if n == samples else clopper_pearson_lower(k, n, confidence)
        return {"r": r, "k": k, "n": n, "lower": lo, "passes": n == samples and lo >= target}

    steps = [test(0.0)]
    if not steps[0]["passes"]:
        ok, bad = steps[0], steps[0]
    elif (top := test(r_max))["passes"]:
        steps.append(top)
        ok, bad = top, None
    else:
        steps.append(top)
        ok, bad = steps[0], top
        while bad["r"] - ok["r"] > tol:
            mid = test(0.5 * (ok["r"] + bad["r"]))
            steps.append(mid)
            ok, bad = (mid, bad) if mid["passes"] else (ok, mid)
    label = spec.controllers[idx]["label"]
    return {"controller": label, "index": idx, "entry": spec.controllers[idx], "parameters": names,
            "distribution": "independent uniform relative errors U(-r, r)", "starts": starts.tolist(),
            "groups": ng, "samples": samples, "target": target, "confidence": confidence, "tol": tol,
            "radius": ok["r"] if steps[0]["passes"] else 0.0, "at": ok, "above": bad, "capped": bad is None,
            "steps": steps, "statement": _statement(label, names, ok, bad, steps[0]["passes"], target, confidence,
                                                    r_max)}  # fmt: skip


def _statement(label: str, names: list[str], ok: dict[str, Any], bad: dict[str, Any] | None, nominal: bool,
               target: float, conf: float, r_max: float) -> str:  # fmt: skip
    par = ", ".join(names)
    if not nominal:
        return (f"{label}: fails already without error: {ok['k']}/{ok['n']} caught, Clopper-Pearson lower bound "
                f"{ok['lower']:.4f} < {target} ({conf:.0%}); radius 0")  # fmt: skip
    s = (f"{label}: +-{ok['r']:.1%} on {par}: {ok['k']}/{ok['n']} caught, success >= {target} with {conf:.0%} "
         f"confidence (Clopper-Pearson lower bound {ok['lower']:.4f})")  # fmt: skip
    if bad is None:
        return s + f"; the search's bound is +-{r_max:.0%}, so the radius is at least that"
    return s + f"; at +-{bad['r']:.1%}: {bad['k']}/{bad['n']}, lower bound {bad['lower']:.4f} < {target}"


def run_cost(m: dict[str, np.ndarray], t_final: float, fall_angle: float | None) -> np.ndarray:
    """The worst-case search's continuous cost per run (higher is worse).

    A run that stays up costs its peak ``|phi|`` over the fall angle (0..1), one that falls 1 + the fraction of
    the run it spent fallen (1..2); plus 0.1 x the arm's peak excursion over pi (at most 0.1). Continuous at the
    fall, since a run that just falls falls late.

    Parameters
    ----------
    m : dict of str to ndarray
        The runs' metrics (:func:`furutalab.campaign.batch.metrics`): ``outcome``, ``phi_peak_rad``,
        ``t_fall_s`` and ``theta_peak_rad``.
    t_final : float
        The run length [s].
    fall_angle : float or None
        The scenario's fall angle [rad] (None, as on the linear plant: pi / 2).

    Returns
    -------
    ndarray, shape (n,)
        The cost per run, in [0, 2.1].

    Examples
    --------
    >>> import numpy as np
    >>> m = {"outcome": np.array(["caught", "fell"]), "phi_peak_rad": np.array([0.3, 2.0]),
    ...      "t_fall_s": np.array([np.nan, 1.0]), "theta_peak_rad": np.array([0.0, np.pi])}
    >>> run_cost(m, 4.0, 0.6).tolist()  # up at half the fall angle; fell after a quarter of the run
    [0.5, 1.85]
    """
    fall = math.pi / 2 if fall_angle is None else fall_angle
    fell = m["outcome"] == "fell"
    up = np.minimum(np.nan_to_num(m["phi_peak_rad"], nan=fall) / fall, 1.0)
    t_fall = np.nan_to_num(m["t_fall_s"], nan=0.0)
    c = np.where(fell, 1.0 + (t_final - t_fall) / t_final, up)
    return c + 0.1 * np.minimum(np.nan_to_num(m["theta_peak_rad"], nan=math.pi) / math.pi, 1.0)


def _search_box(spec: Spec) -> list[tuple[str, float, float]]:
    """The dimensions a worst-case search explores: uncertain parameters (relative: +-r, normal: +-3 sigma,
    clipped at -0.9 as the campaign's draws are; grid or values: their range) and the start states the spec grids
    or draws, in the fixed orders PARAMS then STATES."""
    box = []
    for k in PARAMS:
        if k in spec.uncertainty:
            kind, arg = next(iter(spec.uncertainty[k].items()))
            if kind == "relative":
                lo, hi = -arg, arg
            elif kind == "normal":
                lo, hi = max(-3 * arg, -0.9), 3 * arg
            else:
                lo, hi = _range(spec.uncertainty[k]) or (0.0, 0.0)
            if hi > lo:
                box.append((f"d_{k}", float(lo), float(hi)))
    for s in STATES:
        r = _range(spec.initial.get(s, 0.0))
        if r is not None:
            box.append((f"{s}0", r[0], r[1]))
    return box


def worst_case(
    spec_data: dict[str, Any], controller: int | str, *, maxiter: int = 10, popsize: int = 8,
) -> dict[str, Any]:  # fmt: skip
    """The campaign's worst case for one controller entry, found by differential evolution.

    :func:`scipy.optimize.differential_evolution` maximises :func:`run_cost` over the spec's uncertainty box
    (relative: +-r, normal: +-3 sigma clipped at -0.9, grid or values: their range) and start ranges, each
    candidate run in every disturbance group of the spec (its cost the worst group's), on the spec's plant or rig
    with its friction and with one noise seed for all candidates; seeded by the spec's seed, so reproducible and,
    as dimensions come in a fixed order, independent of key order.

    Parameters
    ----------
    spec_data : dict
        The campaign's ``Spec.data``.
    controller : int or str
        The entry: an index into the spec's controllers, or its label.
    maxiter : int, optional
        Differential evolution's generations.
    popsize : int, optional
        Its population per dimension.

    Returns
    -------
    dict
        ``controller`` (label), ``index``, ``entry``, ``dimensions`` (``name``, ``lo``, ``hi`` each), the worst
        case's ``errors`` (parameter -> relative error, nonzero ones), ``start`` (state -> value) and ``group``
        (its disturbance values), its ``cost``, ``outcome`` and ``fell``, the ``nominal_cost`` (no error, the
        box's centre start), ``evaluations`` (candidates run, each in every group), ``seed``, ``noise_seed`` and
        ``trace`` (the worst run's ``t`` [s], ``theta``, ``phi`` [rad] and ``u`` [N m], lists).

    Raises
    ------
    ParameterError
        An unknown controller label or an invalid spec.

    Examples
    --------
    >>> spec = {"controllers": ["lq"], "plant": "linear", "t_final": 0.5,
    ...         "initial": {"phi": {"grid": [-0.1, 0.1, 3]}}}
    >>> w = worst_case(spec, 0, maxiter=2, popsize=4)
    >>> [d["name"] for d in w["dimensions"]], w["nominal_cost"]  # upright and nominal: nothing moves
    (['phi0'], 0.0)
    >>> round(abs(w["start"]["phi"]), 1)  # the linear plant's response grows with |phi(0)|: worst at the edge
    0.1
    """
    from scipy.optimize import differential_evolution

    spec = parse_spec(spec_data)
    idx = _index(spec, controller)
    box = _search_box(spec)
    groups = group_values(spec)
    base_x0 = np.array([float(v) if not isinstance(v := spec.initial.get(s, 0.0), dict) else 0.0 for s in STATES])
    seed = int(run_seeds(spec.seed, 0, 1)[0])

    def rows(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = z.shape[0]
        err, x0 = np.zeros((n, len(PARAMS))), np.tile(base_x0, (n, 1))
        for j, (name, _, _) in enumerate(box):
            if name.startswith("d_"):
                err[:, PARAMS.index(name[2:])] = z[:, j]
            else:
                x0[:, STATES.index(name[:-1])] = z[:, j]
        return err, x0

    def evaluate(z: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[Any]]:
        err, x0 = rows(z)
        per_group = []
        for g in range(len(groups)):
            b, sc = simulate_runs(spec, idx, g, x0, err, np.full(z.shape[0], seed))
            m = metrics(spec, b, sc)
            per_group.append((run_cost(m, spec.t_final, sc.fall_angle), m, b))
        costs = np.array([c for c, _, _ in per_group])
        return costs.max(axis=0), costs.argmax(axis=0), per_group

    if box:
        res = differential_evolution(lambda z: -evaluate(np.atleast_2d(z.T))[0], [(lo, hi) for _, lo, hi in box],
                                     seed=spec.seed, maxiter=maxiter, popsize=popsize, tol=1e-6, polish=False,
                                     vectorized=True, updating="deferred")  # fmt: skip
        zbest, nfev = np.asarray(res.x, dtype=float)[None, :], int(res.nfev)
    else:
        zbest, nfev = np.zeros((1, 0)), 0
    centre = np.array([[0.5 * (lo + hi) if not n.startswith("d_") else 0.0 for n, lo, hi in box]])
    cost, gsel, per = evaluate(np.vstack([zbest, centre]))
    g = int(gsel[0])
    m, b = per[g][1], per[g][2]
    err, x0 = rows(zbest)
    return {"controller": spec.controllers[idx]["label"], "index": idx, "entry": spec.controllers[idx],
            "dimensions": [{"name": n, "lo": lo, "hi": hi} for n, lo, hi in box],
            "errors": {k: float(err[0, PARAMS.index(k)]) for k in PARAMS if err[0, PARAMS.index(k)] != 0.0},
            "start": dict(zip(STATES, map(float, x0[0]), strict=True)), "group": [float(v) for v in groups[g]],
            "cost": float(cost[0]), "nominal_cost": float(cost[1]), "outcome": str(m["outcome"][0]),
            "fell": bool(m["outcome"][0] == "fell"), "evaluations": nfev + 2, "seed": spec.seed,
            "noise_seed": seed, "trace": {"t": b.t.tolist(), "theta": b.x[0, :, 0].tolist(),
                                          "phi": b.x[0, :, 1].tolist(), "u": b.u[0].tolist()}}  # fmt: skip
