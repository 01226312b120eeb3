"""Campaign specs: TOML, validated, sized, expanded into runs deterministically (docs/campaigns.md, "Specs").

A spec names the controllers, the plant, the uncertainty, the initial conditions, the disturbance families and
the run length. Every value is type-checked and every key known before anything is converted, the number of runs
and the memory of their expansion are computed from the spec alone and refused with the figure when too large,
and only then is it expanded. The expansion is a table of runs that depends on the spec's content alone, not on
the order of its keys: states and parameters are taken in the fixed orders :data:`STATES` and :data:`PARAMS`,
grids form a product, random entries are drawn from ``numpy.random.default_rng(seed)`` in one go, so the same
spec gives the same runs and the same bits whatever the chunking and the number of workers.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError

__all__ = [
    "Spec", "load_spec", "parse_spec", "Runs", "expand", "group_values", "count_runs", "STATES", "PARAMS",
    "MAX_EXPAND_BYTES", "BYTES_PER_RUN",
]  # fmt: skip

STATES = ("theta", "phi", "theta_dot", "phi_dot")
PARAMS = ("J_arm", "J_pen", "m", "R", "l", "c", "b_p")
_TOP = {"name", "plant", "t_final", "dt", "substeps", "chunk", "seed", "samples", "controllers", "initial",
        "uncertainty", "disturbances", "friction", "success", "description"}  # fmt: skip
#: bytes the expansion holds per run (controller and group indices, 4 start states, 7 parameter errors)
BYTES_PER_RUN = 8 * (2 + len(STATES) + len(PARAMS))
#: the largest expansion a spec may ask for [bytes]
MAX_EXPAND_BYTES = 2 * 1024**3
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


def _fail(msg: str) -> ParameterError:
    return ParameterError(f"campaign spec: {msg}")


def _number(where: str, v: Any, lo: float | None = None, hi: float | None = None, *, open_lo: bool = False) -> float:
    """A finite real (not a boolean, not a string) within [lo, hi] ((lo, hi] with ``open_lo``)."""
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _fail(f"{where} must be a finite number, got {v!r}")
    if lo is not None and (v < lo or (open_lo and v == lo)):
        raise _fail(f"{where} must be {'>' if open_lo else '>='} {lo:g}, got {v!r}")
    if hi is not None and v > hi:
        raise _fail(f"{where} must be <= {hi:g}, got {v!r}")
    return float(v)


def _whole(where: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise _fail(f"{where} must be a whole number >= {lo}, got {v!r}")
    return v


def _table(where: str, v: Any, allowed: set[str] | tuple[str, ...]) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise _fail(f"{where} must be a table, got {v!r}")
    extra = sorted(set(v) - set(allowed))
    if extra:
        raise _fail(f"{where}: unknown key(s) {extra}; allowed: {sorted(allowed)}")
    return v


def _check_entry(where: str, v: Any, kinds: tuple[str, ...]) -> tuple[str, Any]:
    """Validate a number or a one-key table ``{kind = arg}``; returns (kind, arg) with kind "value" for a number."""
    if not isinstance(v, dict):
        return "value", _number(where, v)
    if len(v) != 1 or next(iter(v)) not in kinds:
        forms = ", ".join(f"{{{k} = ...}}" for k in kinds)
        raise _fail(f"{where} must be a number or one of {forms}, got {v!r}")
    ((kind, arg),) = v.items()
    if kind == "grid":
        if not (isinstance(arg, list) and len(arg) == 3):
            raise _fail(f"{where}.grid must be [lo, hi, n], got {arg!r}")
        lo, hi = _number(f"{where}.grid[0]", arg[0]), _number(f"{where}.grid[1]", arg[1])
        n = _whole(f"{where}.grid[2] (n)", arg[2], 1)
        if lo > hi:
            raise _fail(f"{where}.grid is empty: lo {arg[0]} > hi {arg[1]}")
        if n == 1 and lo != hi:
            raise _fail(f"{where}.grid [lo, hi, 1] with lo != hi is ambiguous; use {{values = [x]}} or n >= 2")
    elif kind == "values":
        if not isinstance(arg, list) or not arg:
            raise _fail(f"{where}.values must be a non-empty list of numbers, got {arg!r}")
        for i, a in enumerate(arg):
            _number(f"{where}.values[{i}]", a)
    elif kind == "uniform":
        if not (isinstance(arg, list) and len(arg) == 2):
            raise _fail(f"{where}.uniform must be [lo, hi], got {arg!r}")
        if not _number(f"{where}.uniform[0]", arg[0]) < _number(f"{where}.uniform[1]", arg[1]):
            raise _fail(f"{where}.uniform must be [lo, hi] with lo < hi (an empty range otherwise), got {arg!r}")
    return kind, arg


def _size(v: Any) -> int | None:
    """The number of values of a checked entry (None for a random one), without building it."""
    if not isinstance(v, dict):
        return 1
    kind, arg = next(iter(v.items()))
    return int(arg[2]) if kind == "grid" else len(arg) if kind == "values" else None


def _grid(where: str, v: Any) -> NDArray[np.float64] | None:
    """A checked entry's values: a number -> [v]; {grid} -> linspace; {values}; None for random entries."""
    if not isinstance(v, dict):
        return np.array([float(v)])
    kind, arg = next(iter(v.items()))
    if kind == "grid":
        return np.linspace(float(arg[0]), float(arg[1]), int(arg[2]))
    if kind == "values":
        return np.array([float(a) for a in arg])
    return None


