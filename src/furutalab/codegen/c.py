"""Export a built-in controller as C99 for a microcontroller (docs/codegen.md).

The generated ``furuta_ctrl.c`` holds one C function per kind of block the controller uses, each the
operation-for-operation counterpart of the compiled block in :mod:`furutalab.control.blocks`, and a step
function that calls them in the controller's order with the coefficients baked into a constant table. There is
no dynamic memory and no mutable state outside the one state struct, and only ``<math.h>`` is needed.
"""

from __future__ import annotations

import binascii
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab._version import __version__
from furutalab.control.blocks import (
    APEX_BAND,
    BLK_DOB,
    BLK_FC,
    BLK_LPF,
    BLK_OFSMC,
    BLK_SAT,
    BLK_SELECT,
    BLK_STATE_FB,
    BLK_SWING,
    BLK_TABLE,
    BLK_VEL_PI,
    FC,
    LPF,
    OF_EXT,
    OF_M,
    OF_NW,
    OF_P,
    OFSMC_HEAD,
    OFSMC_MATRICES,
    SAT,
    SWING,
    SWING_FIELDS,
    n_registers,
    ofsmc_layout,
    vel_pi_layout,
)
from furutalab.control.controllers import BuiltinController
from furutalab.errors import ParameterError
from furutalab.plant.layouts import PLANT
from furutalab.plant.model import PLANT_SIZE

__all__ = ["ExportResult", "export_c", "cost", "dob_sizes", "compile_shared", "CompiledController", "PRECISIONS"]

PRECISIONS = ("float64", "float32")
PREFIX = "furuta_ctrl"


@dataclass(frozen=True)
class ExportResult:
    """The files written and the per-step cost of the exported controller.

    Attributes
    ----------
    header : Path
        ``<prefix>.h``.
    source : Path
        ``<prefix>.c``.
    cost : dict
        :func:`cost` of the controller in the export's precision.
    """

    header: Path
    source: Path
    cost: dict[str, Any] = field(default_factory=dict)


def _of_offsets(par: NDArray[np.float64], p0: int) -> list[int]:
    """Start of each OFSMC matrix in the parameter vector (from the block's declared layout)."""
    m, p, nw = int(par[p0 + OF_M]), int(par[p0 + OF_P]), int(par[p0 + OF_NW])
    lay = ofsmc_layout(m, p, nw, par[p0 + OF_EXT] > 0.5)
    return [p0 + lay.offset(name) for name in OFSMC_MATRICES]


def _dob_tables(c: BuiltinController) -> tuple[dict[int, tuple[int, int]], NDArray[np.float64], NDArray[np.float64]]:
    """The disturbance observers' coefficients and initial states, concatenated (a float32 export keeps only
    these in double), and where each observer block starts in them: block index to (coefficient, state)."""
    starts: dict[int, tuple[int, int]] = {}
    par: list[NDArray[np.float64]] = []
    st: list[NDArray[np.float64]] = []
    for b, blk in enumerate(c.blocks):
        if int(c.codes[b]) == BLK_DOB:
            starts[b] = (sum(v.size for v in par), sum(v.size for v in st))
            par.append(np.asarray(blk.par, dtype=np.float64))
            st.append(np.asarray(blk.state0, dtype=np.float64))
    return starts, np.concatenate([np.zeros(0), *par]), np.concatenate([np.zeros(0), *st])


def dob_sizes(c: BuiltinController) -> tuple[int, int]:
    """Return the number of coefficients and states of the disturbance observers of ``c``.

    A float32 export keeps these, and only these, in double.

    Parameters
    ----------
    c : BuiltinController
        The controller.

    Returns
    -------
    npar, nstate : int
        Coefficients and states of its observer blocks (0, 0 without an observer).

    Examples
    --------
    >>> import furutalab as fl
    >>> dob_sizes(fl.build("lq", fl.PendulumParams.preset("paper")))
    (0, 0)
    """
    _, par, st = _dob_tables(c)
    return int(par.size), int(st.size)


