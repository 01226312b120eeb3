"""Running a campaign: chunks through the compiled batch engine, locally or on Dask, each chunk's results
written atomically as a Parquet file (docs/campaigns.md, "Execution")."""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from furutalab._version import __version__
from furutalab.campaign.spec import PARAMS, STATES, Runs, Spec, expand, group_values, parse_spec
from furutalab.errors import ParameterError

__all__ = ["chunks", "run_chunk", "run_seeds", "run_campaign", "load_results", "CHUNK_DIR"]

CHUNK_DIR = "chunks"


def _arrow() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ParameterError("campaigns write Parquet: pip install 'furutalab[dask]' (pyarrow)") from None
    return pa, pq


def chunks(spec: Spec, runs: Runs) -> list[tuple[int, int]]:
    """``[lo, hi)`` run ranges: each within one (controller, disturbance) block, at most ``spec.chunk`` long."""
    out = []
    key = runs.controller * len(runs.groups) + runs.group
    edges = np.nonzero(np.diff(key))[0] + 1
    for a, b in zip(np.concatenate([[0], edges]), np.concatenate([edges, [runs.n]]), strict=True):
        for lo in range(int(a), int(b), spec.chunk):
            out.append((lo, min(lo + spec.chunk, int(b))))
    return out


@functools.lru_cache(maxsize=16)
def _controller(spec_json: str, index: int) -> Any:
    from furutalab.control.blocks import BLK_SAT
    from furutalab.control.controllers import build
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig

    spec = parse_spec(json.loads(spec_json))
    c = spec.controllers[index]
    if spec.plant in ("nominal", "linear"):
        ctrl = build(c["name"], PendulumParams.preset("paper"), dt=spec.dt, torque_limit=c.get("torque_limit"))
    else:
        rig = Rig.preset(spec.plant)
        ctrl = build(c["name"], rig.params, dt=spec.dt, rig=rig.hardware, torque_limit=c.get("torque_limit"))
    sat = c.get("saturation", True)
    if sat is not True:  # the design's weights stay; only the software limit changes (false: none)
        for b, code in enumerate(ctrl.codes):
            if code == BLK_SAT:
                ctrl.par[ctrl.poff[b]] = 1e12 if sat is False else float(sat)
    return ctrl


def _scenario(spec: Spec, group: tuple[float, ...]) -> Any:
    from furutalab.plant.disturbances import Step, Tap
    from furutalab.sim.simulate import Scenario

    dist: list[Any] = []
    for d, v in zip(spec.disturbances, group[: len(spec.disturbances)], strict=True):
        if d["type"] == "tap":
            dist.append(
                Tap(d.get("axis", "pendulum"), float(d.get("t_start", 1.0)), float(v), float(d.get("width", 0.02)))
            )
        else:
            dist.append(Step(d.get("axis", "pendulum"), float(d.get("t_start", 1.0)), float(v), d.get("t_end")))
    return Scenario(t_final=spec.t_final, dt=spec.dt, substeps=spec.substeps, disturbances=tuple(dist))


def run_seeds(seed: int, lo: int, hi: int) -> np.ndarray:
    """The rig sensor-noise seeds of runs ``lo .. hi - 1`` of a campaign with ``seed``: ``seed * 2**32 + run``,
    distinct for every (campaign seed, run id); ``simulate(rig, ctrl, scenario.replace(seed=s))`` replays a run.

    Examples
    --------
    >>> run_seeds(1, 0, 3).tolist()
    [4294967296, 4294967297, 4294967298]
    """
    return (np.int64(seed) << np.int64(32)) + np.arange(lo, hi, dtype=np.int64)


