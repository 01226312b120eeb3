"""A figure of a run log."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from furutalab.errors import ParameterError

__all__ = ["plot_log"]


#: the columns of a ``furutalab run`` log that the figure draws
LOG_COLUMNS = ("t", "u", "theta", "phi", "u_cmd", "safety", "compute_us")


def read_log_columns(path: str | Path, need: tuple[str, ...] = LOG_COLUMNS) -> dict[str, np.ndarray]:
    """The columns ``need`` of a run log (CSV, ``#`` comment lines), checked cell by cell.

    Parameters
    ----------
    path : path
        A ``furutalab run --log`` file.
    need : tuple of str
        The columns to return.

    Returns
    -------
    dict
        Column name -> float64 array.

    Raises
    ------
    ParameterError
        One line naming the file and what is wrong: not UTF-8 text, no samples, a missing column, a row of
        the wrong length or a cell that is not a number (with its line).
    """
    p = Path(path)
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ParameterError(f"log {str(p)!r} is not UTF-8 text (a furutalab run log is a CSV file)") from None
    if "\x00" in text:
        raise ParameterError(f"log {str(p)!r} is binary or UTF-16, not a UTF-8 CSV file")
    rows = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.startswith("#")]
    if len(rows) < 2:
        raise ParameterError(f"log {str(p)!r} holds no samples (a header and at least one row are needed)")
    head = [h.strip() for h in rows[0][1].split(",")]
    missing = [c for c in need if c not in head]
    if missing:
        raise ParameterError(f"log {str(p)!r} is not a furutalab run log: no column {', '.join(missing)}")
    a = np.empty((len(rows) - 1, len(head)))
    for r, (line, ln) in enumerate(rows[1:]):
        cells = ln.split(",")
        if len(cells) != len(head):
            raise ParameterError(f"log {str(p)!r} line {line}: {len(cells)} cells, the header has {len(head)}")
        try:
            a[r] = [float(v) for v in cells]
        except ValueError:
            bad = next(c for c in cells if not _is_number(c))
            raise ParameterError(f"log {str(p)!r} line {line}: {bad.strip()!r} is not a number") from None
    return {c: a[:, head.index(c)] for c in need}


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def plot_log(path: str | Path, out: str | Path) -> Path:
    """Angles, commanded and applied torque, and the safety flags and timing of a ``furutalab run`` log.

    Parameters
    ----------
    path : path
        A ``furutalab run --log`` file (:func:`read_log_columns`).
    out : path
        The image; its suffix names the format (:func:`furutalab.viz.plots.check_figure_path`).

    Returns
    -------
    Path
        ``out``.
    """
    from furutalab.viz.plots import check_figure_path, new_figure, save_figure

    check_figure_path("--out", out)
    col = read_log_columns(path)
    fig, ax = new_figure(3, 1, (9, 7), sharex=True)
    ax[0].plot(col["t"], col["theta"], label="theta")
    ax[0].plot(col["t"], np.angle(np.exp(1j * col["phi"])), label="phi (wrapped)")
    ax[0].set_ylabel("[rad]")
    ax[1].plot(col["t"], col["u_cmd"], lw=0.6, label="commanded")
    ax[1].plot(col["t"], col["u"], lw=0.8, label="applied")
    ax[1].set_ylabel("torque [N m]")
    ax[2].plot(col["t"], col["compute_us"], lw=0.6, label="compute [us]")
    ax[2].plot(col["t"], 10 * (col["safety"] > 0), lw=0.8, label="safety flag (x10)")
    ax[2].set_xlabel("t [s]")
    for a_ in ax:
        a_.legend(fontsize=8)
        a_.grid(alpha=0.3)
    ax[0].set_title(Path(path).name)
    return save_figure(fig, out)