def _calls(c: BuiltinController, mixed: bool = False) -> tuple[list[str], list[list[int]]]:
    calls, offsets = [], []
    dob = _dob_tables(c)[0] if mixed else {}
    for b, code in enumerate(c.codes):
        p0, s0, g0 = int(c.poff[b]), int(c.soff[b]), int(c.goff[b])
        if code == BLK_OFSMC:
            offsets.append(_of_offsets(c.par, p0))
            calls.append(f"blk_ofsmc({p0}, of{len(offsets) - 1}, st, {s0}, sig, {g0}, reg)")
        elif code in (BLK_SAT, BLK_FC):
            calls.append(f"blk_{'sat' if code == BLK_SAT else 'fc'}({p0}, sig, {g0}, reg)")
        elif code == BLK_SELECT:
            calls.append("blk_select(reg)")
        else:
            name = {
                BLK_STATE_FB: "state_fb",
                BLK_DOB: "dob",
                BLK_LPF: "lpf",
                BLK_SWING: "swing",
                BLK_TABLE: "table",
                BLK_VEL_PI: "vel_pi",
            }[int(code)]
            where = "DST" if code == BLK_DOB else "st"
            if b in dob:  # the observer's own double tables
                p0, s0 = dob[b]
            calls.append(f"blk_{name}({p0}, {where}, {s0}, sig, {g0}, reg)")
    return calls, offsets


def _f32(v: float) -> str:
    """A float literal that C reads back as the same float32 (9 significant digits, always with a point)."""
    t = format(float(np.float32(v)), ".9g")
    if "." not in t and "e" not in t and "inf" not in t:
        t += ".0"
    return t + "f"


def _split_f32(v: float, bits: int, parts: int) -> list[float]:
    """``v`` as a sum of ``parts`` float32 numbers, all but the last with ``bits`` significant bits (so that an
    integer of ``24 - bits`` bits times each is exact in float)."""
    out, rest = [], float(v)
    for _ in range(parts - 1):
        m, e = np.frexp(rest)
        hi = float(np.ldexp(np.floor(m * 2.0**bits), int(e) - bits))
        out.append(hi)
        rest -= hi
    return [*out, float(np.float32(rest))]


def _trig_constants(single: bool) -> dict[str, dict[str, Any]]:
    """The literals of the C sine, cosine and tanh (furutalab.numerics.trig's constants; in float32 the
    polynomials rounded to float, the rounding constant 1.5 * 2^23 and pi/2 and ln 2 split for float)."""
    from furutalab.numerics.trig import SINCOS_CONSTANTS as SC
    from furutalab.numerics.trig import TANH_CONSTANTS as TC

    lit = _f32 if single else (lambda v: repr(float(v)))
    rnd = 1.5 * 2.0**23 if single else SC["round"]
    pio2 = _split_f32(float(np.sum(np.array(SC["pio2"]))), 12, 3) if single else list(SC["pio2"])
    ln2 = _split_f32(TC["ln2"][0] + TC["ln2"][1], 16, 2) if single else list(TC["ln2"])
    x_max = "6000" if single else "1e6"  # |n| < 2^12 (float) or 2^20 (double), n = x / (pi/2)
    trig = {"round": lit(rnd), "two_over_pi": lit(SC["two_over_pi"]), "pio2": [lit(v) for v in pio2],
            "sin": [lit(v) for v in SC["sin"]], "cos": [lit(v) for v in SC["cos"]], "x_max": x_max}  # fmt: skip
    th = {"clip": lit(TC["clip"]), "round": lit(rnd), "inv_ln2": lit(TC["inv_ln2"]), "ln2": [lit(v) for v in ln2],
          "exp": [lit(v) for v in TC["exp"]]}  # fmt: skip
    return {"trig": trig, "th": th}


def _rows(values: NDArray[np.float64], single: bool, per_row: int = 4) -> list[str]:
    bad = [float(v) for v in values if not np.isfinite(v)]
    if bad:
        raise ParameterError(f"the controller holds a non-finite coefficient ({bad[0]}); it cannot be exported")
    lits = [_f32(v) if single else repr(float(v)) for v in values]
    return [", ".join(lits[i : i + per_row]) + "," for i in range(0, len(lits), per_row)] or ["0,"]