def run_chunk(
    spec_data: dict[str, Any],
    lo: int,
    controller: int,
    group: int,
    x0: np.ndarray,
    errors: np.ndarray,
    threads: int = 0,
) -> bytes:
    """Run one chunk (its runs' starts and parameter errors; its first run's id ``lo``) and return its results as
    Parquet bytes; ``threads`` > 0 sets the compiled engine's threads for it (one per Dask worker process)."""
    import io

    if threads > 0:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]

    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig
    from furutalab.sim.metrics import wrap_angle
    from furutalab.sim.simulate import simulate_batch

    pa, pq = _arrow()
    spec = parse_spec(spec_data)
    ctrl = _controller(json.dumps(spec_data, sort_keys=True), controller)
    base = PendulumParams.preset("paper") if spec.plant in ("nominal", "linear") else Rig.preset(spec.plant).params
    values = group_values(spec)[group]
    t_c = float(values[-1]) if "friction" in spec.data else None
    plants: list[Any] = []
    hw = None if spec.plant in ("nominal", "linear") else Rig.preset(spec.plant).hardware
    friction = None
    if t_c is not None:
        from furutalab.plant.friction import ArmFriction

        if hw is not None:
            kind = hw.friction.kind if hw.friction is not None else "tanh"
            hw = hw.replace(friction=ArmFriction(kind, T_c=t_c) if t_c > 0 else None)
        elif t_c > 0:
            friction = ArmFriction("tanh", T_c=t_c)
    if spec.plant == "linear":
        from furutalab.plant.model import linearize

        plants = [linearize(base)]
    for e in errors if spec.plant != "linear" else ():
        p = base.replace(**{k: getattr(base, k) * (1.0 + e[i]) for i, k in enumerate(PARAMS) if e[i] != 0.0})
        plants.append(p if hw is None else Rig(p, hw))
    sc = _scenario(spec, values)
    if spec.plant == "linear":  # no fall on a linear plant: a run is judged by where it ends
        sc = sc.replace(fall_angle=None)
    sat = spec.controllers[controller].get("saturation", True)
    if sat is not True and spec.plant in ("nominal", "linear"):  # the plant-side limit follows the software one
        sc = sc.replace(torque_limit=1e12 if sat is False else max(float(sat), sc.torque_limit))
    rec = max(1, sc.n_steps // 200)
    n = x0.shape[0]
    seeds = run_seeds(spec.seed, lo, lo + n)
    fr = friction if hw is None else None
    b = simulate_batch(plants, ctrl, sc, x0=x0, record_every=rec, friction=fr, seeds=seeds)
    phi = wrap_angle(b.x[:, :, 1])
    status = np.asarray(b.status)
    ok = status == "ok"
    end = b.x[:, -1, :]
    caught = ok & (np.abs(wrap_angle(end[:, 1])) < spec.success_band) & (np.abs(end[:, 3]) < 20 * spec.success_band)
    cols: dict[str, Any] = {
        "run": np.arange(lo, lo + n, dtype=np.int64),
        "seed": seeds,
        "controller": np.full(n, spec.controllers[controller]["label"]),
        "group": np.full(n, group, dtype=np.int64),
        "T_c": np.full(n, t_c if t_c is not None else 0.0),
        **{f"{s}0": x0[:, i] for i, s in enumerate(STATES)},
        **{f"d_{k}": errors[:, i] for i, k in enumerate(PARAMS)},
        "status": status.astype(str),
        "caught": caught,
        "phi_peak_rad": np.nanmax(np.abs(phi), axis=1),
        "phi_p2p_rad": np.nanmax(phi, axis=1) - np.nanmin(phi, axis=1),
        "theta_peak_rad": np.nanmax(np.abs(b.x[:, :, 0]), axis=1),
        "phi_end_rad": wrap_angle(end[:, 1]),
        "theta_end_rad": end[:, 0],
    }
    buf = io.BytesIO()
    pq.write_table(pa.table(cols), buf, compression="zstd")
    return buf.getvalue()


def _write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".part-")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _fingerprint(spec: Spec) -> str:
    return hashlib.sha256(json.dumps(spec.data, sort_keys=True).encode()).hexdigest()[:16]


