"""Running a campaign: chunks through the compiled batch engine, locally or on Dask, each chunk's results
written atomically as a Parquet file with its manifest (docs/campaigns.md, "Execution")."""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from furutalab._version import __version__
from furutalab.campaign.batch import run_chunk, run_seeds, simulate_runs
from furutalab.campaign.spec import Spec, expand, group_values, parse_spec
from furutalab.campaign.store import CHUNK_DIR, chunks, fingerprint, load_results, prepare, write_chunk
from furutalab.errors import MissingDependencyError, ParameterError, SimulationError

__all__ = ["run_campaign", "load_results", "warm", "CHUNK_DIR", "WORKER_TIMEOUT_S"]

#: how long a campaign waits for the first Dask worker to join [s]
WORKER_TIMEOUT_S = 60.0


def _arrow() -> None:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise MissingDependencyError("campaigns write Parquet: pip install 'furutalab[dask]' (pyarrow)") from None


def warm(spec_data: dict[str, Any]) -> str:
    """Compile (or load from the kernel cache) the kernels a chunk of this spec needs, and build its controllers.

    It runs one run of every controller entry, in the first and the last disturbance group, on this process
    (each Dask worker runs it before any chunk is queued on it).

    Parameters
    ----------
    spec_data : dict
        The campaign's ``Spec.data``.

    Returns
    -------
    str
        This process's furutalab version (the campaign refuses workers of another version).
    """
    spec = parse_spec(spec_data)
    x0, groups = np.zeros((1, 4)), len(group_values(spec))
    for c in range(len(spec.controllers)):
        for g in sorted({0, groups - 1}):  # friction off and on take different loops
            simulate_runs(spec, c, g, x0, np.zeros((1, 7)), run_seeds(spec.seed, 0, 1))
    return __version__


def run_campaign(
    spec: Spec, out: str | Path, *, resume: bool = False, dask: str | None = None, progress: bool = True,
    retries: int = 2,
) -> dict[str, Any]:  # fmt: skip
    """Run every chunk of ``spec`` not yet (verified) in ``out``, locally or on a Dask cluster.

    ``campaign.json`` is written only once the executor is up (the cluster joined, the kernels compiled); each
    chunk is written atomically with its manifest as it completes (:func:`furutalab.campaign.store.write_chunk`),
    so an interrupted campaign loses only the chunks in flight and ``resume=True`` finishes it.

    Parameters
    ----------
    spec : Spec
        The campaign.
    out : str or Path
        The campaign directory.
    resume : bool, optional
        Finish a campaign ``out`` already holds results of (else that is refused).
    dask : str, optional
        ``"local:N"`` (a local cluster of N worker processes, 1..256) or ``"tcp://HOST:PORT"`` (a running
        scheduler); None runs the chunks in this process.
    progress : bool, optional
        Show a progress bar of the chunks (tqdm, on stderr).
    retries : int, optional
        How often Dask resubmits a chunk whose worker was lost.

    Returns
    -------
    dict
        ``runs`` (the campaign's runs), ``chunks`` (its chunks) and ``ran`` (the chunks run by this call).

    Raises
    ------
    MissingDependencyError
        pyarrow (or, with ``dask``, dask.distributed) is not installed.
    ParameterError
        A malformed ``dask`` address, or ``out`` holds another campaign (:func:`furutalab.campaign.store.prepare`).
    SimulationError
        The scheduler cannot be reached, no worker joined within :data:`WORKER_TIMEOUT_S`, or a worker runs
        another furutalab version.

    Examples
    --------
    >>> import tempfile
    >>> from furutalab.campaign.spec import parse_spec
    >>> spec = parse_spec({"controllers": ["lq"], "plant": "linear", "t_final": 1.0, "chunk": 2,
    ...                    "initial": {"phi": {"values": [0.05, 0.1, 0.15]}}})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     summary = run_campaign(spec, tmp, progress=False)
    ...     res = load_results(tmp)
    >>> summary, res["phi0"].tolist(), res["caught"].tolist()
    ({'runs': 3, 'chunks': 2, 'ran': 2}, [0.05, 0.1, 0.15], [True, True, True])
    """
    from tqdm import tqdm

    _arrow()
    runs = expand(spec)
    parts = chunks(spec, runs)
    out = Path(out)
    fp = fingerprint(spec, runs)
    executor = _Dask(dask, spec, retries) if dask is not None else None
    try:
        if executor is None:
            warm(spec.data)
        todo = prepare(out, spec, runs, parts, resume)
        args = {i: (spec.data, parts[i][0], int(runs.controller[parts[i][0]]), int(runs.group[parts[i][0]]),
                    runs.x0[slice(*parts[i])], runs.errors[slice(*parts[i])]) for i in todo}  # fmt: skip
        bar = tqdm(total=len(parts), initial=len(parts) - len(todo), unit="chunk", disable=not progress)
        if executor is None:
            for i in todo:
                write_chunk(out, i, *parts[i], run_chunk(*args[i]), fp)
                bar.update()
        else:

            def done(i: int, data: bytes) -> None:
                write_chunk(out, i, *parts[i], data, fp)
                bar.update()

            executor.run(args, done, fp)
        bar.close()
    finally:
        if executor is not None:
            executor.close()
    return {"runs": runs.n, "chunks": len(parts), "ran": len(todo)}