def _outputs(c: BuiltinController) -> tuple[list[str], int]:
    if c._u_index.size:
        return [f"u[{i}] = sig[{int(j)}]" for i, j in enumerate(c._u_index)], int(c._u_index.size)
    return ["u[0] = reg[REG_U]"], 1


def _measurement(c: BuiltinController) -> str:
    return {"encoders": "[theta, phi] [rad]", "full-state": "[theta, phi, theta', phi'] [rad, rad/s]"}.get(
        c.sensor, f"{c.n_measurements} outputs of the design's C"
    )


def _short(v: Any) -> str:
    """Numbers rounded to 6 significant digits, for the header comment."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_short(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_short(x)}" for k, x in v.items()) + "}"
    return str(v)


def _wrap(line: str, width: int = 108) -> list[str]:
    """A header comment line wrapped at spaces (never inside a number), continuation lines indented."""
    import textwrap

    return textwrap.wrap(line, width, subsequent_indent="    ", break_long_words=False, break_on_hyphens=False)


def _provenance(c: BuiltinController, extra: dict[str, Any]) -> list[str]:
    d = c.description
    lines = [f"{k}: {v}" for k, v in extra.items()]
    for key in ("law", "torque_limit", "rho0", "rho_k1", "delta", "sliding_poles", "compensator_poles", "poles", "K"):
        if key in d:
            lines.append(f"{key}: {_short(d[key])}")
    if isinstance(d.get("dob"), dict):
        q = d["dob"]
        lines.append(f"DOB Q filter: {q.get('q')}, inverse {q.get('inverse')}, angles {q.get('angles')}")
    if "swingup" in d:
        lines.append(f"swing-up: {_short(d['swingup'])}")
    out = []
    for ln in lines:
        out.extend(_wrap(ln.replace("*/", "* /")))
    return out


def _double_message(c: BuiltinController, precision: str, prefix: str) -> str:
    """What the compile-time guard says on a target whose double has fewer than 53 bits (AVR)."""
    if precision == "float64" and BLK_DOB not in {int(v) for v in c.codes}:
        return (
            f"this float64 export needs a 64-bit double, and this target's double is 32-bit: "
            f"export with --precision float32 (furutalab export ... --precision float32 --prefix {prefix})"
        )
    return (
        "the disturbance observer needs a 64-bit double (its filters have poles near z = 1; in 32-bit arithmetic "
        "the closed loop falls), and this target's double is 32-bit: export a controller without the observer "
        "(lq, ofsmc) with --precision float32, or use a target with a 64-bit double"
    )


def checksum(header_rows: list[str]) -> str:
    """CRC-32 (hex) of the coefficient and initial-state literals, as the C files print them."""
    return format(binascii.crc32("\n".join(header_rows).encode()), "08x")


_PREFIX_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,30}")


def check_prefix(prefix: str) -> str:
    """``prefix`` if it is a C identifier of at most 31 characters that starts with a letter."""
    if not isinstance(prefix, str) or not _PREFIX_RE.fullmatch(prefix):
        raise ParameterError(
            f"prefix must be a C identifier of 1-31 letters, digits and underscores starting with a letter, "
            f"got {prefix!r}"
        )
    return prefix


def _template_offsets() -> dict[str, dict[str, int]]:
    """The fixed parameter offsets the C template reads, by block, from the blocks' declared layouts
    (:mod:`furutalab.control.blocks`, docs/compiled.md): the swing-up's fields relative to the end of its plant
    vector, the plant's, the OFSMC header's, the friction compensator's, the torque limit's, the sensor filter's
    and the velocity PI loop's."""
    vel = vel_pi_layout(1)
    return {
        "sw": {n: SWING.offset(n) - PLANT.size for n in SWING_FIELDS},
        "pl": {n: PLANT.offset(n) for n in PLANT.names},
        "of": {n: OFSMC_HEAD.offset(n) for n in OFSMC_HEAD.names},
        "fc": {n: FC.offset(n) for n in FC.names},
        "sat": {n: SAT.offset(n) for n in SAT.names},
        "lpf": {n: LPF.offset(n) for n in LPF.names},
        "vel": {n: vel.offset(n) for n in vel.names},
    }