@dataclass(frozen=True)
class Spec:
    """A validated campaign spec (the parsed TOML, kept as data: it travels to workers as is).

    Build it with :func:`parse_spec` or :func:`load_spec`, which check every value; the fields are the checked
    values with their defaults filled in.

    Parameters
    ----------
    data : dict
        The parsed TOML as given (after :func:`load_spec` inlined design files); the fingerprint and the workers
        use it.
    name : str
        The campaign's name (the spec file's stem unless the spec sets ``name``).
    controllers : tuple of dict
        One entry per controller: ``name``, ``label`` (unique; defaults to the name, ``@limit`` appended when a
        ``torque_limit`` is set) and the optional ``torque_limit`` [N m], ``saturation`` (false or a limit [N m]),
        ``design`` and ``balance``.
    plant : str
        ``"nominal"`` (the paper's nonlinear model), ``"linear"`` (Eq. 2 about upright), a rig preset's name or a
        rig file's path (:func:`furutalab.plant.rig_file.load_rig`; :func:`load_spec` reads a relative path from
        the spec's folder).
    t_final : float
        The length of every run [s], a whole number of samples ``dt``.
    dt : float
        The controller's sample time [s].
    substeps : int
        Integrator steps per sample.
    chunk : int
        The most runs a chunk holds (the unit written and resumed).
    seed : int
        The seed of the random draws and of the runs' rig sensor noise, in [0, 2**21).
    samples : int
        Random draws per grid point (at least 1 when the spec has a random entry; without one, every run is
        repeated ``max(samples, 1)`` times).
    initial : dict, optional
        The start states (keys of :data:`STATES`) [rad, rad/s]: a number, ``{grid = [lo, hi, n]}``,
        ``{values = [...]}`` or ``{uniform = [lo, hi]}``.
    uncertainty : dict, optional
        Relative parameter errors (keys of :data:`PARAMS`): ``{relative = r}``, ``{normal = s}``,
        ``{grid = [lo, hi, n]}`` or ``{values = [...]}``.
    disturbances : tuple of dict, optional
        The disturbance families (``type`` tap or step, ``axis``, ``t_start`` [s], ``impulse`` [N m s] or
        ``amplitude`` [N m], ...).
    success_band : float, optional
        A run is caught when it ends with ``|phi| <`` this [rad] (and at rest).
    arm_band : float, optional
        A caught run also ends with ``|theta| <`` this [rad].
    """

    data: dict[str, Any]
    name: str
    controllers: tuple[dict[str, Any], ...]
    plant: str
    t_final: float
    dt: float
    substeps: int
    chunk: int
    seed: int
    samples: int
    initial: dict[str, Any] = field(default_factory=dict)
    uncertainty: dict[str, Any] = field(default_factory=dict)
    disturbances: tuple[dict[str, Any], ...] = ()
    success_band: float = 0.05
    arm_band: float = math.pi


