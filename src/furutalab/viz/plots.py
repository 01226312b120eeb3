"""Figures as :class:`matplotlib.figure.Figure` objects: no pyplot state, no backend switch, no window."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from furutalab._io import atomic_write, check_file_target
from furutalab.errors import ParameterError
from furutalab.plant.model import PHI, THETA
from furutalab.sim.metrics import wrap_angle

if TYPE_CHECKING:
    from furutalab.sim.simulate import SimResult

__all__ = ["plot_results", "save_figure"]

COLORS = {"lq": "tab:blue", "ofsmc": "tab:orange", "ofsmc_do": "tab:green", "lq_do": "tab:purple"}


def new_figure(nrows: int, ncols: int, figsize: tuple[float, float], **kw: Any) -> tuple[Any, Any]:
    """A stand-alone Figure and its axes (drawn by the Agg canvas on saving, whatever the user's backend)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, constrained_layout=True)
    return fig, fig.subplots(nrows, ncols, **kw)


def check_figure_path(what: str, path: str | Path) -> Path:
    """``path`` as an image file matplotlib can write: a file (not a directory) whose suffix names a format.

    Parameters
    ----------
    what : str
        The argument's name for the error (``"--plot"``).
    path : path
        The image file.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ParameterError
        A directory, or a suffix that is not one of matplotlib's formats (``.png``, ``.pdf``, ``.svg``, ...).

    Examples
    --------
    >>> check_figure_path("--plot", "run.png").name
    'run.png'
    >>> try:
    ...     check_figure_path("--plot", "run.xyz")
    ... except ValueError as e:
    ...     print(str(e)[:25])
    --plot must end in one of
    """
    from matplotlib.figure import Figure

    target = check_file_target(what, path)
    kinds = Figure().canvas.get_supported_filetypes()
    if target.suffix.lstrip(".").lower() not in kinds:
        raise ParameterError(f"{what} must end in one of .{', .'.join(sorted(kinds))}, got {str(path)!r}")
    return target


def save_figure(fig: Any, path: str | Path, *, dpi: int = 120) -> Path:
    """Save ``fig`` atomically (format from the suffix; no suffix: PNG).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or pathlib.Path
        The output file; a partial file is never left at ``path``.
    dpi : int
        Resolution of raster formats [dots per inch].

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    ParameterError
        If ``path`` is a directory or its parent is a file.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from matplotlib.figure import Figure
    >>> fig = Figure()
    >>> _ = fig.add_subplot().plot([0, 1], [0, 1])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     print(save_figure(fig, pathlib.Path(d) / "line.png").name)
    line.png
    """
    fmt = Path(path).suffix.lstrip(".") or "png"
    return atomic_write(path, lambda f: fig.savefig(f, format=fmt, dpi=dpi, bbox_inches="tight"))


def plot_results(
    results: Sequence[SimResult],
    *,
    path: str | Path | None = None,
    title: str | None = None,
    labels: Sequence[str] | None = None,
) -> Any:
    """Plot the pendulum angle, arm angle and torque of one or more runs, on shared time axes.

    Panels for the DOB estimate, the slosh angle, the pendulum energy and the swing-up mode are added when a
    run recorded them; the torque limit of the first run's scenario is drawn dashed.

    Parameters
    ----------
    results : sequence of SimResult
        The runs (from :func:`furutalab.simulate`).
    path : str or pathlib.Path, optional
        If given, the figure is also saved there (:func:`save_figure`).
    title : str, optional
        The figure's title.
    labels : sequence of str, optional
        A legend label per run; default the controller's name.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not attached to pyplot).

    Raises
    ------
    ParameterError
        If ``path`` is a directory or its parent is a file.
    """
    extra = [k for k in ("d_hat", "psi", "energy", "mode") if any(k in r.signals for r in results)]
    labels_extra = {
        "d_hat": "DOB estimate d̂ [N m]",
        "psi": "slosh angle ψ [rad]",
        "energy": "pendulum energy E [J]",
        "mode": "mode (0 swing-up, 1 balance)",
    }
    n = 3 + len(extra)
    fig, axes = new_figure(n, 1, (8, 2.3 * n), sharex=True)
    for i, r in enumerate(results):
        lab = labels[i] if labels else (r.controller + (" (full state)" if r.sensor == "full-state" else ""))
        col = COLORS.get(r.controller.removeprefix("swingup_"))
        phi = wrap_angle(r.x[:, PHI])
        phi[1:][np.abs(np.diff(phi)) > np.pi] = np.nan  # no vertical line where the wrapped angle jumps by 2 pi
        axes[0].plot(r.t, phi, color=col, label=lab, lw=1.2)
        axes[1].plot(r.t, r.x[:, THETA], color=col, label=lab, lw=1.2)
        axes[2].plot(r.t, r.u, color=col, label=lab, lw=0.9)
        for j, k in enumerate(extra):
            if k in r.signals:
                axes[3 + j].plot(r.t, r.signals[k], color=col, label=lab, lw=0.9)
    for j, k in enumerate(extra):
        axes[3 + j].set_ylabel(labels_extra[k])
    axes[0].set_ylabel("pendulum φ [rad]")
    axes[1].set_ylabel("arm θ [rad]")
    axes[2].set_ylabel("torque u [N m]")
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.5)
    axes[0].legend(loc="upper right")
    lim = results[0].metadata.get("scenario", {}).get("torque_limit") if results else None
    if lim:
        for s in (-1, 1):
            axes[2].axhline(s * lim, color="tab:red", lw=0.6, ls="--")
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_dob_analysis(
    curves: dict[str, Any],
    margins_rows: dict[str, dict[str, float]],
    *,
    path: str | Path | None = None,
    title: str | None = None,
) -> Any:
    """Bode magnitudes of Q, 1 - Q and the Eq. (30) maps, plus a table of sampled-loop margins."""
    fig, axes = new_figure(2, 2, (11, 7.5))
    w = curves["w"]
    ax = axes[0, 0]
    for name, q in curves["Q"].items():
        ax.semilogx(w, 20 * np.log10(np.abs(q)), label=f"Q: {name}")
        ax.semilogx(w, 20 * np.log10(np.abs(1 - q)), ls="--", label=f"1 - Q: {name}")
    ax.set_ylabel("magnitude [dB]")
    ax.set_title("Q filters (Eq. 31/32) and the sensitivity 1 - Q")
    ax.set_ylim(-60, 15)
    ax = axes[0, 1]
    ax.semilogx(w, 20 * np.log10(np.abs(curves["P_theta"])), "k:", label="plant θ/d (no DOB)")
    ax.semilogx(w, 20 * np.log10(np.abs(curves["G_dy"][:, 0])), label="G_dy θ (with DOB)")
    ax.semilogx(w, 20 * np.log10(np.abs(curves["G_dy"][:, 1])), label="G_dy φ (with DOB)")
    ax.set_title("disturbance to output (Eq. 30), open loop")
    ax.set_ylabel("magnitude [dB]")
    ax = axes[1, 0]
    ax.semilogx(w, 20 * np.log10(np.abs(curves["G_xiy"][:, 0, 0])), label="ξθ → θ")
    ax.semilogx(w, 20 * np.log10(np.abs(curves["G_xiy"][:, 1, 1])), label="ξφ → φ")
    ax.semilogx(w, 20 * np.log10(np.abs(curves["false"]) + 1e-300), label="discrete false d̂/u")
    ax.set_title("sensor noise to output (Eq. 30) and the discrete DOB's false estimate")
    ax.set_ylabel("magnitude [dB]")
    for a in axes.flat[:3]:
        a.grid(True, which="both", alpha=0.3)
        a.set_xlabel("frequency [rad/s]")
        a.legend(fontsize=8)
    ax = axes[1, 1]
    ax.axis("off")
    keys = ["gain_low", "gain_high", "delay_samples", "spectral_radius"]
    cell = [[f"{m[k]:.3g}" if isinstance(m[k], float) else str(m[k]) for k in keys] for m in margins_rows.values()]
    tbl = ax.table(
        cellText=cell,
        rowLabels=list(margins_rows),
        colLabels=["gain low", "gain high", "extra delay", "max |z|"],
        loc="center",
    )
    tbl.scale(1, 1.5)
    ax.set_title("sampled 1 ms loop margins at the plant input")
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_identification(ident: Any, *, path: str | Path | None = None, title: str | None = None) -> Any:
    """FRF magnitude and phase with the fitted model overlaid, and the friction curve of Fig. 3."""
    from furutalab.ident import arm_model

    fig, axes = new_figure(1, 3, (13, 4))
    frf = ident.frf
    e = ident.estimates
    G_fit = arm_model(e["J_arm"].value, e["c"].value, frf.f, frf.dt, lag=ident.lag, delay=ident.delay)
    axes[0].loglog(frf.f, np.abs(frf.G), ".", ms=3, label="compressed FRF (mean of periods)")
    axes[0].loglog(frf.f, np.abs(G_fit), "-", lw=1.2, label="fitted ZOH model")
    axes[0].set_xlabel("frequency [Hz]")
    axes[0].set_ylabel("|θ/u| [rad/(N m)]")
    axes[0].legend(fontsize=8)
    axes[1].semilogx(frf.f, np.degrees(np.unwrap(np.angle(frf.G))), ".", ms=3)
    axes[1].semilogx(frf.f, np.degrees(np.unwrap(np.angle(G_fit))), "-", lw=1.2)
    axes[1].set_xlabel("frequency [Hz]")
    axes[1].set_ylabel("phase [deg]")
    v, tau = ident.staircase
    vv = np.linspace(min(v.min(), -0.5), max(v.max(), 0.5), 400)
    Tc, cs = e["T_c"].value, e["c_staircase"].value
    axes[2].plot(v, tau, "o", label="staircase levels")
    axes[2].plot(vv[vv < 0], -Tc + cs * vv[vv < 0], "-", color="tab:red", label=f"T_c = {Tc:.4f} N m, c = {cs:.4f}")
    axes[2].plot(vv[vv > 0], Tc + cs * vv[vv > 0], "-", color="tab:red")
    axes[2].set_xlabel("arm speed [rad/s]")
    axes[2].set_ylabel("friction torque [N m]")
    axes[2].set_title("Fig. 3: Coulomb and viscous friction")
    axes[2].legend(fontsize=8)
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_replays(replays: Sequence[Any], path: str | Path | None = None, *, title: str | None = None) -> Any:
    """Recorded against simulated traces of one recording replayed on several rigs
    (:func:`furutalab.ident.replay.replay`); one row per channel. Returns the path when ``path`` is given,
    else the Figure."""
    if not replays:
        raise ValueError("plot_replays needs at least one replay")
    chans = list(replays[0].recorded)
    fig, axes = new_figure(len(chans), 1, (8, 2.4 * len(chans)), squeeze=False)
    units = {"Im": "A"}
    for ax, ch in zip(axes[:, 0], chans, strict=True):
        r0 = replays[0]
        ax.plot(r0.t, r0.recorded[ch], color="k", lw=1.2, label="recorded")
        for r in replays:
            ax.plot(r.t, r.simulated[ch], lw=1.0, label=f"{r.rig_name} (fit {r.fit[ch]:.1f} %)")
        ax.set_ylabel(f"{ch} [{units.get(ch, 'rad')}]")
        ax.legend(fontsize=8, loc="best")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time from the release [s]")
    axes[0, 0].set_title(title or f"{replays[0].kind}: recorded and replayed")
    return save_figure(fig, path) if path is not None else fig
