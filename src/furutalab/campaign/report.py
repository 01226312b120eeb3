"""The self-contained HTML page of a campaign (``furutalab campaign-report DIR``)."""

from __future__ import annotations

import base64
import json
import tempfile
from pathlib import Path
from typing import Any

from furutalab._io import atomic_write_text
from furutalab._version import __version__
from furutalab.campaign.analysis import plot_roa, success_rates, uncertainty_radius, worst_case
from furutalab.campaign.run import load_results
from furutalab.campaign.spec import STATES, parse_spec

__all__ = ["campaign_report", "gridded_states"]


def gridded_states(spec_data: dict[str, Any]) -> list[str]:
    """The start states a spec grids over (more than one value)."""
    out = []
    for k, v in spec_data.get("initial", {}).items():
        if isinstance(v, dict) and (("grid" in v and v["grid"][2] > 1) or ("values" in v and len(v["values"]) > 1)):
            out.append(k)
    return [s for s in STATES if s in out]


def campaign_report(out: str | Path, *, radius: bool = False, worst: bool = False) -> tuple[Path, dict[str, Any]]:
    """Write ``DIR/report.html`` and ``DIR/analysis.json`` for a finished campaign; returns the page and the data."""
    d = Path(out)
    spec_data = json.loads((d / "spec.json").read_text())
    spec = parse_spec(spec_data)
    res = load_results(d)
    rates = success_rates(res)
    images = {}
    g = gridded_states(spec_data)
    with tempfile.TemporaryDirectory() as tmp:
        if len(g) >= 2:
            x, y = g[1], g[0] if g[1] != g[0] else g[1]
            x, y = (g[0], g[1]) if "phi" not in g[:1] else (g[0], g[1])
            p = plot_roa(res, Path(tmp) / "roa.png", x=f"{x}0", y=f"{y}0", title=spec.name)
            images[f"({x}(0), {y}(0))"] = "data:image/png;base64," + base64.b64encode(p.read_bytes()).decode()
    rad = {c["label"]: uncertainty_radius(spec_data, c["label"]) for c in spec.controllers} if radius else {}
    wc = [worst_case(spec_data, c["label"]) for c in spec.controllers] if worst and spec.uncertainty else []
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("furutalab.campaign", "templates"), autoescape=True)
    html = env.get_template("report.html.j2").render(
        name=spec.name, runs=len(res["caught"]), plant=spec.plant, t_final=spec.t_final, band=spec.success_band,
        version=__version__, rates=rates, images=images, radius=rad, worst=wc,
    )  # fmt: skip
    data = {"rates": rates, "radius": rad, "worst_cases": wc}
    atomic_write_text(d / "analysis.json", json.dumps(data, indent=2))
    return atomic_write_text(d / "report.html", html), data
