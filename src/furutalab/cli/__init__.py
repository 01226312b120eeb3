"""Command line: ``furutalab reproduce | info | simulate | experiment | dob-analysis | animate | identify | excite |
validate | export | run | plot | campaign | campaign-report | tune | warmup | bringup``.

Every command is a thin shell over the API: a module per command group (:mod:`furutalab.cli.model`,
:mod:`~furutalab.cli.paper`, :mod:`~furutalab.cli.ident`, :mod:`~furutalab.cli.export`, :mod:`~furutalab.cli.hw`,
:mod:`~furutalab.cli.campaign`, :mod:`~furutalab.cli.warmup`), each adding its parsers and handlers. Building
the parser imports only :mod:`furutalab.catalog`, so ``--help`` and argument errors are fast.

Errors print as one line; the exit code is 2 for usage errors, 1 for runtime errors, 130 after SIGINT and 143
after SIGTERM. ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import traceback
import warnings
from collections.abc import Sequence
from typing import Any

from furutalab._version import __version__
from furutalab.cli import bringup, campaign, export, hw, ident, model, paper, tune, warmup
from furutalab.cli.common import Parser
from furutalab.errors import FurutalabError, UsageError

__all__ = ["main", "entry", "build_parser", "Terminated"]


def build_parser() -> argparse.ArgumentParser:
    """The command line's parser; it imports only :mod:`furutalab.catalog`, so ``--help`` is fast.

    Returns
    -------
    argparse.ArgumentParser
        The ``furutalab`` parser with every sub-command.
    """
    ap = Parser(prog="furutalab", description="Robust control of rotary inverted pendulums (Choi & Kim 2003).")
    ap.add_argument("--version", action="version", version=f"furutalab {__version__}")
    ap.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=Parser)
    for group in (model, paper, ident, export, hw, campaign, tune, warmup, bringup):
        group.add_parsers(sub)
    return ap


def _one_line_warning(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
    print(f"furutalab: warning: {message}", file=sys.stderr)


class Terminated(KeyboardInterrupt):
    """SIGTERM, taken like SIGINT: the command stops where it is, writes nothing half-done, and exits 143."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated()


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Any:
    """Within the block SIGTERM raises :class:`Terminated` (in the main thread only; elsewhere unchanged)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0 done, 1 runtime error, 2 usage error, 130 after SIGINT, 143 after SIGTERM.
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list
    try:
        args = build_parser().parse_args(args_list)
        with warnings.catch_warnings(), _sigterm_as_interrupt():
            warnings.showwarning = _one_line_warning
            return int(args.func(args))
    except Terminated:
        print("furutalab: terminated (SIGTERM); nothing half-written was left", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("furutalab: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`| head`); nothing more can be printed. Files were written atomically.
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - keep the interpreter from failing on exit
        return 0
    except UsageError as exc:
        if debug:
            traceback.print_exc()
        msg = str(exc)
        print(msg if msg.startswith("furutalab") else f"furutalab: error: {msg}", file=sys.stderr)
        return 2
    except (FurutalabError, OSError) as exc:
        if debug:
            traceback.print_exc()
        print(f"furutalab: error: {exc}", file=sys.stderr)
        return 1
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0)


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":  # python -m furutalab.cli
    entry()