_TCP = re.compile(r"tcp://[A-Za-z0-9.\-\[\]:]+:\d{1,5}")


class _Dask:
    """A Dask client (a LocalCluster for ``local:N``) whose workers are version-checked and warmed up."""

    def __init__(self, address: str, spec: Spec, retries: int) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise MissingDependencyError("--dask needs dask.distributed: pip install 'furutalab[dask]'") from None
        self.cluster, self.retries = None, retries
        if address.startswith("local:"):
            n = address.split(":", 1)[1]
            if not n.isdigit() or not 1 <= int(n) <= 256:
                raise ParameterError(f"--dask local:N needs N in 1..256 worker processes, got {address!r}")
            self.cluster = LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True, host="127.0.0.1",
                                        dashboard_address="127.0.0.1:0")  # fmt: skip
            self.client = Client(self.cluster)
        elif _TCP.fullmatch(address):
            try:
                self.client = Client(address, timeout=f"{WORKER_TIMEOUT_S}s")
            except OSError as exc:
                raise SimulationError(f"--dask: cannot reach the scheduler at {address}: {exc}") from None
        else:
            raise ParameterError(f"--dask must be local:N or tcp://HOST:PORT, got {address!r}")
        try:
            self._start(spec)
        except BaseException:
            self.close()
            raise

    def _start(self, spec: Spec) -> None:
        try:
            self.client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
        except TimeoutError:
            raise SimulationError(f"--dask: no worker joined the scheduler within {WORKER_TIMEOUT_S:.0f} s "
                                  "(start `dask worker tcp://HOST:PORT` on the machines)") from None  # fmt: skip
        services = self.client.scheduler_info().get("services", {})
        link = self.client.dashboard_link if "dashboard" in services else "none (pip install bokeh for one)"
        print(
            f"campaign: Dask scheduler {self.client.scheduler_info().get('address')}, dashboard {link}", file=sys.stderr
        )
        versions = self.client.run(warm, spec.data)  # every worker compiles before any chunk is queued on it
        other = {w: v for w, v in versions.items() if v != __version__}
        if other:
            raise SimulationError(f"--dask: workers run another furutalab ({other}), this is {__version__}")

    def run(self, args: dict[int, tuple[Any, ...]], done: Any, fp: str) -> None:
        """Submit every chunk (key ``chunk-FP-N``: deterministic, so a resubmission is the same task), write each
        as it completes and release it, so a lost worker never forces recomputing a chunk already written."""
        from dask.distributed import as_completed

        keys = {f"chunk-{fp}-{i:05d}": i for i in args}
        futs = [self.client.submit(run_chunk, *args[i], 1, key=k, retries=self.retries, pure=False)
                for k, i in keys.items()]  # fmt: skip
        ac = as_completed(futs)
        del futs
        for fut in ac:
            done(keys[fut.key], fut.result())
            fut.release()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