def _render(
    c: BuiltinController, precision: str, provenance: dict[str, Any], command: str, prefix: str
) -> tuple[str, str]:
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("furutalab.codegen", "templates"),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    single = precision == "float32"
    mixed = single and BLK_DOB in set(int(v) for v in c.codes)
    calls, offsets = _calls(c, mixed)
    outputs, nu = _outputs(c)
    nst = max(int(c.state0.size), 1)
    par_rows, st_rows = _rows(c.par, single), _rows(np.resize(c.state0, nst) if c.state0.size else np.zeros(1), single)
    _, dpar, dst = _dob_tables(c)
    ctx = {
        "prefix": prefix,
        "PREFIX": prefix.upper(),
        "guard": prefix.upper() + "_H",
        "version": __version__,
        "checksum": checksum(par_rows + st_rows),
        "needs_double": precision == "float64" or mixed,
        "double_message": _double_message(c, precision, prefix),
        "command": command,
        "name": c.name,
        "precision": precision,
        "single": single,
        "ctype": "float" if single else "double",
        "dt": repr(c.dt),
        "dt_literal": _f32(c.dt) if single else repr(c.dt),
        "ny": c.n_measurements,
        "nu": nu,
        "measurement": _measurement(c),
        "nsig": max(len(c.signal_names), 1),
        "nst": nst,
        "nreg": n_registers(c.n_measurements),
        "npar": int(c.par.size),
        "par_bytes": int(c.par.size) * (4 if single else 8),
        "par_rows": par_rows,
        "st_rows": st_rows,
        "signal_names": list(c.signal_names) or ["none"],
        "codes": sorted({int(v) for v in c.codes}),
        "mixed": mixed,
        "par_rows_d": _rows(dpar, False),
        "st_rows_d": _rows(dst, False),
        "npar_d": max(int(dpar.size), 1),
        "nst_d": max(int(dst.size), 1),
        "plant_size": PLANT_SIZE,
        **_template_offsets(),
        "apex_band": repr(float(APEX_BAND)),
        "calls": calls,
        "of_offsets": offsets,
        "outputs": outputs,
        "provenance": _provenance(c, provenance),
        **_trig_constants(single),
    }
    return env.get_template("furuta_ctrl.h.j2").render(**ctx), env.get_template("furuta_ctrl.c.j2").render(**ctx)


def _writable_dir(out: Path) -> Path:
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {str(out)!r} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=out, prefix=".probe-", delete=True)  # noqa: SIM115
        probe.close()
    except OSError as exc:
        raise ParameterError(f"--out {str(out)!r} cannot be written: {exc.strerror or exc}") from None
    return out


