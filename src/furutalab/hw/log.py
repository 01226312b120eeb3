"""Run logs: every sample streamed to CSV by a writer thread, and a summary JSON (docs/hardware.md, "Recordings").

The CSV is what ``furutalab identify --data`` reads: ``# key = value`` metadata lines, then a header that starts
``t,u,theta,phi`` (s, N m applied, rad, rad) and goes on with the commanded torque, the sensor filter's rates, the
controller's signals, the safety flags and the timing. The real-time loop only formats a row and puts it on a
bounded queue; a writer thread writes the rows in whole lines and flushes them in batches (every 50 ms, at most
``block`` rows a write; no ``fsync`` until :meth:`RunLog.close`), so a crash or Ctrl-C loses at most what the OS had
not yet written, and the file still parses.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from furutalab._io import atomic_write_text

__all__ = ["RunLog", "LOG_COLUMNS", "QUEUE_ROWS"]

#: the fixed columns, before the controller's signals
LOG_COLUMNS = ("t", "u", "theta", "phi", "u_cmd", "current", "safety", "start_error_us", "compute_us", "missed")
#: the writer's queue holds this many rows (a minute at 1 kHz); a full queue makes the loop wait (counted)
QUEUE_ROWS = 65536
#: the writer writes what has gathered this often [s]
WRITE_EVERY_S = 0.05


class RunLog:
    """A streamed CSV log of a run plus its summary JSON (``<log>.json``), written by a thread off the loop.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    signals : sequence of str
        The controller's signal names (extra columns after the standard ones).
    meta : dict
        Written as ``# key = value`` header lines (``dt`` among them).
    block : int
        Rows the writer gathers before it writes (no fsync until :meth:`close`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> log = RunLog(d / "r.csv", (), {"dt": 0.001})
    >>> log.add((0.0,) * 10, ())
    >>> log.close({"samples": 1}).name, log.rows
    ('r.csv.json', 1)
    """

    def __init__(self, path: str | Path, signals: Sequence[str], meta: dict[str, float], block: int = 250) -> None:
        self.path = Path(path)
        self.signals = tuple(signals)
        self.block = block
        self.rows = 0
        self.waits = 0  # rows for which the loop had to wait for the writer
        self._q: queue.Queue[str | None] = queue.Queue(QUEUE_ROWS)
        self._f: TextIO = open(self.path, "w", encoding="utf-8", newline="\n")  # noqa: SIM115 - closed in close()
        for k, v in meta.items():
            self._f.write(f"# {k} = {v!r}\n")
        self._f.write(",".join((*LOG_COLUMNS, *self.signals)) + "\n")
        self._f.flush()
        self.error: BaseException | None = None
        self._priority: int | None = None
        self._cpu: int | None = None
        self._thread = threading.Thread(target=self._write, name="furutalab-log", daemon=True)
        self._thread.start()

    def add(self, values: Sequence[float], signals: Sequence[float]) -> None:
        """Queue one row (formatted here, written by the writer thread).

        Parameters
        ----------
        values : sequence of float
            The standard columns, :data:`LOG_COLUMNS`.
        signals : sequence of float
            The controller's signals, in the order of ``signals``.
        """
        row = ",".join(f"{v:.9g}" for v in (*values, *signals)) + "\n"
        self.rows += 1
        try:
            self._q.put_nowait(row)
        except queue.Full:
            self.waits += 1
            self._q.put(row)

    def boost(self, priority: int, cpu: int | None = None) -> None:
        """Run the writer thread at ``SCHED_FIFO`` ``priority`` from its next batch on (below the loop's).

        A writer preempted while it holds the interpreter lock would stall the loop: on another CPU, another
        process's real-time task could preempt it for as long as it computes. On the loop's own CPU it runs only
        while the loop sleeps, and the loop, above it, takes the lock back at once.

        Parameters
        ----------
        priority : int
            The ``SCHED_FIFO`` priority.
        cpu : int, optional
            Pin the writer to this CPU (the loop's).
        """
        self._priority, self._cpu = priority, cpu

    def _write(self) -> None:
        from furutalab.hw.realtime import fifo_thread

        done, boosted = False, False
        while not done:
            if self._priority is not None and not boosted:
                boosted = fifo_thread(self._priority)
                if self._cpu is not None:
                    with contextlib.suppress(OSError, AttributeError):
                        os.sched_setaffinity(0, {self._cpu})  # this thread only
            rows = [self._q.get()]
            while rows[-1] is not None and len(rows) < self.block:
                try:
                    rows.append(self._q.get_nowait())
                except queue.Empty:
                    break
            done = rows[-1] is None
            try:
                self._f.write("".join(r for r in rows if r is not None))
                self._f.flush()
            except OSError as exc:  # reported in the summary by close()
                self.error = exc
            if not done and self._q.empty():
                time.sleep(WRITE_EVERY_S)  # let rows gather: one write a batch, not a wake-up a row

    def close(self, summary: dict[str, Any]) -> Path:
        """Write the queued rows, fsync and close the CSV, and write the summary JSON atomically.

        Parameters
        ----------
        summary : dict
            The run's summary.

        Returns
        -------
        Path
            The summary JSON's path.
        """
        self._q.put(None)
        self._thread.join()
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()
        if self.error is not None:
            summary = {**summary, "log_error": str(self.error)}
        return atomic_write_text(self.path.with_suffix(self.path.suffix + ".json"), json.dumps(summary, indent=2))
