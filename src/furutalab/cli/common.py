"""What every command shares: the parser that turns argparse errors into :class:`UsageError`, the parameters a
``--preset`` names, output checks and table printing."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, NoReturn

from furutalab.errors import UsageError

__all__ = ["Parser", "params_of", "print_table", "write_metrics_csv", "check_outputs"]


class Parser(argparse.ArgumentParser):
    """argparse, with its errors raised as :class:`UsageError` (one line, exit 2) instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def params_of(args: argparse.Namespace) -> Any:
    """The mechanical parameters of a parameter preset or of a rig preset (``paper-rig``, ``qube-servo-2``...)."""
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig, rig_names

    if args.preset in rig_names():
        return Rig.preset(args.preset).params
    return PendulumParams.preset(args.preset)


def print_table(rows: dict[str, dict[str, float]]) -> None:
    """Print a metrics table, one row per controller."""
    keys = list(next(iter(rows.values())).keys())
    print("controller  " + "  ".join(f"{k:>18s}" for k in keys))
    for name, m in rows.items():
        print(f"{name:10s}  " + "  ".join(f"{m[k]:18.4g}" for k in keys))


def write_metrics_csv(path: str | Path, rows: dict[str, dict[str, float]]) -> Path:
    """Write a metrics table (one row per controller) as CSV, atomically."""
    from furutalab._io import atomic_write_text

    keys = list(next(iter(rows.values())).keys())
    lines = ["controller," + ",".join(keys)]
    lines += [name + "," + ",".join(f"{m[k]:.6g}" for k in keys) for name, m in rows.items()]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def check_outputs(args: argparse.Namespace) -> None:
    """Output paths of ``simulate``: distinct, and of a kind that can be written, checked before the run."""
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
