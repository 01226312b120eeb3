"""What every command shares: the parser that turns argparse errors into :class:`UsageError`, the parameters a
``--preset`` names, output checks and table printing."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, NoReturn

from furutalab.errors import UsageError

__all__ = ["Parser", "params_of", "print_table", "write_metrics_csv", "check_outputs"]


class Parser(argparse.ArgumentParser):
    """argparse, with its errors raised as :class:`UsageError` (one line, exit 2) instead of exiting.

    Parameters
    ----------
    *args, **kwargs
        As :class:`argparse.ArgumentParser`.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Raise :class:`UsageError` with argparse's message (argparse would print usage and exit).

        Parameters
        ----------
        message : str
            argparse's description of the problem.

        Raises
        ------
        UsageError
            Always.
        """
        raise UsageError(f"{self.prog}: {message}")


def params_of(args: argparse.Namespace) -> Any:
    """The mechanical parameters a ``--preset`` names: a parameter set or a rig preset's mechanics.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line, with ``preset``.

    Returns
    -------
    PendulumParams
        Table 1 (``paper``) or the rig's parameters (``paper-rig``, ``qube-servo-2``, ...).
    """
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig, rig_names

    if args.preset in rig_names():
        return Rig.preset(args.preset).params
    return PendulumParams.preset(args.preset)


def print_table(rows: dict[str, dict[str, float]]) -> None:
    """Print a metrics table, one row per controller.

    Parameters
    ----------
    rows : dict
        Controller name -> metric name -> value (the same metric names in every row).
    """
    keys = list(next(iter(rows.values())).keys())
    print("controller  " + "  ".join(f"{k:>18s}" for k in keys))
    for name, m in rows.items():
        print(f"{name:10s}  " + "  ".join(f"{m[k]:18.4g}" for k in keys))


def write_metrics_csv(path: str | Path, rows: dict[str, dict[str, float]]) -> Path:
    """Write a metrics table (one row per controller) as CSV, atomically.

    Parameters
    ----------
    path : path
        The CSV file.
    rows : dict
        Controller name -> metric name -> value.

    Returns
    -------
    Path
        ``path``.
    """
    from furutalab._io import atomic_write_text

    keys = list(next(iter(rows.values())).keys())
    lines = ["controller," + ",".join(keys)]
    lines += [name + "," + ",".join(f"{m[k]:.6g}" for k in keys) for name, m in rows.items()]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def check_outputs(args: argparse.Namespace) -> None:
    """Output paths of ``simulate``: distinct, and of a kind that can be written, checked before the run.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``csv``, ``plot``, ``metrics``).

    Raises
    ------
    UsageError, ParameterError
        Two flags name one file, a path is a directory, or the figure's suffix is no image format.
    """
    from furutalab._io import check_file_target

    paths = {flag: getattr(args, flag) for flag in ("out", "csv", "plot", "metrics") if getattr(args, flag)}
    seen: dict[Path, str] = {}
    for flag, path in paths.items():
        check_file_target(f"--{flag}", path)
        key = Path(path).resolve()
        if key in seen:
            raise UsageError(f"--{flag} and --{seen[key]} name the same file {path!r}; give each output its own")
        seen[key] = flag
    if args.plot:
        from matplotlib.figure import Figure

        kinds = Figure().canvas.get_supported_filetypes()
        suffix = Path(args.plot).suffix.lstrip(".").lower()
        if suffix not in kinds:
            raise UsageError(f"--plot must end in one of .{', .'.join(sorted(kinds))}, got {args.plot!r}")