def _prepare(out: Path, spec: Spec, resume: bool, n_runs: int, n_chunks: int) -> Path:
    cdir = out / CHUNK_DIR
    meta = out / "campaign.json"
    if meta.exists():
        old = json.loads(meta.read_text())
        if old.get("fingerprint") != _fingerprint(spec):
            raise ParameterError(f"{str(out)!r} holds another campaign ({old.get('name')!r}); use another --out")
        if not resume and any(cdir.glob("chunk-*.parquet")):
            raise ParameterError(f"{str(out)!r} already holds results of this campaign; pass --resume to finish it")
    cdir.mkdir(parents=True, exist_ok=True)
    for stale in cdir.glob(".part-*"):  # a chunk that was being written when the last run was killed
        stale.unlink(missing_ok=True)
    from furutalab._io import atomic_write_text

    atomic_write_text(out / "spec.json", json.dumps(spec.data, indent=2, sort_keys=True))
    atomic_write_text(meta, json.dumps({"name": spec.name, "fingerprint": _fingerprint(spec), "version": __version__,
                                        "runs": n_runs, "chunks": n_chunks}, indent=2))  # fmt: skip
    return cdir


def _warm(spec_data: dict[str, Any]) -> None:
    """Compile (or load from the cache) the kernels and build the controllers, before any chunk."""
    spec = parse_spec(spec_data)
    for i in range(len(spec.controllers)):
        _controller(json.dumps(spec_data, sort_keys=True), i)


def run_campaign(
    spec: Spec, out: str | Path, *, resume: bool = False, dask: str | None = None, progress: bool = True
) -> dict[str, Any]:
    """Run every chunk of ``spec`` not yet in ``out`` (locally, or on a Dask cluster); returns a summary."""
    from tqdm import tqdm

    runs = expand(spec)
    parts = chunks(spec, runs)
    cdir = _prepare(Path(out), spec, resume, runs.n, len(parts))
    todo = [(i, lo, hi) for i, (lo, hi) in enumerate(parts) if not (cdir / f"chunk-{i:05d}.parquet").exists()]
    args = [(spec.data, lo, int(runs.controller[lo]), int(runs.group[lo]), runs.x0[lo:hi], runs.errors[lo:hi])
            for _, lo, hi in todo]  # fmt: skip
    bar = tqdm(total=len(parts), initial=len(parts) - len(todo), unit="chunk", disable=not progress)
    if dask is None:
        _warm(spec.data)
        for (i, _, _), a in zip(todo, args, strict=True):
            _write(cdir / f"chunk-{i:05d}.parquet", run_chunk(*a))
            bar.update()
    else:
        _on_dask(dask, spec, todo, args, cdir, bar)
    bar.close()
    return {"runs": runs.n, "chunks": len(parts), "ran": len(todo)}


def _client(address: str) -> Any:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ParameterError("--dask needs dask.distributed: pip install 'furutalab[dask]'") from None
    if address.startswith("local:"):
        n = address.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise ParameterError(f"--dask local:N needs N >= 1 worker processes, got {address!r}")
        cluster = LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster), cluster
    if address.startswith("tcp://"):
        return Client(address), None
    raise ParameterError(f"--dask must be local:N or tcp://HOST:PORT, got {address!r}")


def _on_dask(address: str, spec: Spec, todo: list[Any], args: list[Any], cdir: Path, bar: Any) -> None:
    from dask.distributed import as_completed

    client, cluster = _client(address)
    try:
        client.run(_warm, spec.data)  # every worker compiles before any chunk is queued on it
        futures = {client.submit(run_chunk, *a, 1, pure=False): i for (i, _, _), a in zip(todo, args, strict=True)}
        for fut in as_completed(futures):
            _write(cdir / f"chunk-{futures[fut]:05d}.parquet", fut.result())
            bar.update()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def load_results(out: str | Path) -> dict[str, np.ndarray]:
    """Every finished chunk of a campaign directory, concatenated: column name -> array."""
    pa, pq = _arrow()
    files = sorted((Path(out) / CHUNK_DIR).glob("chunk-*.parquet"))
    if not files:
        raise ParameterError(f"{str(out)!r} holds no campaign results (no {CHUNK_DIR}/chunk-*.parquet)")
    t = pa.concat_tables([pq.read_table(f) for f in files])
    return {c: t.column(c).to_numpy(zero_copy_only=False) for c in t.column_names}