def _controllers(raw: Any) -> tuple[dict[str, Any], ...]:
    from furutalab.control.controllers import CONTROLLER_NAMES

    if not isinstance(raw, list) or not raw:
        raise _fail("controllers must be a non-empty list of names or {name = ..., torque_limit = ...} tables")
    out = []
    for i, c in enumerate(raw):
        c = {"name": c} if isinstance(c, str) else c
        if not isinstance(c, dict) or "name" not in c:
            raise _fail(f"controllers[{i}] must be a name or a table with 'name', got {c!r}")
        _table(f"controllers[{i}]", c, {"name", "torque_limit", "label", "saturation", "design", "balance"})
        if "design" in c or "balance" in c:
            _design_entry(f"controllers[{i}]", c)
        if c["name"] not in CONTROLLER_NAMES:
            raise _fail(f"controller {c['name']!r} does not exist; the built-in ones are {list(CONTROLLER_NAMES)}")
        sat = c.get("saturation", True)
        if not (isinstance(sat, bool) or (isinstance(sat, int | float) and sat > 0)):
            raise _fail(f"controllers[{i}].saturation must be false or a limit > 0 [N m], got {sat!r}")
        if "torque_limit" in c:
            _number(f"controllers[{i}].torque_limit", c["torque_limit"], 0.0, open_lo=True)
        if "label" in c and not (isinstance(c["label"], str) and c["label"]):
            raise _fail(f"controllers[{i}].label must be a non-empty string, got {c['label']!r}")
        out.append(
            {"label": c.get("label", c["name"] + (f"@{c['torque_limit']:g}" if "torque_limit" in c else "")), **c}
        )
    labels = [c["label"] for c in out]
    if len(set(labels)) != len(labels):
        raise _fail(f"controller labels must differ, got {labels} (give 'label' to tell them apart)")
    return tuple(out)


def _uncertainty(raw: Any) -> dict[str, Any]:
    _table("uncertainty", raw, PARAMS)
    for k, v in raw.items():
        if not isinstance(v, dict):
            raise _fail(f"uncertainty.{k} must be {{relative = r}}, {{normal = s}} or {{grid = [lo, hi, n]}} "
                        f"(relative errors), got {v!r}")  # fmt: skip
        kind, arg = _check_entry(f"uncertainty.{k}", v, ("relative", "normal", "grid", "values"))
        if kind in ("relative", "normal"):
            _number(f"uncertainty.{k}.{kind}", arg)
            if not 0 <= arg < 1:
                raise _fail(f"uncertainty.{k}.{kind} must be a spread in [0, 1) (a fraction; the parameter must "
                            f"stay > 0), got {arg!r}")  # fmt: skip
        else:
            g = _grid(f"uncertainty.{k}", v)
            if g is not None and np.any(g <= -1):
                raise _fail(f"uncertainty.{k}.{kind}: relative errors must be > -1, got {arg}")
    return raw


def _disturbances(raw: Any, t_final: float) -> tuple[dict[str, Any], ...]:
    if not isinstance(raw, list):
        raise _fail(f"disturbances must be a list of [[disturbances]] tables, got {raw!r}")
    for i, d in enumerate(raw):
        w = f"disturbances[{i}]"
        _table(w, d, {"type", "axis", "t_start", "impulse", "width", "amplitude", "t_end"})
        if d.get("type") not in ("tap", "step"):
            raise _fail(f"{w}.type must be 'tap' or 'step', got {d.get('type')!r}")
        if d.get("axis", "pendulum") not in ("arm", "pendulum"):
            raise _fail(f"{w}.axis must be 'arm' or 'pendulum', got {d.get('axis')!r}")
        key, other = ("impulse", {"amplitude", "t_end"}) if d["type"] == "tap" else ("amplitude", {"impulse", "width"})
        if other & set(d):
            raise _fail(f"{w}: a {d['type']} takes no {sorted(other & set(d))}")
        t0 = _number(f"{w}.t_start", d.get("t_start", 1.0), 0.0)
        if t0 >= t_final:
            raise _fail(f"{w}.t_start must be < t_final = {t_final:g} s (else it never acts), got {t0:g}")
        if "width" in d:
            _number(f"{w}.width", d["width"], 0.0, open_lo=True)
        if "t_end" in d and _number(f"{w}.t_end", d["t_end"]) <= t0:
            raise _fail(f"{w}.t_end must be > t_start {t0:g} s, got {d['t_end']!r}")
        _check_entry(f"{w}.{key}", d.get(key, 0.0), ("grid", "values"))
    return tuple(raw)


