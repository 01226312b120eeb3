"""Run logs: every sample streamed to CSV in blocks, and a summary JSON (docs/hardware.md, "Recordings").

The CSV is what ``furutalab identify --data`` reads: ``# key = value`` metadata lines, then a header that
starts ``t,u,theta,phi`` (s, N m applied, rad, rad) and goes on with the commanded torque, the sensor filter's
rates, the controller's signals, the safety flags and the timing. Rows are written in whole lines and flushed
every ``block`` samples, so a crash or Ctrl-C loses at most the last block and the file still parses.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from furutalab._io import atomic_write_text

__all__ = ["RunLog", "LOG_COLUMNS"]

#: the fixed columns, before the controller's signals
LOG_COLUMNS = ("t", "u", "theta", "phi", "u_cmd", "current", "safety", "start_error_us", "compute_us", "missed")


class RunLog:
    """A streamed CSV log of a run plus its summary JSON (``<log>.json``)."""

    def __init__(self, path: str | Path, signals: Sequence[str], meta: dict[str, float], block: int = 250) -> None:
        self.path = Path(path)
        self.signals = tuple(signals)
        self.block = block
        self._rows: list[str] = []
        self.rows = 0
        self._f: TextIO = open(self.path, "w", encoding="utf-8", newline="\n")  # noqa: SIM115 - closed in close()
        for k, v in meta.items():
            self._f.write(f"# {k} = {v!r}\n")
        self._f.write(",".join((*LOG_COLUMNS, *self.signals)) + "\n")
        self._f.flush()

    def add(self, values: Sequence[float], signals: Sequence[float]) -> None:
        self._rows.append(",".join(f"{v:.9g}" for v in (*values, *signals)) + "\n")
        self.rows += 1
        if len(self._rows) >= self.block:
            self.flush()

    def flush(self) -> None:
        if self._rows:
            self._f.write("".join(self._rows))
            self._rows.clear()
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self, summary: dict[str, Any]) -> Path:
        """Flush the last block, close the CSV and write the summary JSON atomically; returns its path."""
        self.flush()
        self._f.close()
        return atomic_write_text(self.path.with_suffix(self.path.suffix + ".json"), json.dumps(summary, indent=2))