def export_c(
    controller: BuiltinController,
    out_dir: str | Path,
    *,
    precision: str = "float64",
    dt: float | None = None,
    provenance: dict[str, Any] | None = None,
    command: str = "furutalab.codegen.export_c(controller, out_dir, ...) from Python",
    prefix: str = PREFIX,
) -> ExportResult:
    """Write ``<prefix>.h`` and ``<prefix>.c`` for ``controller`` into ``out_dir``.

    Each file is replaced atomically. The files depend only on the design, the options and the furutalab version
    (no timestamp).

    Parameters
    ----------
    controller : BuiltinController
        Any built-in controller (``furutalab.build``, ``build_swingup``, or one from a general OFSMC design).
    out_dir : path
        Directory to write into (created if needed).
    precision : {"float64", "float32"}
        The C type of every number (coefficients, state, arithmetic).
    dt : float, optional
        The sample time [s] the target runs at; refused if the controller was designed for another.
    provenance : dict, optional
        Extra lines for the header comment (rig, params, ...).
    command : str
        The command that regenerates the files, for the header comment.
    prefix : str
        The C name of the files, functions, types and macros (``<prefix>_step``, ``<PREFIX>_DT``, ...), so that
        two exported controllers link into one firmware.

    Returns
    -------
    ExportResult
        The two files and the controller's :func:`cost`.

    Raises
    ------
    ParameterError
        Not a built-in controller, an unknown precision, another sample time, a bad prefix, a non-finite
        coefficient, or an ``out_dir`` that cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> import furutalab as fl
    >>> ctrl = fl.build("ofsmc_do", fl.PendulumParams.preset("paper"))
    >>> res = export_c(ctrl, tempfile.mkdtemp())
    >>> res.source.name, res.cost["transcendental_calls"]["sqrt"]
    ('furuta_ctrl.c', 2)
    """
    from furutalab._io import atomic_write_text

    if not isinstance(controller, BuiltinController):
        raise ParameterError(
            "only built-in controllers (furutalab.build, build_swingup) can be exported, "
            f"got {type(controller).__name__}"
        )
    if precision not in PRECISIONS:
        raise ParameterError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if dt is not None and abs(dt - controller.dt) > 1e-12 * controller.dt:
        raise ParameterError(
            f"dt = {dt:g} s, but controller {controller.name!r} was designed for dt = {controller.dt:g} s; "
            "build it for the target's sample time (build(..., dt=...))"
        )
    check_prefix(prefix)
    out = _writable_dir(Path(out_dir))
    h, src = _render(controller, precision, dict(provenance or {}), command, prefix)
    return ExportResult(
        atomic_write_text(out / f"{prefix}.h", h),
        atomic_write_text(out / f"{prefix}.c", src),
        cost(controller, precision),
    )


# ------------------------------------------------------------------------------------ cost
def _block_cost(code: int, par: NDArray[np.float64], p0: int) -> tuple[int, dict[str, int]]:
    """Floating-point operations (add, sub, mul, div, compare and clip counted as one each) and the
    transcendental calls of one step of a block, counted from its C source."""
    if code == BLK_STATE_FB:
        ny = int(par[p0])
        return 3 * ny + 2, {}
    if code == BLK_SAT:
        return 2, {}
    if code == BLK_FC:
        return 5, {}
    if code == BLK_SELECT:
        return 1, {}
    if code == BLK_LPF:
        return 2 * 20 + 1, {}
    if code == BLK_DOB:
        ny, nu = int(par[p0]), int(par[p0 + 1])
        return 4 * nu + 6 * ny + 8, {}
    if code == BLK_OFSMC:
        m, p, nw = int(par[p0 + OF_M]), int(par[p0 + OF_P]), int(par[p0 + OF_NW])
        pa = p + m if par[p0 + OF_EXT] > 0.5 else p
        mv = 2 * (nw * nw + 2 * nw * pa)  # the compensator update
        mv += 2 * m * (2 * nw + 2 * pa) + 2 * m * m + 2 * m * m  # s, u_L, P s, L^-1 P s
        return mv + 8 * m + 12, {"sqrt": 2}
    if code == BLK_SWING:
        return 75 + 2 * 48 + 26, {"sin": 1, "cos": 1, "tanh": 1, "floor": 1, "sqrt": 4}
    if code == BLK_TABLE:
        return 1, {}
    if code == BLK_VEL_PI:
        return 10, {}
    raise ParameterError(f"unknown block code {code}")


