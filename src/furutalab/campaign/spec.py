"""Campaign specs: TOML, validated, expanded into runs deterministically (docs/campaigns.md, "Specs").

A spec names the controllers, the plant, the uncertainty, the initial conditions, the disturbance families and
the run length. Its expansion is a table of runs that depends on the spec alone: grids form a product, random
entries are drawn from ``numpy.random.default_rng(seed)`` in one go, so the same spec gives the same runs and
the same bits whatever the chunking and the number of workers.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError

__all__ = ["Spec", "load_spec", "parse_spec", "Runs", "expand", "group_values", "STATES", "PARAMS"]

STATES = ("theta", "phi", "theta_dot", "phi_dot")
PARAMS = ("J_arm", "J_pen", "m", "R", "l", "c", "b_p")
_TOP = {"name", "plant", "t_final", "dt", "substeps", "chunk", "seed", "samples", "controllers", "initial",
        "uncertainty", "disturbances", "friction", "success", "description"}  # fmt: skip


def _fail(msg: str) -> ParameterError:
    return ParameterError(f"campaign spec: {msg}")


def _grid(where: str, v: Any) -> NDArray[np.float64] | None:
    """A number -> [v]; {grid = [lo, hi, n]} -> linspace; {values = [...]}; None for random entries."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        return np.array([float(v)])
    if not isinstance(v, dict) or len(v) != 1:
        raise _fail(f"{where} must be a number or one of {{grid = [lo, hi, n]}}, {{values = [...]}}, "
                    f"{{uniform = [lo, hi]}}, got {v!r}")  # fmt: skip
    ((kind, arg),) = v.items()
    if kind == "grid":
        if not (isinstance(arg, list) and len(arg) == 3) or int(arg[2]) != arg[2] or arg[2] < 1:
            raise _fail(f"{where}.grid must be [lo, hi, n] with n a whole number >= 1, got {arg!r}")
        if not arg[0] <= arg[1]:
            raise _fail(f"{where}.grid is empty: lo {arg[0]} > hi {arg[1]}")
        return np.linspace(float(arg[0]), float(arg[1]), int(arg[2]))
    if kind == "values":
        if not isinstance(arg, list) or not arg:
            raise _fail(f"{where}.values must be a non-empty list, got {arg!r}")
        return np.array([float(a) for a in arg])
    if kind == "uniform":
        if not (isinstance(arg, list) and len(arg) == 2) or not arg[0] < arg[1]:
            raise _fail(f"{where}.uniform must be [lo, hi] with lo < hi (an empty range otherwise), got {arg!r}")
        return None
    raise _fail(f"{where}: unknown kind {kind!r} (grid, values, uniform)")


@dataclass(frozen=True)
class Spec:
    """A validated campaign spec (the parsed TOML, kept as data: it travels to workers as is)."""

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


def _controllers(raw: Any) -> tuple[dict[str, Any], ...]:
    from furutalab.control.controllers import CONTROLLER_NAMES

    if not isinstance(raw, list) or not raw:
        raise _fail("controllers must be a non-empty list of names or {name = ..., torque_limit = ...} tables")
    out = []
    for c in raw:
        c = {"name": c} if isinstance(c, str) else c
        if not isinstance(c, dict) or "name" not in c:
            raise _fail(f"a controller must be a name or a table with 'name', got {c!r}")
        if c["name"] not in CONTROLLER_NAMES:
            raise _fail(f"controller {c['name']!r} does not exist; the built-in ones are {list(CONTROLLER_NAMES)}")
        extra = set(c) - {"name", "torque_limit", "label", "saturation"}
        if extra:
            raise _fail(
                f"controller {c['name']!r}: unknown keys {sorted(extra)} (name, torque_limit, saturation, label)"
            )
        sat = c.get("saturation", True)
        if not (sat is False or sat is True or (isinstance(sat, int | float) and sat > 0)):
            raise _fail(f"controller {c['name']!r}: saturation must be false or a limit > 0 [N m], got {sat!r}")
        if "torque_limit" in c and not c["torque_limit"] > 0:
            raise _fail(f"controller {c['name']!r}: torque_limit must be > 0, got {c['torque_limit']}")
        out.append(
            {"label": c.get("label", c["name"] + (f"@{c['torque_limit']:g}" if "torque_limit" in c else "")), **c}
        )
    labels = [c["label"] for c in out]
    if len(set(labels)) != len(labels):
        raise _fail(f"controller labels must differ, got {labels} (give 'label' to tell them apart)")
    return tuple(out)


