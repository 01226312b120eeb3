"""Compilation settings shared by every compiled kernel (numba, cached on disk), and where that cache lives.

The cache of furutalab's kernels is keyed by a hash of the *kernel sources* only: the compiled functions'
code with docstrings removed, the module-level constants they read, and these settings. Editing a docstring
or a comment recompiles nothing; changing a kernel, or a kernel that it calls in another module, compiles
afresh (numba's own stamp, the file's time and size, misses the second case). The cache goes to
``$NUMBA_CACHE_DIR/furutalab`` when the user has set ``NUMBA_CACHE_DIR``, else to
``$XDG_CACHE_HOME/furutalab`` (``~/.cache/furutalab``). No numba setting of the process is changed: the
locator below answers only for functions defined in this package's files.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import os
import sys
from pathlib import Path
from typing import Any

import numba
from numba import njit
from numba.core import caching

#: Fast-math flags without the no-NaN / no-Inf assumptions (divergence checks stay valid) and without
#: re-association (the DOB's nearly cancelling coefficients keep their float64 accuracy, and a kernel gives
#: the same result wherever it is inlined).
FASTMATH = {"nsz", "arcp", "contract", "afn"}

_PACKAGE = Path(__file__).resolve().parent
_DECORATORS = (
    "kernel",
    "inline_kernel",
    "parallel_kernel",
    "block_kernel",
    "scalar_kernel",
    "exact_kernel",
    "exact_inline_kernel",
    "njit",
    "intrinsic",
)


def _strip_docstrings(node: ast.AST) -> ast.AST:
    for n in ast.walk(node):
        body = getattr(n, "body", None)
        if not isinstance(body, list) or not body:
            continue
        first = body[0]
        if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
            n.body = body[1:] or [ast.Pass()]  # type: ignore[attr-defined]
    return node


def _decorated(fn: ast.FunctionDef) -> bool:
    for d in fn.decorator_list:
        target = d.func if isinstance(d, ast.Call) else d
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in _DECORATORS:
            return True
    return False


def _kernel_nodes(path: Path) -> list[str]:
    """The AST dumps of a module's compiled functions (no docstrings) and of its module-level constants."""
    tree = ast.parse(path.read_bytes())
    out = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and _decorated(node):
            out.append(ast.dump(_strip_docstrings(node)))
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.Import, ast.ImportFrom)):
            out.append(ast.dump(node))
    return out


@functools.cache
def kernel_hash() -> str:
    """Hash of every kernel source of the package, numba's version and the Python version (16 hex digits)."""
    h = hashlib.sha256(f"{numba.__version__} {sys.version_info[:2]}".encode())
    for f in sorted(_PACKAGE.rglob("*.py")):
        text = f.read_text(encoding="utf-8")
        if f.name == "_jit.py" or any(f"@{d}" in text for d in _DECORATORS):
            h.update(str(f.relative_to(_PACKAGE)).encode())
            for dump in _kernel_nodes(f):
                h.update(dump.encode())
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """The directory that holds this version's compiled kernels."""
    user = os.environ.get("NUMBA_CACHE_DIR")
    base = Path(user) / "furutalab" if user else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return (base if user else base / "furutalab") / f"numba-{kernel_hash()}"


class KernelCacheLocator(caching._CacheLocator):
    """numba cache locator for furutalab's own kernels: keyed by :func:`kernel_hash`, not file times."""

    def __init__(self, py_func: object, py_file: str) -> None:
        rel = Path(py_file).resolve().parent.relative_to(_PACKAGE)
        self._cache_path = str(cache_root() / rel)
        self._py_file = py_file  # numba's warning for a function it cannot cache names this file

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> str:
        return kernel_hash()

    def get_disambiguator(self) -> str:
        return "k"  # the qualname already names the function; line numbers must not matter

    @classmethod
    def from_function(cls, py_func: object, py_file: str) -> KernelCacheLocator | None:
        try:
            Path(py_file).resolve().relative_to(_PACKAGE)
        except (ValueError, OSError):
            return None
        return cls(py_func, py_file)


_impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")  # noqa: B009 (renamed in numba 0.61)
if KernelCacheLocator not in _impl._locator_classes:
    _impl._locator_classes.insert(0, KernelCacheLocator)

#: The options of every decorator below state ``fastmath`` and ``_nrt`` explicitly. numba lets a function that
#: leaves them unset *inherit* them from the caller that first compiles it, and keeps (and caches) that one
#: compilation for every later call: a strict controller block first compiled from a fast-math loop would stay
#: fast-math in its standalone calls too, and which loop came first would decide the bits.
FAST: dict[str, Any] = {"error_model": "numpy", "fastmath": FASTMATH, "_nrt": True}
#: Strict IEEE arithmetic: no contraction into FMA, no reciprocal approximations; and no reference counting
#: (the controller blocks allocate nothing, and the atomic counts on their array arguments cost a rig batch a
#: fifth of its time).
EXACT: dict[str, Any] = {"error_model": "numpy", "fastmath": False, "_nrt": False}

#: Decorator for the hot kernels: cached, numpy error model (no zero-division branches), fast math.
kernel = njit(cache=True, **FAST)

#: Decorator for the controller blocks: strict IEEE arithmetic, so that the C the code generator writes
#: (furutalab.codegen) computes the same bits.
exact_kernel = njit(cache=True, **EXACT)
#: ... and their dispatcher, inlined into the engine's loops (there the loop's fast math applies) and strict when
#: called alone, as ``BuiltinController.step`` does.
exact_inline_kernel = njit(cache=True, inline="always", **EXACT)

#: Decorator for the per-block kernels of the SoA batches: fast math, and no reference counting (the caller
#: allocates their work arrays; inside, the per-lane views of them are then free of atomic operations).
block_kernel = njit(cache=True, **{**FAST, "_nrt": False})

#: Decorator for small kernels on scalars (sine/cosine, the logarithm, the plant's accelerations and friction, the
#: actuator, the rig's joint torques, the noise's hash): compiled and cached once each, and inlined into their callers
#: by LLVM (where it judges them small enough; a lane loop is vectorised only if it inlines them). numba's own inlining
#: (:data:`inline_kernel`) copies the callee's IR into every call site, block by block and each block with the whole
#: scope, and again at every level of nesting: that was most of the first compilation of the integrators. Their
#: fast-math flags leave out ``arcp``: inlined into a loop, a division by a parameter can otherwise be turned into a
#: multiplication by a hoisted reciprocal, and left as a call it would not, so the bits would depend on where LLVM
#: inlines (a batch run would no longer equal the single run). A scalar kernel keeps its own flags wherever it is
#: inlined, so the strict controller blocks (:data:`exact_kernel`) call only inline or strict kernels
#: (``plant.model.terms``, ``control.blocks._of_matvec``). The RK4 steps stay inline kernels: LLVM does not inline a
#: function that large into a lane loop, and the loop then no longer vectorises.
scalar_kernel = njit(cache=True, **{**FAST, "fastmath": FASTMATH - {"arcp"}})

#: Decorator for the parallel batch driver.
parallel_kernel = njit(cache=True, parallel=True, **FAST)

#: Decorator for small kernels on the integration path, inlined into their callers at numba-IR level
#: (array arguments make an out-of-line call cost as much as the arithmetic).
inline_kernel = njit(cache=True, inline="always", **FAST)
