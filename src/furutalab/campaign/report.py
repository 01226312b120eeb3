"""The self-contained HTML page of a campaign (``furutalab campaign-report DIR``)."""

from __future__ import annotations

import base64
import json
import tempfile
from pathlib import Path
from typing import Any

from furutalab._io import atomic_write_text
from furutalab._version import __version__
from furutalab.campaign.analysis import lq_level_set, plot_roa, success_rates, uncertainty_radius, worst_case
from furutalab.campaign.spec import STATES, Spec
from furutalab.campaign.store import campaign_status, load_results, load_spec_of

__all__ = ["campaign_report", "gridded_states", "map_axes"]


def gridded_states(spec: Spec) -> list[str]:
    """The start states a spec grids over (more than one value: a grid or values; random draws are not cells).

    Parameters
    ----------
    spec : Spec
        The campaign.

    Returns
    -------
    list of str
        Those states, in the order of :data:`furutalab.campaign.spec.STATES`.

    Examples
    --------
    >>> from furutalab.campaign.spec import parse_spec
    >>> spec = parse_spec({"controllers": ["lq"], "samples": 2, "initial": {"phi_dot": {"values": [0.0, 1.0]},
    ...                    "theta": {"uniform": [-0.1, 0.1]}, "phi": {"grid": [-0.2, 0.2, 5]}}})
    >>> gridded_states(spec)
    ['phi', 'phi_dot']
    """
    out = []
    for k, v in spec.initial.items():
        if not isinstance(v, dict):
            continue
        if ("grid" in v and v["grid"][2] > 1) or ("values" in v and len(set(v["values"])) > 1):
            out.append(k)
    return [s for s in STATES if s in out]


def map_axes(spec: Spec) -> tuple[str, str] | None:
    """The two gridded states a region-of-attraction map is drawn over.

    Parameters
    ----------
    spec : Spec
        The campaign.

    Returns
    -------
    tuple of str or None
        ``("phi", "phi_dot")`` when both are gridded (:func:`gridded_states`), else the first two gridded ones in
        the order theta, phi, theta_dot, phi_dot; None with fewer than two.

    Examples
    --------
    >>> from furutalab.campaign.spec import parse_spec
    >>> spec = parse_spec({"controllers": ["lq"], "initial": {"theta": {"values": [0.0, 0.5]},
    ...                    "theta_dot": {"grid": [-1.0, 1.0, 3]}, "phi": 0.1}})
    >>> map_axes(spec)
    ('theta', 'theta_dot')
    """
    g = gridded_states(spec)
    if "phi" in g and "phi_dot" in g:
        return ("phi", "phi_dot")
    return (g[0], g[1]) if len(g) >= 2 else None


def _random(spec: Spec) -> bool:
    return any(isinstance(v, dict) and "uniform" in v for v in spec.initial.values()) or any(
        next(iter(v)) in ("relative", "normal") for v in spec.uncertainty.values()
    )


def _png(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()


def _trace_plot(worst: list[dict[str, Any]], path: Path) -> Path:
    from furutalab.viz.plots import new_figure, save_figure

    fig, axes = new_figure(2, 1, (8.0, 5.0), squeeze=False)
    for w in worst:
        tr = w["trace"]
        axes[0][0].plot(tr["t"], tr["phi"], label=w["controller"])
        axes[1][0].plot(tr["t"], tr["theta"], label=w["controller"])
    axes[0][0].set_ylabel("φ [rad]")
    axes[1][0].set_ylabel("θ [rad]")
    axes[1][0].set_xlabel("t [s]")
    axes[0][0].legend()
    axes[0][0].set_title("worst runs")
    return save_figure(fig, path)


def campaign_report(out: str | Path, *, radius: bool = False, worst: bool = False) -> tuple[Path, dict[str, Any]]:
    """Write ``DIR/report.html`` and ``DIR/analysis.json`` for a campaign from its finished chunks.

    The page holds the success rates (:func:`furutalab.campaign.analysis.success_rates`), the region-of-attraction
    map over :func:`map_axes` with the LQ certificates where they apply, and on request the uncertainty radius and
    the worst case of each controller entry; a campaign not yet complete is reported as such.

    Parameters
    ----------
    out : str or Path
        The campaign directory.
    radius : bool, optional
        Compute each entry's uncertainty radius (:func:`furutalab.campaign.analysis.uncertainty_radius`; it runs
        new simulations).
    worst : bool, optional
        Search each entry's worst case (:func:`furutalab.campaign.analysis.worst_case`; it runs new
        simulations) and also write ``DIR/worst_traces.json``.

    Returns
    -------
    page : Path
        ``DIR/report.html`` (self-contained: the figures are inlined).
    data : dict
        What ``analysis.json`` holds: ``status`` (:func:`furutalab.campaign.store.campaign_status`),
        ``complete``, ``random`` (whether the runs are random draws), ``rates``, ``radius`` (label -> result) and
        ``worst_cases`` (without their traces).

    Raises
    ------
    ParameterError
        ``out`` is not a campaign directory or holds no finished chunk.
    """
    d = Path(out)
    status = campaign_status(d)
    spec = load_spec_of(d)
    res = load_results(d)
    rnd = _random(spec)
    rates = success_rates(res, random=rnd)
    images = {}
    axes = map_axes(spec)
    level_sets: dict[str, Any] = {}
    wc = [worst_case(spec.data, i) for i in range(len(spec.controllers))] if worst else []
    with tempfile.TemporaryDirectory() as tmp:
        if axes is not None:
            x, y = axes
            sets = {c["label"]: lq_level_set(spec, i, axes) for i, c in enumerate(spec.controllers)}
            level_sets = {k: v for k, v in sets.items() if v is not None}
            p = plot_roa(res, Path(tmp) / "roa.png", x=f"{x}0", y=f"{y}0", title=spec.name, level_sets=level_sets)
            images[f"({x}(0), {y}(0))"] = _png(p)
        if wc:
            images["worst runs"] = _png(_trace_plot(wc, Path(tmp) / "worst.png"))
    rad = {c["label"]: uncertainty_radius(spec.data, i) for i, c in enumerate(spec.controllers)} if radius else {}
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("furutalab.campaign", "templates"), autoescape=True)
    html = env.get_template("report.html.j2").render(
        name=spec.name, runs=len(res["caught"]), plant=spec.plant, t_final=spec.t_final, band=spec.success_band,
        arm_band=spec.arm_band, version=__version__, rates=rates, images=images, radius=rad, worst=wc,
        status=status, random=rnd, certified=sorted(level_sets),
    )  # fmt: skip
    data = {"status": status, "complete": status["complete"], "random": rnd, "rates": rates, "radius": rad,
            "worst_cases": [{k: v for k, v in w.items() if k != "trace"} for w in wc]}  # fmt: skip
    atomic_write_text(d / "analysis.json", json.dumps(data, indent=2))
    if wc:
        atomic_write_text(d / "worst_traces.json", json.dumps({w["controller"]: w["trace"] for w in wc}))
    return atomic_write_text(d / "report.html", html), data