def cost(controller: BuiltinController, precision: str = "float64") -> dict[str, Any]:
    """Per-step cost of a controller on a target, from its blocks' formulas and its tables.

    The floating-point operations here are each block's formula written out once (the add, sub, mul, div,
    compare and clip of its C source, one each, loops at their sizes): a static figure. The operations the
    generated program really executes, by kind and step, are counted by :func:`furutalab.codegen.flops.count_flops`
    (``furutalab export`` prints those); instruction counts and code sizes on a Cortex-M4F by
    :mod:`furutalab.codegen.pil` (docs/codegen.md).

    Parameters
    ----------
    controller : BuiltinController
        The controller.
    precision : {"float64", "float32"}
        The export's precision.

    Returns
    -------
    dict
        ``precision``; ``flops`` (the static figure above); ``transcendental_calls`` (sin, cos, tanh, sqrt,
        floor: calls per step, the sine, cosine and tanh being the export's own arithmetic); ``state_bytes``
        (``sizeof`` the state struct, :func:`state_struct_size`); ``constant_bytes`` (the coefficient and
        initial-state tables, and in float32 the observers' double tables).

    Examples
    --------
    >>> import furutalab as fl
    >>> c = cost(fl.build("lq", fl.PendulumParams.preset("paper")))
    >>> c["flops"], c["constant_bytes"], c["state_bytes"]
    (16, 112, 184)
    """
    size = 4 if precision == "float32" else 8
    flops, calls = 0, {"sin": 0, "cos": 0, "tanh": 0, "sqrt": 0, "floor": 0}
    for b, code in enumerate(controller.codes):
        f, t = _block_cost(int(code), controller.par, int(controller.poff[b]))
        flops += f
        for k, v in t.items():
            calls[k] += v
    nst = max(int(controller.state0.size), 1)
    npar = int(controller.par.size)
    nd = sum(dob_sizes(controller)) if size == 4 else 0  # a float32 export's double observer tables
    return {
        "precision": precision,
        "flops": flops,
        "transcendental_calls": calls,
        "state_bytes": state_struct_size(controller, precision),
        "constant_bytes": size * (npar + nst) + 8 * nd,
    }


def state_struct_size(controller: BuiltinController, precision: str = "float64") -> int:
    """``sizeof(<prefix>_state)`` [bytes] with the host's C layout (the same as the ARM EABI's: a double is
    8-byte aligned), from a :mod:`ctypes` structure of the same members, padding included."""
    import ctypes

    real = ctypes.c_float if precision == "float32" else ctypes.c_double
    nst = max(int(controller.state0.size), 1)
    members: list[tuple[str, Any]] = [
        ("st", real * nst),
        ("sig", real * max(len(controller.signal_names), 1)),
        ("reg", real * n_registers(controller.n_measurements)),
    ]
    if precision == "float32" and BLK_DOB in {int(v) for v in controller.codes}:
        members.append(("dst", ctypes.c_double * max(dob_sizes(controller)[1], 1)))
    members.append(("fault", ctypes.c_int))
    layout = type("State", (ctypes.Structure,), {"_fields_": members})
    return int(ctypes.sizeof(layout))


# ------------------------------------------------------------------------------------ build and load
WARN_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