def _friction(raw: Any, plant: str) -> None:
    _table("friction", raw, {"T_c"})
    if "T_c" not in raw:
        raise _fail("friction must give T_c (a number, grid or values) [N m]")
    if plant == "linear":
        raise _fail("the linear plant takes no friction (it is the nominal linearisation)")
    _check_entry("friction.T_c", raw["T_c"], ("grid", "values"))
    g = _grid("friction.T_c", raw["T_c"])
    if g is not None and np.any(g < 0):
        raise _fail(f"friction.T_c must be torques >= 0 [N m], got {raw['T_c']!r}")


def _plant(data: dict[str, Any]) -> str:
    from furutalab.plant.rig import rig_names
    from furutalab.plant.rig_file import is_rig_file, load_rig

    plant = data.get("plant", "nominal")
    if not isinstance(plant, str) or (plant not in ("nominal", "linear") and plant not in rig_names()
                                      and not is_rig_file(plant)):  # fmt: skip
        raise _fail(f"plant must be 'nominal', 'linear' (Eq. 2 about upright), a rig preset {rig_names()} or a rig "
                    f"file (.json), got {plant!r}")  # fmt: skip
    if is_rig_file(plant):
        try:
            load_rig(plant, "plant")
        except ParameterError as e:
            raise _fail(str(e)) from None
    if plant == "linear" and data.get("uncertainty"):
        raise _fail("the linear plant takes no parameter uncertainty (it is the nominal linearisation)")
    return plant


