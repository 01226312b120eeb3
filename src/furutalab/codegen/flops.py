"""Floating-point operations of an exported controller, counted from the generated program (docs/codegen.md).

:func:`count_flops` compiles the exported ``<prefix>.c`` as C++ with every ``float`` and ``double`` replaced by a
number type that counts each operation by kind (template ``flop_count.cpp.j2``), steps it over measurements, and
returns the mean and the largest count per step. Nothing is estimated: a branch not taken costs nothing, a loop
counts as often as it runs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from furutalab._version import __version__
from furutalab.errors import ParameterError

__all__ = ["FLOP_KINDS", "count_flops", "cxx_compiler"]

#: the kinds counted: add (and subtract), mul, div, sqrt, compare, trig (calls of the export's own sine/cosine and
#: tanh, whose polynomials are counted in add, mul and div as well), floor/abs, and float/double conversions
FLOP_KINDS = ("add", "mul", "div", "sqrt", "compare", "trig", "floor/abs", "convert")


def cxx_compiler() -> str | None:
    """The C++ compiler :func:`count_flops` uses: ``$CXX``, else ``c++``, ``g++`` or ``clang++`` on ``PATH``.

    Returns
    -------
    str or None
        Its path, or None if there is none.

    Examples
    --------
    >>> cxx_compiler() is None or isinstance(cxx_compiler(), str)
    True
    """
    return os.environ.get("CXX") or shutil.which("c++") or shutil.which("g++") or shutil.which("clang++")


def count_flops(
    src_dir: str | Path, controller: Any, y: ArrayLike, *, prefix: str = "furuta_ctrl"
) -> dict[str, dict[str, float]]:
    """Count the floating-point operations of the export in ``src_dir`` per step, by kind.

    Parameters
    ----------
    src_dir : path
        Directory of the export (``<prefix>.h`` and ``<prefix>.c``; read only).
    controller : BuiltinController
        The exported controller (for its number of measurements and sample time).
    y : array_like
        Measurements (n, ny) [rad, rad/s] to step over from a reset state, for example closed-loop samples from
        :func:`furutalab.codegen.pil.reference_vectors`.
    prefix : str
        The export's prefix.

    Returns
    -------
    dict
        ``{"mean": {kind: per step}, "max": {kind: largest in one step}}`` over :data:`FLOP_KINDS`.

    Raises
    ------
    ParameterError
        No C++ compiler, bad measurements, or the build failed (with the compiler's message).

    Examples
    --------
    >>> import tempfile
    >>> import furutalab as fl
    >>> from furutalab.codegen import export_c
    >>> ctrl = fl.build("lq", fl.PendulumParams.preset("paper"))
    >>> d = tempfile.mkdtemp()
    >>> _ = export_c(ctrl, d)
    >>> f = count_flops(d, ctrl, [[0.0, 0.1, 0.0, 0.0]] * 3)
    >>> f["mean"]["mul"], f["mean"]["div"]
    (5.0, 0.0)
    """
    import jinja2

    cxx = cxx_compiler()
    if cxx is None:
        raise ParameterError("no C++ compiler (c++, g++ or clang++; or set CXX): the flops cannot be counted")
    ya = np.atleast_2d(np.asarray(y, dtype=np.float64))
    if ya.shape[0] < 1 or ya.shape[1] != controller.n_measurements:
        raise ParameterError(f"y must be (n, {controller.n_measurements}) with n >= 1, got {ya.shape}")
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("furutalab.codegen", "templates"),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    text = env.get_template("flop_count.cpp.j2").render(
        prefix=prefix,
        PREFIX=prefix.upper(),
        version=__version__,
        n=ya.shape[0],
        ny=ya.shape[1],
        dt=repr(float(controller.dt)),
        y_rows=[", ".join(float(v).hex() if np.isfinite(v) else repr(float(v)) for v in row) for row in ya],
    )
    with tempfile.TemporaryDirectory(prefix="furutalab-flops-") as tmp:
        src, exe = Path(tmp) / "flop_count.cpp", Path(tmp) / "flop_count"
        src.write_text(text)
        cmd = [cxx, "-std=c++17", "-O0", "-w", f"-I{Path(src_dir).resolve()}", str(src), "-o", str(exe)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise ParameterError(f"{' '.join(cmd)} failed:\n{r.stderr.strip()[:2000]}")
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    n = ya.shape[0]
    mean, most = {}, {}
    for line in out.splitlines():
        kind, total, peak = line.rsplit(" ", 2)
        mean[kind], most[kind] = int(total) / n, float(peak)
    return {"mean": mean, "max": most}
