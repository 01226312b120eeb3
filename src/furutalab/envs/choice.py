"""The measured choice between a batch's serial and parallel kernel (docs/envs.md, "Threading").

The two step kernels of a batch compute the same bits (each environment's arithmetic is the same whichever thread
runs it), so which one runs is a matter of speed only, and the speed depends on what else holds the cores: on idle
cores two threads step a large batch nearly twice as fast, while another CPU-bound process makes the parallel
kernel's threads wait for each other (it then lost at most batch sizes measured, by up to a factor 100).
:class:`KernelChoice` therefore times both kernels on the batch's own calls and keeps the faster, measuring again
every few seconds.

A process forked from one whose numba threads had started keeps to the serial kernel (numba's OpenMP threads are
not safe across ``fork``); the fork is seen if this module was imported before it (it is, by any batch).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from typing import Any

__all__ = ["KernelChoice", "threads_usable"]

#: timed calls of each kernel per measurement
PROBES = 5
#: seconds between two measurements, at first; doubled (up to :data:`MAX_RECHECK_S`) each time the parallel kernel
#: chosen slowed down before the next one
RECHECK_S = 5.0
MAX_RECHECK_S = 60.0
#: the least seconds between two measurements when the parallel kernel in use slows down, and at least this many
#: times as long as the last measurement took (which bounds the time spent measuring to a fifth)
MIN_GAP_S = 0.05
GAP_FACTOR = 4.0
#: calls of the parallel kernel in use whose median is watched
WATCH = 5
#: how much faster (per environment stepped) the parallel kernel must be to be chosen: it takes twice the CPU time
GAIN = 1.1

_inherited = [False]


def _numba_threads_started() -> bool:
    numba = sys.modules.get("numba")
    if numba is None:
        return False
    try:
        numba.threading_layer()
    except ValueError:  # "Threading layer is not initialized."
        return False
    return True


def _after_fork_in_child() -> None:
    _inherited[0] = _inherited[0] or _numba_threads_started()


os.register_at_fork(after_in_child=_after_fork_in_child)


def threads_usable() -> bool:
    """Whether this process may start numba's threads: not a child forked after they had started.

    Returns
    -------
    bool
        False in a process forked from one that had started numba's threads.

    Examples
    --------
    >>> threads_usable()
    True
    """
    return not _inherited[0]


class KernelChoice:
    """Call the faster of two kernels that compute the same results, measured on the calls themselves.

    A measurement starts with an untimed call of the kernel not in use (waking its threads; the first measurement
    also calls the other untimed, which loads it), then alternates ``probes`` timed calls of each (the serial
    kernel in CPU time, the parallel one in wall-clock time), and keeps the parallel kernel only if even its second
    slowest call per unit of work beats the serial kernel's median ``gain`` times (its threads stall whenever
    another process takes a core, so under changing load its fast calls are not enough). The first call starts a
    measurement, and so does the first call ``recheck_s`` seconds after the last one ended. While the parallel
    kernel is in use, the median of its last ``watch`` calls is compared with the serial kernel's measured median,
    and once it no longer beats it, the kernels are measured again (at the earliest ``min_gap_s`` and
    :data:`GAP_FACTOR` times the last measurement's duration after it); a parallel choice undone that way doubles
    the time to the next measurement, up to :data:`MAX_RECHECK_S`, and one that lasts until the next measurement
    resets it.

    Parameters
    ----------
    serial, parallel : callable
        The kernels, called with the same arguments.
    probes : int
        Timed calls of each kernel per measurement.
    recheck_s : float
        Seconds between measurements, at first.
    min_gap_s : float
        The least seconds between measurements.
    watch : int
        The calls of the kernel in use whose median is compared.
    gain : float
        The speed-up the parallel kernel needs to be chosen.
    clock : callable
        The wall clock [s], which times the parallel kernel.
    cpu_clock : callable
        The calling thread's CPU time [s], which times the serial kernel: what it takes when it is not preempted,
        so that a load that preempts it does not make the parallel kernel look faster than it is.

    Attributes
    ----------
    choice : int
        The kernel in use: 0 serial, 1 parallel.
    calls : list of int
        Calls of each kernel so far.
    measured : list of float
        The time per unit of work [s] of each kernel at the last measurement (the serial kernel's median, the
        parallel kernel's second slowest; inf before).

    Examples
    --------
    >>> ch = KernelChoice(lambda x: x.append("s"), lambda x: x.append("p"), probes=1)
    >>> out = []
    >>> for _ in range(4):
    ...     ch(1.0, out)
    >>> len(out), ch.calls[0] + ch.calls[1]
    (4, 4)
    """

    def __init__(self, serial: Callable[..., Any], parallel: Callable[..., Any], *, probes: int = PROBES,
                 recheck_s: float = RECHECK_S, min_gap_s: float = MIN_GAP_S, watch: int = WATCH, gain: float = GAIN,
                 clock: Callable[[], float] = time.perf_counter,
                 cpu_clock: Callable[[], float] = time.thread_time) -> None:  # fmt: skip
        self.kernels = (serial, parallel)
        self.probes, self.watch, self.gain, self.clock = int(probes), int(watch), float(gain), clock
        self._clocks = (cpu_clock, clock)
        self.recheck_s, self.min_gap_s = float(recheck_s), float(min_gap_s)
        self.choice = 0
        self.calls = [0, 0]
        self.measured = [math.inf, math.inf]
        self._plan: list[tuple[int, bool]] = []
        self._times: tuple[list[float], list[float]] = ([], [])
        self._recent: list[float] = []
        self._last = self._next = -math.inf
        self._began = self._gap = 0.0
        self._wait, self._early = self.recheck_s, False

    @property
    def measuring(self) -> bool:
        """Whether a measurement is under way."""
        return bool(self._plan)

    def _wins(self, serial: float, parallel: float) -> int:
        """The kernel chosen for these times per unit of work."""
        return 1 if parallel * self.gain < serial else 0

    def _due(self, now: float) -> bool:
        if now >= self._next:
            self._early = False
            return True
        if self.choice == 0 or len(self._recent) < self.watch or now < self._last + self._gap:
            return False
        self._early = self._wins(self.measured[0], _median(self._recent)) == 0
        return self._early

    def _start(self, now: float) -> None:
        self._began = now
        cold = [k for k in (0, 1) if k != self.choice or not self.calls[k]]
        self._plan = [(k, False) for k in cold] + [(k, True) for _ in range(self.probes) for k in (0, 1)]
        self._times = ([], [])

    def _decide(self) -> None:
        par = sorted(self._times[1])
        self.measured = [_median(self._times[0]), par[-2] if len(par) > 1 else par[0]]
        was, self.choice = self.choice, self._wins(*self.measured)
        if self._early and self.choice == 0:
            self._wait = min(2.0 * self._wait, max(MAX_RECHECK_S, self.recheck_s))
        elif not self._early and was == 1:
            self._wait = self.recheck_s
        self._recent = []
        self._last = self.clock()
        self._gap = max(self.min_gap_s, GAP_FACTOR * (self._last - self._began))
        self._next = self._last + self._wait

    def __call__(self, work: float, *args: Any) -> None:
        """Run the kernel in use (or the next of a measurement) on ``args``.

        Parameters
        ----------
        work : float
            The call's work (e.g. the environments stepped), to compare calls of different sizes.
        *args
            The kernel's arguments.
        """
        t0 = self.clock()
        if _inherited[0]:  # forked after numba's threads started: serial from now on
            self._plan, self.choice, self._next, self._last = [], 0, math.inf, math.inf
        elif not self._plan and self._due(t0):
            self._start(t0)
        k, timed = self._plan.pop(0) if self._plan else (self.choice, False)
        clock = self._clocks[k]
        t0 = clock()
        self.kernels[k](*args)
        dt = (clock() - t0) / max(work, 1.0)
        self.calls[k] += 1
        if timed:
            self._times[k].append(dt)
            if not self._plan:
                self._decide()
        elif not self._plan and k == self.choice == 1:
            self._recent = [*self._recent[1 - self.watch :], dt] if self.watch > 1 else [dt]


def _median(t: list[float]) -> float:
    return sorted(t)[len(t) // 2]
