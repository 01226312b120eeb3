"""Small input checks shared by the public API (messages name the argument, the rule and the value)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from furutalab.errors import DimensionError, ParameterError


def real_scalar(name: str, value: object, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a finite float, or raise :class:`ParameterError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {v!r}")
    if positive and v <= 0.0:
        raise ParameterError(f"{name} must be > 0, got {v!r}")
    if nonnegative and v < 0.0:
        raise ParameterError(f"{name} must be >= 0, got {v!r}")
    return v


def integer(name: str, value: object, *, minimum: int | None = None) -> int:
    """Return ``value`` as an int (no silent rounding), or raise :class:`ParameterError`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    v = int(value)
    if minimum is not None and v < minimum:
        raise ParameterError(f"{name} must be >= {minimum}, got {v}")
    return v


def array(name: str, value: ArrayLike, shape: Sequence[int | None]) -> NDArray[np.float64]:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` = any length)."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be an array of real numbers, got {value!r}") from exc
    want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape, strict=False)):
        raise DimensionError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))
        where = tuple(int(i) for i in bad[0])
        raise ParameterError(
            f"{name} must contain only finite values, got {len(bad)} non-finite, the first {a[where]} at index {where}"
        )
    return a


def square(name: str, value: ArrayLike, n: int | None = None) -> NDArray[np.float64]:
    """Return a finite square matrix (of size ``n`` if given)."""
    a = np.atleast_2d(np.asarray(value, dtype=np.float64)) if np.ndim(value) >= 1 else None
    if a is None or a.ndim != 2 or a.shape[0] != a.shape[1] or (n is not None and a.shape[0] != n):
        got = np.shape(value)
        want = f"({n}, {n})" if n is not None else "(n, n)"
        raise DimensionError(f"{name} must have shape {want}, got {got}")
    return array(name, a, (a.shape[0], a.shape[0]))


_D = TypeVar("_D")


def replace_fields(obj: _D, changes: dict[str, Any]) -> _D:
    """``dataclasses.replace`` that names unknown fields; the copy is validated again by ``__post_init__``."""
    names = {f.name for f in dataclasses.fields(obj)}  # type: ignore[arg-type]
    unknown = sorted(set(changes) - names)
    if unknown:
        raise ParameterError(f"{type(obj).__name__} has no field(s) {unknown}; fields are {sorted(names)}")
    return dataclasses.replace(obj, **changes)  # type: ignore[type-var]