def _seed(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**21:
        raise _fail(f"seed must be a whole number in [0, 2**21) (it keys the runs' rig noise), got {v!r}")
    return v


def _name(v: Any) -> str:
    if not isinstance(v, str) or not _NAME.fullmatch(v):
        raise _fail(f"name must be 1-100 letters, digits, '.', '_' or '-' (not starting with '.' or '-'; it names "
                    f"a folder inside the output folder), got {v!r}")  # fmt: skip
    return v


def _timing(data: dict[str, Any]) -> tuple[float, float, int]:
    t_final = _number("t_final", data.get("t_final", 5.0), 0.0, 600.0, open_lo=True)
    dt = _number("dt", data.get("dt", 1e-3), 0.0, 0.1, open_lo=True)
    if abs(t_final / dt - round(t_final / dt)) > 1e-9 * t_final / dt:
        raise _fail(f"t_final must be a whole number of samples dt = {dt:g} s, got {t_final:g}")
    return t_final, dt, _whole("substeps", data.get("substeps", 5), 1)


def parse_spec(data: dict[str, Any], where: str = "spec") -> Spec:
    """Validate a parsed TOML spec; every problem is one line naming the key, the rule and the value.

    The number of runs and the memory of the expansion are checked here too (:func:`count_runs`), before
    anything is expanded.

    Parameters
    ----------
    data : dict
        The parsed TOML (top-level keys ``name``, ``plant``, ``t_final``, ``dt``, ``substeps``, ``chunk``,
        ``seed``, ``samples``, ``controllers``, ``initial``, ``uncertainty``, ``disturbances``, ``friction``,
        ``success``, ``description``).
    where : str, optional
        The campaign's name when ``data`` has no ``name`` (:func:`load_spec` passes the file's stem).

    Returns
    -------
    Spec
        The validated spec, defaults filled in.

    Raises
    ------
    ParameterError
        An unknown key, a value of the wrong type or out of range, random entries with ``samples = 0``, or an
        expansion larger than :data:`MAX_EXPAND_BYTES`.

    Examples
    --------
    >>> spec = parse_spec({"controllers": ["lq"], "plant": "linear", "initial": {"phi": {"grid": [-0.2, 0.2, 3]}}})
    >>> spec.name, spec.plant, spec.t_final, spec.dt, spec.controllers
    ('spec', 'linear', 5.0, 0.001, ({'label': 'lq', 'name': 'lq'},))
    >>> parse_spec({"controllers": ["lq"], "t_final": -1})
    Traceback (most recent call last):
    ...
    furutalab.errors.ParameterError: campaign spec: t_final must be > 0, got -1
    """
    _table("the spec", data, _TOP)
    plant = _plant(data)
    t_final, dt, substeps = _timing(data)
    initial = _table("initial", data.get("initial", {}), STATES)
    for k, v in initial.items():
        _check_entry(f"initial.{k}", v, ("grid", "values", "uniform"))
    dist = _disturbances(data.get("disturbances", []), t_final)
    if "friction" in data:
        _friction(data["friction"], plant)
    unc = _uncertainty(data.get("uncertainty", {}))
    chunk = _whole("chunk", data.get("chunk", 2000), 1)
    samples = _whole("samples", data.get("samples", 0), 0)
    randoms = any(_size(v) is None for v in initial.values()) or any(
        next(iter(v)) in ("relative", "normal") for v in unc.values()
    )
    if randoms and samples < 1:
        raise _fail("the spec has random entries (uniform, relative, normal) but samples = 0; set samples = N")
    success = _table("success", data.get("success", {}), {"phi_band", "theta_band"})
    band = _number("success.phi_band", success.get("phi_band", 0.05), 0.0, math.pi, open_lo=True)
    arm = _number("success.theta_band", success.get("theta_band", math.pi), 0.0, open_lo=True)
    spec = Spec(
        data=data, name=_name(data.get("name", where)), controllers=_controllers(data.get("controllers")),
        plant=plant, t_final=t_final, dt=dt, substeps=substeps, chunk=chunk, seed=_seed(data.get("seed", 0)),
        samples=samples, initial=initial, uncertainty=unc, disturbances=dist, success_band=band, arm_band=arm,
    )  # fmt: skip
    n = count_runs(spec)
    if n * BYTES_PER_RUN > MAX_EXPAND_BYTES:
        raise _fail(f"{n:.4g} runs ({_count_text(spec)}) would need {n * BYTES_PER_RUN / 1e9:.4g} GB to expand; "
                    f"the limit is {MAX_EXPAND_BYTES / 1e9:.3g} GB ({MAX_EXPAND_BYTES // BYTES_PER_RUN:,} runs): "
                    "split the campaign")  # fmt: skip
    return spec


def _factors(spec: Spec) -> dict[str, int]:
    """The campaign's size as a product of factors, computed from the spec without expanding anything."""
    groups = math.prod(_size(d.get("impulse" if d["type"] == "tap" else "amplitude", 0.0)) or 1
                       for d in spec.disturbances)  # fmt: skip
    if "friction" in spec.data:
        groups *= _size(spec.data["friction"]["T_c"]) or 1
    starts = math.prod(_size(v) or 1 for v in spec.initial.values())
    plants = math.prod(_size(v) or 1 for v in spec.uncertainty.values())
    return {"controllers": len(spec.controllers), "groups": groups, "starts": starts, "plant grid": plants,
            "samples": max(spec.samples, 1)}  # fmt: skip


def _count_text(spec: Spec) -> str:
    return " x ".join(f"{v:,} {k}" for k, v in _factors(spec).items())


def count_runs(spec: Spec) -> int:
    """The number of runs of ``spec``, from the spec alone (Python integers: no overflow, nothing allocated).

    Parameters
    ----------
    spec : Spec
        The campaign.

    Returns
    -------
    int
        controllers x disturbance groups x start grid points x parameter grid points x ``max(samples, 1)``.

    Examples
    --------
    >>> spec = parse_spec({"controllers": ["lq", "ofsmc"], "samples": 10,
    ...                    "initial": {"phi": {"grid": [-0.2, 0.2, 3]}, "theta": {"uniform": [-0.1, 0.1]}}})
    >>> count_runs(spec)
    60
    """
    return math.prod(_factors(spec).values())


def _design_entry(where: str, c: dict[str, Any]) -> None:
    """A controller entry's tuned balance law: ``design`` (the file's name, read by :func:`load_spec`) with
    the ``balance`` table it holds."""
    from furutalab.control.tuned import parse_balance

    if not isinstance(c.get("design"), str) or "balance" not in c:
        raise _fail(f"{where}.design must be a design file's path, read by load_spec (which adds its [balance] "
                    f"table), got design = {c.get('design')!r} and balance = {c.get('balance')!r}")  # fmt: skip
    parse_balance(c["balance"], f"{where}.balance")


def _read_design(where: str, entry: dict[str, Any], plant: Any, base: Path) -> dict[str, Any]:
    """``entry`` with its design file's [balance] table inlined (the workers need not read the file)."""
    from furutalab._io import read_toml

    path = Path(entry["design"])
    path = path if path.is_absolute() else base / path
    d = read_toml(path, f"{where}.design")
    head = d.get("design", {})
    if (head.get("rig"), head.get("controller")) != (plant, entry.get("name")) or "balance" not in d:
        raise _fail(f"{where}.design {str(path)!r} must be a tuned balance law ([balance], furutalab tune --tune "
                    f"balance) for {entry.get('name')!r} on plant {plant!r}, got {head.get('controller')!r} on "
                    f"{head.get('rig')!r}{'' if 'balance' in d else ' without [balance]'}")  # fmt: skip
    return {**entry, "design": str(path), "balance": d["balance"]}


def load_spec(path: str | Path, design: str | Path | None = None) -> Spec:
    """Read and validate a TOML campaign spec.

    Parameters
    ----------
    path : str or Path
        The spec. A controller entry's ``design = "FILE"`` (relative to the spec's folder) gives that entry the
        tuned balance law of a design file (its ``[balance]`` table, inlined: the workers do not read files).
    design : str or Path, optional
        A design file for every entry named as its controller (``furutalab campaign --design``).

    Returns
    -------
    Spec
        The validated spec.
    """
    from furutalab._io import read_toml
    from furutalab.plant.rig_file import is_rig_file

    data = read_toml(path, "campaign spec")
    plant = data.get("plant")
    if isinstance(plant, str) and is_rig_file(plant) and not Path(plant).is_absolute():  # relative to the spec
        data = {**data, "plant": str(Path(path).resolve().parent / plant)}
    raw = data.get("controllers")
    if isinstance(raw, list) and (design is not None or any(isinstance(c, dict) and "design" in c for c in raw)):
        entries = [{"name": c} if isinstance(c, str) else c for c in raw]
        if design is not None:
            name = read_toml(design, "--design").get("design", {}).get("controller")
            if not any(isinstance(c, dict) and c.get("name") == name for c in entries):
                raise _fail(f"--design {str(design)!r} is for controller {name!r}, which the spec does not run")
            entries = [{**c, "design": str(Path(design).resolve())} if c.get("name") == name else c for c in entries]
        base = Path(path).resolve().parent
        plant = data.get("plant", "nominal")
        data = {**data, "controllers": [
            _read_design(f"controllers[{i}]", c, plant, base) if isinstance(c, dict) and "design" in c
            and "balance" not in c else c for i, c in enumerate(entries)]}  # fmt: skip
    return parse_spec(data, Path(path).stem)


def group_values(spec: Spec) -> tuple[tuple[float, ...], ...]:
    """The disturbance groups of ``spec``: every combination of its disturbance values and friction levels.

    Each group is run in chunks of its own.

    Parameters
    ----------
    spec : Spec
        The campaign.

    Returns
    -------
    tuple of tuple of float
        One tuple per group: the value of each disturbance in spec order (a tap's impulse [N m s], a step's
        amplitude [N m]), then the Coulomb friction ``T_c`` [N m] when the spec has a ``[friction]`` table.
        ``((),)`` (one empty group) for a spec with neither.

    Examples
    --------
    >>> spec = parse_spec({"controllers": ["lq"], "friction": {"T_c": {"values": [0.0, 0.002]}},
    ...                    "disturbances": [{"type": "tap", "impulse": {"values": [0.0, 0.01]}}]})
    >>> [tuple(float(v) for v in g) for g in group_values(spec)]
    [(0.0, 0.0), (0.0, 0.002), (0.01, 0.0), (0.01, 0.002)]
    """
    vals: list[Any] = [
        _grid("d", d.get("impulse" if d["type"] == "tap" else "amplitude", 0.0)) for d in spec.disturbances
    ]
    if "friction" in spec.data:
        vals.append(_grid("friction.T_c", spec.data["friction"].get("T_c", 0.0)))
    return tuple(itertools.product(*vals)) if vals else ((),)


@dataclass(frozen=True)
class Runs:
    """The expanded runs: per run its controller, disturbance group, initial state and parameter errors.

    Made by :func:`expand`; row ``i`` of every array is run ``i``.

    Parameters
    ----------
    controller : ndarray of int, shape (n,)
        Per run the index of its entry in ``spec.controllers``.
    group : ndarray of int, shape (n,)
        Per run the index of its disturbance group in ``groups``.
    x0 : ndarray of float, shape (n, 4)
        Per run its start state in the order of :data:`STATES` [rad, rad, rad/s, rad/s].
    errors : ndarray of float, shape (n, 7)
        Per run the relative parameter errors in the order of :data:`PARAMS` (0: nominal).
    groups : tuple of tuple of float
        The disturbance groups' values (:func:`group_values`).
    """

    controller: NDArray[np.int64]
    group: NDArray[np.int64]  # index into `groups` (disturbance values)
    x0: NDArray[np.float64]  # (n, 4)
    errors: NDArray[np.float64]  # (n, len(PARAMS)) relative parameter errors
    groups: tuple[tuple[float, ...], ...]

    @property
    def n(self) -> int:
        """The number of runs."""
        return int(self.controller.size)


def expand(spec: Spec) -> Runs:
    """All runs of ``spec``: controllers x disturbance values x state grids x parameter grids x samples.

    States in the order of :data:`STATES`, parameters in that of :data:`PARAMS`, whatever the order of the spec's
    keys; random draws in that order too, one array per entry, from ``numpy.random.default_rng(spec.seed)``.

    Parameters
    ----------
    spec : Spec
        The campaign (validated, so its size is known to fit in memory).

    Returns
    -------
    Runs
        :func:`count_runs` runs, ordered by controller, then group, then start and parameter grid point, then
        sample.

    Examples
    --------
    >>> spec = parse_spec({"controllers": ["lq"], "plant": "linear",
    ...                    "initial": {"phi": {"grid": [-0.2, 0.2, 3]}, "phi_dot": {"values": [0.0, 1.0]}}})
    >>> runs = expand(spec)
    >>> runs.n, runs.x0.shape, runs.errors.shape
    (6, (6, 4), (6, 7))
    >>> runs.x0[:3].tolist()
    [[0.0, -0.2, 0.0, 0.0], [0.0, -0.2, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]
    """
    initial = {k: spec.initial[k] for k in STATES if k in spec.initial}
    unc = {k: spec.uncertainty[k] for k in PARAMS if k in spec.uncertainty}
    grids = {k: _grid(f"initial.{k}", v) for k, v in initial.items()}
    pgrids: dict[str, Any] = {k: _grid(f"uncertainty.{k}", v) for k, v in unc.items() if _size(v) is not None}
    groups = group_values(spec)
    fixed: list[Any] = [(k, g) for k, g in grids.items() if g is not None]
    points = list(itertools.product(*(g for _, g in fixed))) or [()]
    ppoints = list(itertools.product(*pgrids.values())) or [()]
    ns = max(spec.samples, 1)
    rng = np.random.default_rng(spec.seed)
    n_pts = len(points) * len(ppoints)
    rand_x = {k: rng.uniform(initial[k]["uniform"][0], initial[k]["uniform"][1], size=(n_pts, ns))
              for k, g in grids.items() if g is None}  # fmt: skip
    rand_p = {}
    for k, v in unc.items():
        kind, arg = next(iter(v.items()))
        if kind == "relative":
            rand_p[k] = rng.uniform(-arg, arg, size=(n_pts, ns))
        elif kind == "normal":
            rand_p[k] = np.clip(rng.normal(0.0, arg, size=(n_pts, ns)), -0.9, None)
    base: Any = np.zeros((n_pts, ns, 4))
    err: Any = np.zeros((n_pts, ns, len(PARAMS)))
    for i, (pt, pp) in enumerate(itertools.product(points, ppoints)):
        for (k, _), v in zip(fixed, pt, strict=True):
            base[i, :, STATES.index(k)] = v
        for k, v in zip(pgrids, pp, strict=True):
            err[i, :, PARAMS.index(k)] = v
    for k, a in rand_x.items():
        base[:, :, STATES.index(k)] = a
    for k, a in rand_p.items():
        err[:, :, PARAMS.index(k)] = a
    base = base.reshape(-1, 4)
    err = err.reshape(-1, len(PARAMS))
    m = base.shape[0]
    nc, ng = len(spec.controllers), len(groups)
    return Runs(
        controller=np.repeat(np.arange(nc), ng * m),
        group=np.tile(np.repeat(np.arange(ng), m), nc),
        x0=np.tile(base, (nc * ng, 1)),
        errors=np.tile(err, (nc * ng, 1)),
        groups=groups,
    )