def compile_shared(
    src_dir: str | Path, *, cc: str | None = None, flags: tuple[str, ...] = ("-O2",), prefix: str = PREFIX
) -> Path:
    """Compile the exported controller into a shared library (for ctypes).

    With the warning flags of :data:`WARN_FLAGS` (warnings are errors) and ``-lm``.

    Parameters
    ----------
    src_dir : path
        Directory of the export; the library is written there.
    cc : str, optional
        The C compiler (default: ``$CC``, else ``cc`` or ``gcc`` on ``PATH``).
    flags : tuple of str
        More flags (optimisation, ``-march``, ...).
    prefix : str
        The export's prefix.

    Returns
    -------
    Path
        ``lib<prefix>.so``.

    Raises
    ------
    ParameterError
        No compiler, or the compiler failed (its message included).
    """
    cc = cc or os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise ParameterError("no C compiler found (install gcc, or set CC)")
    d = Path(src_dir)
    lib = d / f"lib{prefix}.so"
    cmd = [cc, *WARN_FLAGS, *flags, "-shared", "-fPIC", str(d / f"{prefix}.c"), "-o", str(lib), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise ParameterError(f"{' '.join(cmd)} failed:\n{r.stderr.strip()}")
    return lib


class CompiledController:
    """An exported, compiled controller driven through ctypes.

    ``reset()`` and ``step(t, y)`` as any furutalab controller, so :func:`furutalab.simulate` can run it in the
    loop; ``status`` is what the C step returned last (the codes of :attr:`BuiltinController.status`).

    Parameters
    ----------
    lib : path
        The shared library (:func:`compile_shared`).
    controller : BuiltinController
        The exported controller (for its layout, sample time and sensor).
    precision : {"float64", "float32"}
        The export's precision.
    prefix : str
        The export's prefix.
    """

    def __init__(
        self, lib: str | Path, controller: BuiltinController, precision: str = "float64", prefix: str = PREFIX
    ) -> None:
        import ctypes

        self.dt = controller.dt
        self.name = f"{controller.name} (C, {precision})"
        self.sensor = controller.sensor
        self.n_measurements = controller.n_measurements
        self._real = ctypes.c_float if precision == "float32" else ctypes.c_double
        self._np = np.float32 if precision == "float32" else np.float64
        self._lib = ctypes.CDLL(str(Path(lib).resolve()))
        size = self._lib[f"{prefix}_state_size"]
        size.restype = ctypes.c_ulong
        self._state = (ctypes.c_double * (int(size()) // 8 + 1))()  # 8-byte aligned
        self._layout = (
            max(int(controller.state0.size), 1),
            max(len(controller.signal_names), 1),
            n_registers(controller.n_measurements),
        )
        self._mixed = precision == "float32" and BLK_DOB in set(int(v) for v in controller.codes)
        self._ndst = max(dob_sizes(controller)[1], 1)
        self._nu = int(controller._u_index.size) or 1
        self._y = np.zeros(self.n_measurements, dtype=self._np)
        self._u = np.zeros(self._nu, dtype=self._np)
        self.state_size = int(size())
        self._step = self._lib[f"{prefix}_step"]
        self._step.argtypes = [ctypes.c_void_p, self._real, ctypes.c_void_p, ctypes.c_void_p]
        self._step.restype = ctypes.c_int
        self.status = 0
        self._reset = self._lib[f"{prefix}_reset"]
        self._reset.argtypes = [ctypes.c_void_p]
        self.reset()

    def reset(self) -> None:
        """Return the C controller to its initial state and clear a latched fault (``<prefix>_reset``)."""
        self._reset(self._state)
        self.status = 0

    def arrays(self) -> dict[str, NDArray[Any]]:
        """Return views of the C state struct.

        Returns
        -------
        dict
            ``st``, ``sig``, ``reg`` in the layout of :class:`BuiltinController`'s state, signals and registers
            (and ``dst``, the disturbance observers' double states of a float32 export, concatenated:
            :func:`dob_sizes`).
        """
        raw = np.frombuffer(memoryview(self._state).cast("B"), dtype=np.uint8)
        nst, nsig, nreg = self._layout
        size = np.dtype(self._np).itemsize
        out: dict[str, NDArray[Any]] = {}
        o = 0
        for name, n in (("st", nst), ("sig", nsig), ("reg", nreg)):
            out[name] = raw[o : o + n * size].view(self._np)
            o += n * size
        if self._mixed:
            o = -(-o // 8) * 8
            out["dst"] = raw[o : o + 8 * self._ndst].view(np.float64)
        return out

    def step(self, t: float, y: Any) -> Any:
        """One sample of the C step (``<prefix>_step``); its status in :attr:`status`.

        Parameters
        ----------
        t : float
            Time [s].
        y : array_like
            The measurement (``controller.n_measurements`` numbers) [rad, rad/s].

        Returns
        -------
        float or ndarray
            The command [N m] (an array for a multi-input design); 0 while a fault is latched.
        """
        with np.errstate(over="ignore"):  # a huge measurement becomes an infinity in float32: a fault
            self._y[:] = y
        self.status = int(self._step(self._state, t, self._y.ctypes.data, self._u.ctypes.data))
        return float(self._u[0]) if self._nu == 1 else self._u.astype(float)
