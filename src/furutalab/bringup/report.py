"""The bring-up's one-page HTML report (Jinja2; figures embedded as PNG, no remote scripts): the recordings
replayed on the datasheet rig and on the identified twin, the identified intervals and the validation, the
design and its certified margin, the runs, the export (docs/bringup.md)."""

from __future__ import annotations

import base64
import tempfile
from pathlib import Path
from typing import Any

from furutalab._io import atomic_write_text

__all__ = ["write_report", "figures"]


def _png(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def figures(done: dict[str, Any], base: str) -> dict[str, str]:
    """The report's figures as ``data:`` URIs (PNG).

    Parameters
    ----------
    done : dict
        The steps done (:func:`~furutalab.bringup.steps.run_steps`); at least record and identify.
    base : str
        The datasheet preset.

    Returns
    -------
    dict
        ``free-oscillation`` and ``cable-return`` (the recording replayed on the datasheet rig and on the
        identified twin, :func:`~furutalab.viz.plots.plot_replays`), and ``balance`` and ``swingup`` (the runs'
        logs, :func:`~furutalab.hw.plot.plot_log`) once the run step is done.
    """
    from furutalab.bringup.rigs import identified_rig
    from furutalab.hw.plot import plot_log
    from furutalab.ident.quarc import read_quarc
    from furutalab.ident.replay import replay
    from furutalab.plant.rig import Rig
    from furutalab.viz.plots import plot_replays

    out: dict[str, str] = {}
    rigs = {base: Rig.preset(base), "identified": identified_rig(done)}
    rec = done["record"]["folder"]
    with tempfile.TemporaryDirectory(prefix="furutalab-bringup-") as tmp:
        for kind, name in (("free-oscillation", "free_oscillation.csv"), ("cable-return", "cable_return.csv")):
            r = read_quarc(rec / name, kind)
            reps = [replay(r, rig, rig_name=n) for n, rig in rigs.items()]
            png = Path(tmp) / f"{kind}.png"
            plot_replays(reps, png, title=f"{kind}: recorded and replayed")
            out[kind] = _png(png)
        if "run" in done:
            for name in ("balance", "swingup"):
                png = Path(tmp) / f"{name}.png"
                plot_log(done["run"]["folder"] / f"{name}.csv", png)
                out[name] = _png(png)
    return out


def write_report(path: str | Path, done: dict[str, Any], meta: dict[str, Any]) -> Path:
    """Render the bring-up's report.

    Parameters
    ----------
    path : path
        The HTML file (written atomically).
    done : dict
        The steps done (:func:`~furutalab.bringup.steps.run_steps`).
    meta : dict
        ``device``, ``base``, ``controller``, ``budget``, ``seconds``.

    Returns
    -------
    Path
        ``path``.
    """
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("furutalab.bringup", "templates"), autoescape=True,
                             undefined=jinja2.StrictUndefined)  # fmt: skip
    res = {k: v["result"] for k, v in done.items()}
    secs = {k: v["seconds"] for k, v in done.items()}
    page = env.get_template("report.html.j2").render(meta=meta, r=res, seconds=secs,
                                                     fig=figures(done, meta["base"]))  # fmt: skip
    return atomic_write_text(path, page)
