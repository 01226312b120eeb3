"""A campaign directory: its fingerprint, the chunks and their manifests, and the checks that keep two
campaigns, two versions or a truncated chunk from ever mixing (docs/campaigns.md, "Resuming").

``DIR/campaign.json`` names the campaign (fingerprint, version, runs, chunk layout); ``DIR/chunks/chunk-N.parquet``
holds chunk N's results and ``chunk-N.json`` its manifest: the fingerprint, the version, the run range, the row
count and the SHA-256 of the Parquet bytes. A chunk is done only when its manifest matches all of them.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from furutalab._io import atomic_write, atomic_write_text
from furutalab._version import __version__
from furutalab.campaign.spec import Runs, Spec, parse_spec
from furutalab.errors import ParameterError

__all__ = ["CHUNK_DIR", "fingerprint", "chunks", "prepare", "write_chunk", "done_chunks", "load_results",
           "campaign_status", "load_spec_of"]  # fmt: skip

CHUNK_DIR = "chunks"
_IGNORED = ("name", "description", "chunk")  # keys that do not change any run


def _canonical(v: Any) -> Any:
    """Numbers as floats (``3`` and ``3.0`` are the same campaign), tables with sorted keys (by json.dumps)."""
    if isinstance(v, dict):
        return {k: _canonical(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_canonical(x) for x in v]
    if isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    return v


def fingerprint(spec: Spec, runs: Runs) -> str:
    """The SHA-256 of the canonical campaign: what defines its runs, and the expanded runs' arrays.

    The spec's key order, ``3`` vs ``3.0``, its name, description and chunk size do not change it.

    Parameters
    ----------
    spec : Spec
        The campaign.
    runs : Runs
        Its expansion (:func:`furutalab.campaign.spec.expand`).

    Returns
    -------
    str
        The first 24 hexadecimal digits of the digest.

    Examples
    --------
    >>> from furutalab.campaign.spec import expand, parse_spec
    >>> a = parse_spec({"controllers": ["lq"], "initial": {"phi": {"grid": [-0.2, 0.2, 3]}}, "t_final": 3})
    >>> b = parse_spec({"t_final": 3.0, "initial": {"phi": {"grid": [-0.2, 0.2, 3]}}, "controllers": ["lq"],
    ...                 "name": "renamed", "chunk": 2})
    >>> fingerprint(a, expand(a)) == fingerprint(b, expand(b))
    True
    >>> len(fingerprint(a, expand(a)))
    24
    """
    body = {k: v for k, v in spec.data.items() if k not in _IGNORED}
    body["controllers"] = [{k: c[k] for k in sorted(c)} for c in spec.controllers]  # names -> full entries
    h = hashlib.sha256(json.dumps(_canonical(body), sort_keys=True).encode())
    for a in (runs.controller, runs.group, runs.x0, runs.errors):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:24]


def chunks(spec: Spec, runs: Runs) -> list[tuple[int, int]]:
    """The chunks' run ranges: each within one (controller, disturbance group) block, at most ``spec.chunk`` long.

    Parameters
    ----------
    spec : Spec
        The campaign (its ``chunk`` size).
    runs : Runs
        Its expansion.

    Returns
    -------
    list of tuple of int
        ``(lo, hi)`` per chunk, the runs ``lo .. hi - 1``, in run order, covering every run once.

    Examples
    --------
    >>> from furutalab.campaign.spec import expand, parse_spec
    >>> spec = parse_spec({"controllers": ["lq", "ofsmc"], "initial": {"phi": {"grid": [-0.2, 0.2, 3]}},
    ...                    "chunk": 2})
    >>> chunks(spec, expand(spec))
    [(0, 2), (2, 3), (3, 5), (5, 6)]
    """
    out = []
    key = runs.controller * len(runs.groups) + runs.group
    edges = np.nonzero(np.diff(key))[0] + 1
    for a, b in zip(np.concatenate([[0], edges]), np.concatenate([edges, [runs.n]]), strict=True):
        for lo in range(int(a), int(b), spec.chunk):
            out.append((lo, min(lo + spec.chunk, int(b))))
    return out


def _read_json(path: Path, what: str) -> dict[str, Any]:
    try:
        d = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(f"{what} {str(path)!r} is not valid JSON ({exc}); use another --out") from None
    if not isinstance(d, dict):
        raise ParameterError(f"{what} {str(path)!r} is not a JSON object; use another --out")
    return d


def _chunk_files(cdir: Path) -> list[Path]:
    return sorted(cdir.glob("chunk-*.parquet")) + sorted(cdir.glob("chunk-*.json"))


def _verdict(cdir: Path, i: int, lo: int, hi: int, fp: str) -> str:
    """'done', 'missing' or 'redo' (truncated, corrupt or half-written: recompute it); raises for a chunk of
    another campaign or version, which must never mix with this one."""
    p, m = cdir / f"chunk-{i:05d}.parquet", cdir / f"chunk-{i:05d}.json"
    if not m.exists():
        return "redo" if p.exists() else "missing"
    man = _read_json(m, "chunk manifest")
    if man.get("fingerprint") != fp:
        raise ParameterError(f"{str(p)!r} belongs to another campaign (fingerprint {man.get('fingerprint')!r}, "
                             f"this one {fp!r}); use another --out")  # fmt: skip
    if man.get("version") != __version__:
        raise ParameterError(f"{str(p)!r} was written by furutalab {man.get('version')!r}, this is {__version__}: "
                             "results of two versions must not mix; use another --out")  # fmt: skip
    if (man.get("lo"), man.get("hi")) != (lo, hi):
        raise ParameterError(f"{str(p)!r} holds runs [{man.get('lo')}, {man.get('hi')}), chunk {i} of this layout "
                             f"is [{lo}, {hi}); use another --out")  # fmt: skip
    if not p.exists():
        return "redo"
    data = p.read_bytes()
    return "done" if hashlib.sha256(data).hexdigest() == man.get("sha256") and len(data) == man.get("bytes") else "redo"


def prepare(out: Path, spec: Spec, runs: Runs, parts: list[tuple[int, int]], resume: bool) -> list[int]:
    """Check ``out`` against this campaign, write ``spec.json`` and ``campaign.json``, and list the chunks to run.

    Call it only once the spec is validated and the executor is up: nothing is written before. Chunks with a
    manifest but a missing, truncated or corrupt Parquet file, and leftover temporary files, are redone.

    Parameters
    ----------
    out : Path
        The campaign directory (created if absent).
    spec : Spec
        The campaign.
    runs : Runs
        Its expansion.
    parts : list of tuple of int
        Its chunks' run ranges (:func:`chunks`).
    resume : bool
        Whether ``out`` may already hold results of this campaign (``--resume``).

    Returns
    -------
    list of int
        The indices into ``parts`` of the chunks not yet done (all of them for a new directory).

    Raises
    ------
    ParameterError
        ``out`` holds another campaign, another chunk layout, chunks of another furutalab version, chunks this
        campaign does not have, or results of this campaign without ``resume``.
    """
    fp = fingerprint(spec, runs)
    cdir, meta = out / CHUNK_DIR, out / "campaign.json"
    files = _chunk_files(cdir) if cdir.is_dir() else []
    if files and not meta.exists():
        raise ParameterError(f"{str(out)!r} holds chunks but no campaign.json: not a directory of this campaign; "
                             "use another --out")  # fmt: skip
    if files:
        old = _read_json(meta, "campaign file")
        if old.get("fingerprint") != fp:
            raise ParameterError(f"{str(out)!r} holds another campaign ({old.get('name')!r}); use another --out")
        if old.get("chunk") != spec.chunk:
            raise ParameterError(f"{str(out)!r} was cut into chunks of {old.get('chunk')} runs, this spec has chunk "
                                 f"= {spec.chunk}: keep the chunk size to resume it, or use another --out")  # fmt: skip
        if not resume:
            raise ParameterError(f"{str(out)!r} already holds results of this campaign; pass --resume to finish it")
    verdicts = [_verdict(cdir, i, lo, hi, fp) for i, (lo, hi) in enumerate(parts)]
    known = {f"chunk-{i:05d}.{e}" for i in range(len(parts)) for e in ("parquet", "json")}
    strays = [f.name for f in files if f.name not in known]
    if strays:
        raise ParameterError(f"{str(out)!r} holds chunks this campaign does not have ({strays[:3]}); use another --out")
    redo = [i for i, v in enumerate(verdicts) if v == "redo"]
    if redo:
        print(f"campaign: recomputing {len(redo)} truncated or unfinished chunk(s): {redo[:10]}", file=sys.stderr)
    cdir.mkdir(parents=True, exist_ok=True)
    for stale in cdir.glob(".*.tmp"):  # a chunk that was being written when the last run was killed
        stale.unlink(missing_ok=True)
    atomic_write_text(out / "spec.json", json.dumps(spec.data, indent=2, sort_keys=True))
    atomic_write_text(meta, json.dumps({"name": spec.name, "fingerprint": fp, "version": __version__,
                                        "runs": runs.n, "chunks": len(parts), "chunk": spec.chunk,
                                        "ranges": parts}, indent=2))  # fmt: skip
    return [i for i, v in enumerate(verdicts) if v != "done"]


def write_chunk(out: Path, i: int, lo: int, hi: int, data: bytes, fp: str) -> None:
    """Write chunk ``i``'s Parquet bytes, then its manifest, into ``out/chunks``.

    Both writes are atomic: a kill between them leaves a chunk without manifest, which is recomputed.

    Parameters
    ----------
    out : Path
        The campaign directory.
    i : int
        The chunk's index.
    lo, hi : int
        Its run range ``lo .. hi - 1``.
    data : bytes
        Its results as Parquet (:func:`furutalab.campaign.batch.run_chunk`).
    fp : str
        The campaign's fingerprint (:func:`fingerprint`).

    Raises
    ------
    ParameterError
        The Parquet file does not hold ``hi - lo`` rows (the manifest is then not written).
    """
    import pyarrow.parquet as pq

    cdir = out / CHUNK_DIR
    p = atomic_write(cdir / f"chunk-{i:05d}.parquet", lambda f: f.write(data))
    rows = pq.ParquetFile(p).metadata.num_rows
    man = {"fingerprint": fp, "version": __version__, "index": i, "lo": lo, "hi": hi, "rows": rows,
           "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}  # fmt: skip
    if rows != hi - lo:
        raise ParameterError(f"chunk {i} returned {rows} rows for runs [{lo}, {hi})")
    atomic_write_text(cdir / f"chunk-{i:05d}.json", json.dumps(man, indent=1))


def campaign_status(out: str | Path) -> dict[str, Any]:
    """Which chunks of the campaign in ``out`` are done (manifest, version and checksum verified).

    Parameters
    ----------
    out : str or Path
        The campaign directory.

    Returns
    -------
    dict
        ``name``, ``runs`` (total), ``chunks`` (total), ``done`` (the finished chunks' indices), ``runs_done``,
        ``complete`` (bool) and ``fingerprint``.

    Raises
    ------
    ParameterError
        ``out`` is not a campaign directory, or holds chunks of another campaign or version.
    """
    d = Path(out)
    if not (d / "campaign.json").exists():
        raise ParameterError(f"{str(d)!r} is not a campaign directory (no campaign.json)")
    meta = _read_json(d / "campaign.json", "campaign file")
    parts = [tuple(r) for r in meta.get("ranges", [])]
    if not parts or not (d / "spec.json").exists():
        raise ParameterError(f"{str(d)!r}: campaign.json has no chunk ranges or spec.json is missing")
    verdicts = [_verdict(d / CHUNK_DIR, i, lo, hi, meta["fingerprint"]) for i, (lo, hi) in enumerate(parts)]
    done = [i for i, v in enumerate(verdicts) if v == "done"]
    return {"name": meta.get("name"), "runs": meta.get("runs"), "chunks": len(parts), "done": done,
            "runs_done": sum(parts[i][1] - parts[i][0] for i in done), "complete": len(done) == len(parts),
            "fingerprint": meta["fingerprint"]}  # fmt: skip


def done_chunks(out: Path) -> list[Path]:
    """The verified finished chunks' Parquet files.

    Parameters
    ----------
    out : Path
        The campaign directory.

    Returns
    -------
    list of Path
        ``out/chunks/chunk-NNNNN.parquet`` of every done chunk, in chunk order.

    Raises
    ------
    ParameterError
        As :func:`campaign_status`.
    """
    st = campaign_status(out)
    return [out / CHUNK_DIR / f"chunk-{i:05d}.parquet" for i in st["done"]]


def load_results(out: str | Path) -> dict[str, np.ndarray]:
    """Every verified finished chunk of a campaign directory, concatenated.

    Parameters
    ----------
    out : str or Path
        The campaign directory.

    Returns
    -------
    dict of str to ndarray
        Column name -> one value per finished run: ``run``, ``seed``, ``controller`` (label),
        ``controller_index``, ``group``, the disturbance values ``distI_impulse_Nms`` / ``distI_amplitude_Nm``,
        ``T_c``, the starts ``theta0`` ... ``phi_dot0``, the parameter errors ``d_J_arm`` ... ``d_b_p``, and the
        metrics of :func:`furutalab.campaign.batch.metrics`.

    Raises
    ------
    ParameterError
        ``out`` is not a campaign directory or holds no finished chunk.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = done_chunks(Path(out))
    if not files:
        raise ParameterError(f"{str(out)!r} holds no finished campaign chunks")
    t = pa.concat_tables([pq.read_table(f) for f in files])
    return {c: t.column(c).to_numpy(zero_copy_only=False) for c in t.column_names}


def load_spec_of(out: str | Path) -> Spec:
    """The validated spec a campaign directory was run with.

    Parameters
    ----------
    out : str or Path
        The campaign directory.

    Returns
    -------
    Spec
        Its ``spec.json``, validated again.

    Raises
    ------
    ParameterError
        ``spec.json`` is missing, not valid JSON or not a valid spec.
    """
    return parse_spec(_read_json(Path(out) / "spec.json", "campaign spec"))
