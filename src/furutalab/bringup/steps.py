"""The bring-up's step sequence, resumable (docs/bringup.md, "Resuming").

Each step writes its artefacts into its own sub-folder of the bring-up directory, ``NN-name/``, built aside and
swapped in whole when the step ends (:func:`furutalab._io.output_dir`), with ``step.json``: the step's inputs'
digest, whether its check passed, its results and how long it took. A step is done when its folder holds a
``step.json`` that passed with the same inputs' digest; the digest covers the step's options and the digests of
the steps before it, so changing an option reruns that step and every step after it. An interrupted step leaves
no folder (the one it was building is removed); a step whose check failed leaves its folder with ``"ok": false``
and stops the sequence with a :class:`StepCheckError` that says what failed and what to check.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from furutalab._io import OUTPUT_MARKER, atomic_write_text, output_dir
from furutalab.errors import FurutalabError, ParameterError

__all__ = ["Step", "StepCheckError", "run_steps", "step_dir", "load_step", "STEP_FILE"]

#: the manifest file of a step's folder
STEP_FILE = "step.json"


class StepCheckError(FurutalabError):
    """A step's check failed: the message says what failed and what to check."""


@dataclass(frozen=True)
class Step:
    """One step of a sequence.

    Parameters
    ----------
    name : str
        The step's name (its folder is ``NN-name``).
    run : callable
        ``run(folder, done) -> result``: writes the step's artefacts into ``folder`` and returns its results (a
        JSON-ready dict); ``done`` maps the names of the steps before it to ``{"result", "folder", "skipped",
        "seconds"}``. The result's ``"ok"`` (default True) is the step's check, ``"check"`` says what failed and
        what to check, ``"line"`` is the one-line report of a step that passed.
    options : dict
        The step's options (JSON-ready): part of its inputs' digest.
    """

    name: str
    run: Callable[[Path, dict[str, Any]], dict[str, Any]]
    options: dict[str, Any] = field(default_factory=dict)


def step_dir(out: Path, index: int, step: Step) -> Path:
    """The folder of a step.

    Parameters
    ----------
    out : path
        The sequence's directory.
    index : int
        The step's place, from 1.
    step : Step
        The step.

    Returns
    -------
    Path
        ``out / "NN-name"``.

    Examples
    --------
    >>> step_dir(Path("b"), 3, Step("identify", lambda f, d: {})).as_posix()
    'b/03-identify'
    """
    return Path(out) / f"{index:02d}-{step.name}"


def load_step(folder: Path) -> dict[str, Any] | None:
    """Read a step's manifest.

    Parameters
    ----------
    folder : path
        The step's folder.

    Returns
    -------
    dict or None
        The manifest (``step``, ``inputs``, ``ok``, ``seconds``, ``options``, ``result``), or None when there is
        none or it does not parse.
    """
    try:
        data = json.loads((Path(folder) / STEP_FILE).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _digest(step: Step, before: list[str]) -> str:
    text = json.dumps({"step": step.name, "options": step.options, "before": before}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out must be a directory, got the file {str(out)!r}")
    if out.is_dir() and any(out.iterdir()) and not (out / OUTPUT_MARKER).exists():
        raise ParameterError(f"--out {str(out)!r} is a non-empty directory that furutalab did not write; give a new "
                             "or empty directory (nothing in it was touched)")  # fmt: skip


def run_steps(out: str | Path, steps: list[Step], *, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Run ``steps`` in order into ``out``, skipping those already done with the same inputs.

    Parameters
    ----------
    out : path
        The sequence's directory: new, empty, or one a sequence wrote (a non-empty directory furutalab did not
        write is refused).
    steps : list of Step
        The steps.
    say : callable
        Where the one-line progress reports go.

    Returns
    -------
    dict
        ``{name: {"result": dict, "folder": Path, "skipped": bool, "seconds": float}}``.

    Raises
    ------
    StepCheckError
        At the first step whose check fails (its folder kept, marked failed).
    ParameterError
        If ``out`` is a file or a directory furutalab did not write.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> done = run_steps(d, [Step("a", lambda f, done: {"line": "fine"})], say=print)
    [1/1] a ...
    [1/1] a: fine (0.0 s)
    >>> done = run_steps(d, [Step("a", lambda f, done: {"line": "fine"})], say=lambda s: None)
    >>> done["a"]["skipped"]
    True
    """
    d = Path(out)
    _check_out(d)
    d.mkdir(parents=True, exist_ok=True)
    if not (d / OUTPUT_MARKER).exists():
        atomic_write_text(d / OUTPUT_MARKER, "written by furutalab bringup; a later run may replace its steps\n")
    done: dict[str, Any] = {}
    digests: list[str] = []
    for i, step in enumerate(steps, 1):
        folder = step_dir(d, i, step)
        dig = _digest(step, digests)
        old = load_step(folder)
        if old is not None and old.get("ok") and old.get("inputs") == dig:
            say(f"[{i}/{len(steps)}] {step.name}: done already ({old['seconds']:.1f} s), skipped")
            done[step.name] = {"result": old["result"], "folder": folder, "skipped": True, "seconds": old["seconds"]}
            digests.append(dig)
            continue
        say(f"[{i}/{len(steps)}] {step.name} ...")
        t0 = time.perf_counter()
        with output_dir(folder, f"step {step.name!r}") as tmp:
            result = step.run(tmp, done)
            seconds = time.perf_counter() - t0
            ok = bool(result.get("ok", True))
            manifest = {"step": step.name, "inputs": dig, "ok": ok, "seconds": seconds, "options": step.options,
                        "result": result}  # fmt: skip
            (tmp / STEP_FILE).write_text(json.dumps(manifest, indent=2, default=_jsonable) + "\n")
        done[step.name] = {"result": result, "folder": folder, "skipped": False, "seconds": seconds}
        digests.append(dig)
        if not ok:
            raise StepCheckError(f"bring-up step {step.name!r} failed: {result.get('check', 'its check failed')} "
                              f"(see {folder / STEP_FILE})")  # fmt: skip
        say(f"[{i}/{len(steps)}] {step.name}: {result.get('line', 'ok')} ({seconds:.1f} s)")
    return done


def _jsonable(v: Any) -> Any:
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, Path):
        return str(v)
    return float(v)
