"""Real-time measures for the loop's thread where the OS allows them (docs/hardware.md, "Real time").

:func:`realtime` asks for ``SCHED_FIFO`` scheduling (priority 10, for the calling thread only), locks the
process's memory (``mlockall``), pins the thread to the last CPU, freezes and disables the garbage collector,
and shortens the interpreter's thread switch interval (:data:`SWITCH_S`); it reports which of these were
applied, warns once (one line) about those that were not, and undoes them all on exit.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import os
import sys
from collections.abc import Iterator
from typing import Any

__all__ = ["realtime", "FIFO_PRIORITY", "SWITCH_S", "fifo_thread"]

#: the SCHED_FIFO priority asked for (as ``chrt -f 10``)
FIFO_PRIORITY = 10
#: the interpreter's thread switch interval during a run [s] (CPython's default is 5 ms): how long the loop may wait
#: for the interpreter lock held by the log's writer thread before the writer is asked to hand it over
SWITCH_S = 1e-4
_MCL_CURRENT, _MCL_FUTURE = 1, 2


def _libc() -> Any:
    name = ctypes.util.find_library("c")
    return ctypes.CDLL(name, use_errno=True) if name else None


def fifo_thread(priority: int) -> bool:
    """Ask for ``SCHED_FIFO`` at ``priority`` for the calling thread only.

    For a helper thread of the loop, e.g. the log's writer, so that it is not preempted while it holds the
    interpreter lock the loop waits for.

    Parameters
    ----------
    priority : int
        The ``SCHED_FIFO`` priority (1..99).

    Returns
    -------
    bool
        Whether it was granted.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError):
        return False
    return True


def _fifo(priority: int) -> tuple[Any, str | None]:
    if not hasattr(os, "sched_setscheduler"):
        return None, "SCHED_FIFO (not on this OS)"
    try:
        old = (os.sched_getscheduler(0), os.sched_getparam(0))
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        return None, f"SCHED_FIFO ({exc.strerror})"
    return old, None


def _mlock(libc: Any) -> tuple[bool, str | None]:
    if libc is None or not hasattr(libc, "mlockall"):
        return False, "mlockall (no libc)"
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
        return False, f"mlockall ({os.strerror(ctypes.get_errno())})"
    return True, None


def _pin(which: str) -> tuple[Any, str | None]:
    if not hasattr(os, "sched_setaffinity"):
        return None, "CPU affinity (not on this OS)"
    try:
        old = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {max(old) if which == "last" else min(old)})
    except OSError as exc:
        return None, f"CPU affinity ({exc.strerror})"
    return old, None


@contextlib.contextmanager
def realtime(enabled: bool = True, *, cpu: str = "last", priority: int = FIFO_PRIORITY,
             quiet: bool = False) -> Iterator[dict[str, Any]]:  # fmt: skip
    """Apply the real-time measures for the ``with`` block: SCHED_FIFO, mlockall, CPU pinning, the GC frozen.

    Parameters
    ----------
    enabled : bool
        False: apply nothing.
    cpu : str
        Pin the calling thread to the ``"last"`` or the ``"first"`` CPU the process may use.
    priority : int
        The ``SCHED_FIFO`` priority asked for.
    quiet : bool
        No warning for the measures that could not be applied.

    Yields
    ------
    dict
        What was applied (for the run's summary): ``sched_fifo`` (the priority, or False), ``mlockall``,
        ``cpu`` (the CPU, or None), ``gc``, ``gil_switch_us``. Everything is undone when the block ends.

    Examples
    --------
    >>> with realtime(False) as applied:
    ...     applied
    {'sched_fifo': False, 'mlockall': False, 'cpu': None, 'gc': 'on'}
    """
    applied: dict[str, Any] = {"sched_fifo": False, "mlockall": False, "cpu": None, "gc": "on"}
    if not enabled:
        yield applied
        return
    libc = _libc()
    fifo, e1 = _fifo(priority)
    locked, e2 = _mlock(libc)
    cpus, e3 = _pin(cpu)
    gc_was = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    switch_was = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_S)  # a thread holding the interpreter lock hands it over this soon
    applied.update(sched_fifo=fifo is not None and priority, mlockall=locked, gc="frozen, disabled",
                   gil_switch_us=round(SWITCH_S * 1e6),
                   cpu=os.sched_getaffinity(0).pop() if cpus else None)  # fmt: skip
    missing = [e for e in (e1, e2, e3) if e]
    if missing:
        applied["not_applied"] = missing
    if missing and not quiet:
        print(f"furutalab: warning: real-time measures not applied: {'; '.join(missing)}; the loop's timing may "
              "suffer", file=sys.stderr)  # fmt: skip
    try:
        yield applied
    finally:
        sys.setswitchinterval(switch_was)
        if gc_was:
            gc.enable()
        gc.unfreeze()
        with contextlib.suppress(OSError):
            if cpus:
                os.sched_setaffinity(0, cpus)
            if fifo is not None:
                os.sched_setscheduler(0, fifo[0], fifo[1])
        if locked:
            libc.munlockall()