def _uncertainty(raw: dict[str, Any]) -> dict[str, Any]:
    for k, v in raw.items():
        if k not in PARAMS:
            raise _fail(f"uncertainty: unknown parameter {k!r} (one of {list(PARAMS)})")
        if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in ("relative", "normal", "grid"):
            raise _fail(f"uncertainty.{k} must be {{relative = r}}, {{normal = s}} or {{grid = [lo, hi, n]}} "
                        f"(relative errors), got {v!r}")  # fmt: skip
        kind, arg = next(iter(v.items()))
        if kind in ("relative", "normal") and not (isinstance(arg, int | float) and arg >= 0):
            raise _fail(f"uncertainty.{k}.{kind} must be a spread >= 0 (a fraction), got {arg!r}")
        if kind == "grid":
            g = _grid(f"uncertainty.{k}", v)
            if g is not None and np.any(g <= -1):
                raise _fail(f"uncertainty.{k}.grid: relative errors must be > -1, got {arg}")
    return raw


def _seed(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**21:
        raise _fail(f"seed must be a whole number in [0, 2**21) (it keys the runs' rig noise), got {v!r}")
    return v


def parse_spec(data: dict[str, Any], where: str = "spec") -> Spec:
    """Validate a parsed TOML spec; every problem is one line naming the key, the rule and the value."""
    from furutalab.plant.rig import rig_names

    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise _fail(f"unknown key(s) {unknown}; allowed: {sorted(_TOP)}")
    plant = data.get("plant", "nominal")
    if plant not in ("nominal", "linear") and plant not in rig_names():
        raise _fail(f"plant must be 'nominal', 'linear' (Eq. 2 about upright) or a rig preset {rig_names()}, "
                    f"got {plant!r}")  # fmt: skip
    if plant == "linear" and data.get("uncertainty"):
        raise _fail("the linear plant takes no parameter uncertainty (it is the nominal linearisation)")
    t_final = data.get("t_final", 5.0)
    if not isinstance(t_final, int | float) or not 0 < t_final <= 600:
        raise _fail(f"t_final must be in (0, 600] s, got {t_final!r}")
    initial = data.get("initial", {})
    for k, v in initial.items():
        if k not in STATES:
            raise _fail(f"initial: unknown state {k!r} (one of {list(STATES)})")
        _grid(f"initial.{k}", v)
    dist = data.get("disturbances", [])
    for i, d in enumerate(dist):
        extra = set(d) - {"type", "axis", "t_start", "impulse", "width", "amplitude", "t_end"}
        if extra or d.get("type") not in ("tap", "step") or d.get("axis", "pendulum") not in ("arm", "pendulum"):
            raise _fail(f"disturbances[{i}] must be a tap (axis, t_start, impulse, width) or a step (axis, t_start, "
                        f"t_end, amplitude), got {d!r}")  # fmt: skip
        key = "impulse" if d["type"] == "tap" else "amplitude"
        if _grid(f"disturbances[{i}].{key}", d.get(key, 0.0)) is None:
            raise _fail(f"disturbances[{i}].{key}: use a grid or values (disturbance families are run in groups)")
    fr = data.get("friction")
    if fr is not None:
        if not isinstance(fr, dict) or set(fr) != {"T_c"}:
            raise _fail(f"friction must be a table with T_c (a number, grid or values) [N m], got {fr!r}")
        g = _grid("friction.T_c", fr["T_c"])
        if g is None or np.any(g < 0):
            raise _fail(f"friction.T_c must be a grid or values of torques >= 0 [N m], got {fr['T_c']!r}")
    chunk = data.get("chunk", 2000)
    samples = data.get("samples", 0)
    for k, v, lo in (("chunk", chunk, 1), ("samples", samples, 0), ("substeps", data.get("substeps", 5), 1)):
        if not isinstance(v, int) or v < lo:
            raise _fail(f"{k} must be a whole number >= {lo}, got {v!r}")
    randoms = any(_grid(f"initial.{k}", v) is None for k, v in initial.items()) or any(
        next(iter(v)) in ("relative", "normal") for v in data.get("uncertainty", {}).values()
    )
    if randoms and samples < 1:
        raise _fail("the spec has random entries (uniform, relative, normal) but samples = 0; set samples = N")
    band = data.get("success", {}).get("phi_band", 0.05)
    return Spec(
        data=data,
        name=str(data.get("name", where)),
        controllers=_controllers(data.get("controllers")),
        plant=plant,
        t_final=float(t_final),
        dt=float(data.get("dt", 1e-3)),
        substeps=int(data.get("substeps", 5)),
        chunk=chunk,
        seed=_seed(data.get("seed", 0)),
        samples=samples,
        initial=initial,
        uncertainty=_uncertainty(data.get("uncertainty", {})),
        disturbances=tuple(dist),
        success_band=float(band),
    )


def load_spec(path: str | Path) -> Spec:
    """Read and validate a TOML campaign spec."""
    from furutalab._io import read_toml

    return parse_spec(read_toml(path, "campaign spec"), Path(path).stem)


def group_values(spec: Spec) -> tuple[tuple[float, ...], ...]:
    """The disturbance families' values (one per disturbance), then the Coulomb T_c when the spec has a
    ``[friction]`` table: every combination is a group, run in chunks of its own."""
    vals: list[Any] = [
        _grid("d", d.get("impulse" if d["type"] == "tap" else "amplitude", 0.0)) for d in spec.disturbances
    ]
    if "friction" in spec.data:
        vals.append(_grid("friction.T_c", spec.data["friction"].get("T_c", 0.0)))
    return tuple(itertools.product(*vals)) if vals else ((),)


@dataclass(frozen=True)
class Runs:
    """The expanded runs: per run its controller, disturbance group, initial state and parameter errors."""

    controller: NDArray[np.int64]
    group: NDArray[np.int64]  # index into `groups` (disturbance values)
    x0: NDArray[np.float64]  # (n, 4)
    errors: NDArray[np.float64]  # (n, len(PARAMS)) relative parameter errors
    groups: tuple[tuple[float, ...], ...]

    @property
    def n(self) -> int:
        return int(self.controller.size)


def expand(spec: Spec) -> Runs:
    """All runs of ``spec``: controllers x disturbance values x state grids x parameter grids x samples."""
    grids = {k: _grid(f"initial.{k}", v) for k, v in spec.initial.items()}
    pgrids: dict[str, Any] = {k: _grid(f"uncertainty.{k}", v) for k, v in spec.uncertainty.items() if "grid" in v}
    groups = group_values(spec)
    fixed: list[Any] = [(k, g) for k, g in grids.items() if g is not None]
    points = list(itertools.product(*(g for _, g in fixed))) or [()]
    ppoints = list(itertools.product(*pgrids.values())) or [()]
    ns = max(spec.samples, 1)
    rng = np.random.default_rng(spec.seed)
    n_pts = len(points) * len(ppoints)
    rand_x = {
        k: rng.uniform(spec.initial[k]["uniform"][0], spec.initial[k]["uniform"][1], size=(n_pts, ns))
        for k, g in grids.items()
        if g is None
    }
    rand_p = {}
    for k, v in spec.uncertainty.items():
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
