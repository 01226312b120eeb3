"""Processor in the loop: the exported controller on an emulated Cortex-M4F (docs/codegen.md).

:func:`reference_vectors` records measurements and the Python step's commands in a closed loop,
:func:`write_test_vectors` writes them as ``<prefix>_test.c`` with ``<prefix>_selftest()``, :func:`build_m4`
cross-compiles the export, the vectors and a driver for QEMU's ``mps2-an386`` board (a Cortex-M4 with FPU) with
newlib's semihosting runtime, and :func:`run_m4` runs it under ``qemu-system-arm`` and counts the instructions the
target executes per step (QEMU's translation-block log: the instructions of every block, summed over its runs).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from furutalab._version import __version__
from furutalab.errors import ParameterError

__all__ = [
    "M4_FLAGS",
    "M4_TOOLS",
    "PilRun",
    "reference_vectors",
    "write_test_vectors",
    "build_m4",
    "run_m4",
    "linked_size",
    "missing_tools",
    "export_test_vectors",
    "OP_KINDS",
    "check_on_target",
]

#: compiler flags of a Cortex-M4F with its single-precision FPU (hard-float calling convention)
M4_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
#: the programs the processor-in-the-loop run needs (Debian: gcc-arm-none-eabi, libnewlib-arm-none-eabi,
#: qemu-system-arm)
M4_TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm")


def missing_tools() -> list[str]:
    """The programs of :data:`M4_TOOLS` that are not on ``PATH``.

    Returns
    -------
    list of str
        Their names (empty: the processor-in-the-loop run can go ahead).

    Examples
    --------
    >>> isinstance(missing_tools(), list)
    True
    """
    return [t for t in M4_TOOLS if shutil.which(t) is None]


class _Recorder:
    """Runs a controller in the loop and records what it was given and what it returned."""

    def __init__(self, ctrl: Any) -> None:
        self.c, self.dt, self.sensor = ctrl, ctrl.dt, ctrl.sensor
        self.y: list[NDArray[np.float64]] = []
        self.u: list[NDArray[np.float64]] = []
        self.status: list[int] = []

    def reset(self) -> None:
        self.c.reset()
        self.y, self.u, self.status = [], [], []

    def step(self, t: float, y: Any) -> Any:
        u = self.c.step(t, y)
        self.y.append(np.array(y, dtype=np.float64))
        self.u.append(np.atleast_1d(np.asarray(u, dtype=np.float64)).copy())
        self.status.append(int(self.c.status))
        return u


def reference_vectors(
    controller: Any, plant: Any, n: int, x0: ArrayLike = (0.0, 0.3, 0.0, 0.0), substeps: int = 4
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """``n`` consecutive samples of a controller's Python step in the closed loop.

    Parameters
    ----------
    controller : BuiltinController
        The controller (its ``step`` is called, so its ``status`` is recorded too).
    plant : PendulumParams or Rig
        The plant of the loop (:func:`furutalab.simulate`).
    n : int
        Number of samples.
    x0 : sequence of 4 floats
        Initial state ``[theta, phi, theta_dot, phi_dot]`` [rad, rad/s].
    substeps : int
        RK4 sub-steps per sample.

    Returns
    -------
    y, u, status : ndarray
        The measurements (n, ny) [rad], the commands (n, nu) [N m] and the status codes (n,) the step returned.
    """
    from furutalab.sim.simulate import Scenario, simulate

    rec = _Recorder(controller)
    xa = np.asarray(x0, dtype=np.float64).ravel()
    if xa.size != 4:
        raise ParameterError(f"x0 must be 4 numbers [theta, phi, theta_dot, phi_dot], got {xa.size}")
    sc = Scenario(
        x0=(float(xa[0]), float(xa[1]), float(xa[2]), float(xa[3])),
        t_final=n * controller.dt,
        dt=controller.dt,
        substeps=substeps,
        fall_angle=None,
    )
    simulate(plant, rec, sc)
    return np.array(rec.y[:n]), np.array(rec.u[:n]), np.array(rec.status[:n], dtype=np.int64)


def _hex(v: float, single: bool) -> str:
    """An exact C99 literal of ``v`` (hexadecimal floating constant, or a <math.h> macro if not finite)."""
    if np.isnan(v):
        return "NAN"
    if np.isinf(v):
        return "INFINITY" if v > 0 else "-INFINITY"
    if single:
        return float(np.float32(v)).hex() + "f"
    return float(v).hex()


def _rows(values: NDArray[Any], lit: Any, per_row: int = 4) -> list[str]:
    lits = [lit(v) for v in values.ravel()]
    return [", ".join(lits[i : i + per_row]) + "," for i in range(0, len(lits), per_row)]


def write_test_vectors(
    out_dir: str | Path,
    controller: Any,
    y: ArrayLike,
    u: ArrayLike,
    status: ArrayLike,
    *,
    precision: str = "float64",
    prefix: str = "furuta_ctrl",
    source: str = "the Python step (BuiltinController.step)",
) -> Path:
    """Write ``<prefix>_test.c``: the test vectors and ``int <prefix>_selftest(void)``.

    The self-test replays the vectors from a reset state and returns the number of samples whose command differs
    in any bit or whose status differs.

    Parameters
    ----------
    out_dir : path
        Directory of the export.
    controller : BuiltinController
        The exported controller (for its name and number of measurements).
    y, u, status : array_like
        Measurements (n, ny) [rad], expected commands (n, nu) [N m] and expected status codes (n,). In float32 they
        are rounded to float32, so the expected commands must come from a float32 build.
    precision : {"float64", "float32"}
        The export's precision.
    prefix : str
        The export's prefix.
    source : str
        Where the expected commands come from, for the file's comment.

    Returns
    -------
    Path
        The file written (atomically).
    """
    import jinja2

    from furutalab._io import atomic_write_text

    ya, ua = np.atleast_2d(np.asarray(y, dtype=np.float64)), np.asarray(u, dtype=np.float64)
    sa = np.asarray(status, dtype=np.int64).ravel()
    n = ya.shape[0]
    ua = ua.reshape(n, -1)
    if n == 0 or sa.size != n or ya.shape[1] != controller.n_measurements:
        raise ParameterError(
            f"test vectors must be y (n, {controller.n_measurements}), u (n, nu) and status (n,) with n >= 1, "
            f"got y {ya.shape}, u {ua.shape}, status {sa.shape}"
        )
    single = precision == "float32"
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("furutalab.codegen", "templates"),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    text = env.get_template("furuta_ctrl_test.c.j2").render(
        prefix=prefix,
        PREFIX=prefix.upper(),
        version=__version__,
        name=controller.name,
        precision=precision,
        source=source,
        n=n,
        ny=ya.shape[1],
        nu=ua.shape[1],
        y_rows=_rows(ya, lambda v: _hex(v, single)),
        u_rows=_rows(ua, lambda v: _hex(v, single)),
        status_rows=_rows(sa, str, 16),
    )
    return atomic_write_text(Path(out_dir) / f"{prefix}_test.c", text)


# ------------------------------------------------------------------------------------ build and run
def _render(name: str, **ctx: Any) -> str:
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("furutalab.codegen", "templates"),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    return env.get_template(name).render(**ctx)


def _cc(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise ParameterError(f"{' '.join(cmd)} failed:\n{r.stderr.strip()}")


def build_m4(
    src_dir: str | Path,
    *,
    prefix: str = "furuta_ctrl",
    opt: str = "-O2",
    selftest: bool = True,
    extra_flags: tuple[str, ...] = (),
) -> Path:
    """Cross-compile the export, its test vectors and the driver for QEMU's mps2-an386 (Cortex-M4F).

    The flags are :data:`M4_FLAGS`, ``-std=gnu11`` (the IDEs' default) and ``-ffp-contract=off``.

    Parameters
    ----------
    src_dir : path
        Directory of the export and its test vectors; the driver and the ELF file are written there.
    prefix : str
        The export's prefix.
    opt : str
        Optimisation flag.
    selftest : bool
        Run ``<prefix>_selftest()`` before the counted pass.
    extra_flags : tuple of str
        More compiler flags.

    Returns
    -------
    Path
        The ELF file.
    """
    d = Path(src_dir)
    (d / "pil_startup.c").write_text(_render("pil_startup.c.j2"))
    (d / "pil_main.c").write_text(_render("pil_main.c.j2", prefix=prefix, PREFIX=prefix.upper(), selftest=selftest))
    elf = d / f"{prefix}_pil.elf"
    srcs = [d / f"{prefix}.c", d / f"{prefix}_test.c", d / "pil_main.c", d / "pil_startup.c"]
    _cc([
        "arm-none-eabi-gcc", *M4_FLAGS, "-std=gnu11", opt, "-ffp-contract=off", *extra_flags, f"-I{d}",
        "--specs=rdimon.specs", "-Wl,--section-start=.vectors=0x0", *map(str, srcs), "-lm", "-o", str(elf),
    ])  # fmt: skip
    return elf


@dataclass(frozen=True)
class PilRun:
    """One run on the emulated target.

    Attributes
    ----------
    returncode : int
        The target's exit status (0: the self-test found no mismatch).
    output : str
        What it printed.
    instructions : int
        Instructions executed between the driver's two marks (one pass of the step over the test vectors).
    steps : int
        Steps in that pass.
    ops : dict
        Floating-point operations in that pass by kind (:data:`OP_KINDS`).
    mismatches : int
        Samples the self-test found different from the test vectors (-1: not parsed, see :func:`check_on_target`).
    max_error : float
        The largest difference of a command from its test vector [N m] (NaN: not parsed).
    """

    returncode: int
    output: str
    instructions: int
    steps: int
    ops: dict[str, int]
    mismatches: int = -1
    max_error: float = float("nan")

    @property
    def per_step(self) -> float:
        """Instructions per step (the pass's total over its steps)."""
        return self.instructions / max(self.steps, 1)

    def ops_per_step(self) -> dict[str, float]:
        """Floating-point operations per step, by kind.

        Returns
        -------
        dict
            Kind (:data:`OP_KINDS`) to the mean count per step; kinds that did not occur are left out.
        """
        return {k: v / max(self.steps, 1) for k, v in self.ops.items()}


#: the kinds of floating-point operation counted on the target: single-precision FPU instructions by mnemonic,
#: double-precision operations by the soft-float routine called (the M4F's FPU is single precision), and libm calls
OP_KINDS = {
    "f32 add/sub": ("vadd.f32", "vsub.f32"),
    "f32 mul": ("vmul.f32", "vnmul.f32"),
    "f32 div": ("vdiv.f32",),
    "f32 sqrt": ("vsqrt.f32",),
    "f32 compare": ("vcmp.f32", "vcmpe.f32"),
    "f64 add/sub": ("__aeabi_dadd", "__aeabi_dsub", "__aeabi_drsub"),
    "f64 mul": ("__aeabi_dmul",),
    "f64 div": ("__aeabi_ddiv", "__aeabi_drdiv"),
    "f64 compare": (
        "__aeabi_dcmpeq",
        "__aeabi_dcmplt",
        "__aeabi_dcmple",
        "__aeabi_dcmpge",
        "__aeabi_dcmpgt",
        "__aeabi_dcmpun",
        "__aeabi_cdcmple",
        "__aeabi_cdrcmple",
    ),  # fmt: skip
    "f32<->f64": ("__aeabi_f2d", "__aeabi_d2f"),
    "libm": ("sin", "cos", "tanh", "sqrt", "floor", "sinf", "cosf", "tanhf", "sqrtf", "floorf"),
}
# the dcmp* routines call __aeabi_cdcmple themselves: those inner calls are not operations of their own
_DCMP_VIA_CD = ("__aeabi_dcmpeq", "__aeabi_dcmplt", "__aeabi_dcmple", "__aeabi_dcmpge", "__aeabi_dcmpgt")


def _mnemonic(line: str) -> str:
    """The mnemonic of one ``in_asm`` line (address, instruction halfwords, mnemonic, operands)."""
    for tok in line.split()[1:]:
        if not re.fullmatch(r"[0-9a-f]{4}", tok):
            return tok
    return ""


def _count(log: Path, mark: int, symbols: dict[int, str]) -> tuple[int, dict[str, int]]:
    """Instructions executed between the first two executions of the block at ``mark`` (pil_mark): each block's
    size from the ``in_asm`` log, summed over its ``exec`` entries; and the operations of :data:`OP_KINDS`."""
    size: dict[int, int] = {}
    mnem: dict[int, list[str]] = {}
    seen: dict[str, int] = {}
    total, inside, marks, cur = 0, False, 0, -1
    with log.open() as f:
        for line in f:
            if line.startswith("Trace "):
                pc = int(line.split("[", 1)[1].split("/")[1], 16)
                if pc == mark:
                    marks += 1
                    inside = marks == 1
                    if marks == 2:
                        return total, _kinds(seen)
                elif inside:
                    total += size[pc]
                    for m in mnem[pc]:
                        seen[m] = seen.get(m, 0) + 1
                    if pc in symbols:
                        seen[symbols[pc]] = seen.get(symbols[pc], 0) + 1
            elif line.startswith("IN:"):
                cur = -1
            elif line.startswith("0x"):
                if cur < 0:
                    cur = int(line[2:10], 16)
                    size[cur], mnem[cur] = 0, []
                size[cur] += 1
                m = _mnemonic(line)
                if m.startswith("v"):
                    mnem[cur].append(m)
    raise ParameterError(f"the QEMU log {log} does not hold two executions of pil_mark")


def _kinds(seen: dict[str, int]) -> dict[str, int]:
    out = {k: sum(seen.get(n, 0) for n in names) for k, names in OP_KINDS.items()}
    out["f64 compare"] -= min(seen.get("__aeabi_cdcmple", 0), sum(seen.get(n, 0) for n in _DCMP_VIA_CD))
    return {k: v for k, v in out.items() if v}


def _symbols(elf: Path) -> dict[str, int]:
    r = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True)
    out = {}
    for line in r.stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            out[parts[2]] = int(parts[0], 16) & ~1
    return out


def run_m4(elf: str | Path, steps: int, *, timeout: float = 600.0) -> PilRun:
    """Run ``elf`` on ``qemu-system-arm -M mps2-an386`` and count the instructions between the driver's marks.

    The run uses semihosting (the target's ``printf`` and exit status reach the host).

    Parameters
    ----------
    elf : path
        From :func:`build_m4`.
    steps : int
        Steps of the controller between the marks (the number of test vectors).
    timeout : float
        Seconds before QEMU is stopped.

    Returns
    -------
    PilRun
        Exit status, output, instruction count and operations by kind.
    """
    e = Path(elf)
    syms = _symbols(e)
    if "pil_mark" not in syms:
        raise ParameterError(f"{e} has no symbol pil_mark: not built by build_m4")
    watch = {syms[n]: n for names in OP_KINDS.values() for n in names if n in syms and not n.startswith("v")}
    watch.pop(syms.get("__aeabi_cdcmpeq", -1), None)
    if "__aeabi_cdcmple" in syms:  # cdcmpeq and cdcmple share their code
        watch[syms["__aeabi_cdcmple"]] = "__aeabi_cdcmple"
    with tempfile.TemporaryDirectory(prefix="furutalab-pil-") as tmp:
        log = Path(tmp) / "qemu.log"
        cmd = [
            "qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
            "-semihosting-config", "enable=on,target=native", "-kernel", str(e),
            "-d", "in_asm,exec,nochain", "-D", str(log),
        ]  # fmt: skip
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        total, ops = _count(log, syms["pil_mark"], watch)
        return PilRun(r.returncode, r.stdout + r.stderr, total, steps, ops)


def linked_size(src_dir: str | Path, *, prefix: str = "furuta_ctrl", opt: str = "-O2") -> dict[str, int]:
    """Flash and RAM the controller adds to a Cortex-M4F firmware.

    A program that calls ``<prefix>_init`` and ``<prefix>_step``, linked with newlib-nano and ``--gc-sections``,
    minus the same program without the controller.

    Parameters
    ----------
    src_dir : path
        Directory of the export (the two programs are built there).
    prefix : str
        The export's prefix.
    opt : str
        Optimisation flag.

    Returns
    -------
    dict
        Bytes of ``text`` (code and constants), ``data`` and ``bss`` (the state), from ``arm-none-eabi-size``.
    """
    d = Path(src_dir)
    main = d / "size_main.c"
    empty = d / "size_empty.c"
    main.write_text(
        f'#include "{prefix}.h"\nstatic {prefix}_state s;\nvolatile {prefix}_real y[{prefix.upper()}_NY], '
        f"u[{prefix.upper()}_NU];\nint main(void)\n{{\n    {prefix}_init(&s);\n"
        f"    return {prefix}_step(&s, 0, ({prefix}_real *)y, ({prefix}_real *)u);\n}}\n"
    )
    empty.write_text("volatile float y[1];\nint main(void)\n{\n    return (int)y[0];\n}\n")
    out: dict[str, dict[str, int]] = {}
    for tag, srcs in (("with", [main, d / f"{prefix}.c"]), ("without", [empty])):
        elf = d / f"size_{tag}.elf"
        _cc([
            "arm-none-eabi-gcc", *M4_FLAGS, "-std=gnu11", opt, "-ffp-contract=off", f"-I{d}", "--specs=nano.specs",
            "--specs=nosys.specs", "-ffunction-sections", "-fdata-sections", "-Wl,--gc-sections",
            *map(str, srcs), "-lm", "-o", str(elf),
        ])  # fmt: skip
        r = subprocess.run(["arm-none-eabi-size", str(elf)], capture_output=True, text=True, check=True)
        text, data, bss = (int(v) for v in r.stdout.splitlines()[1].split()[:3])
        out[tag] = {"text": text, "data": data, "bss": bss}
    return {k: out["with"][k] - out["without"][k] for k in ("text", "data", "bss")}


def export_test_vectors(
    controller: Any,
    plant: Any,
    out_dir: str | Path,
    n: int,
    *,
    precision: str = "float64",
    prefix: str = "furuta_ctrl",
    x0: ArrayLike = (0.0, 0.1, 0.0, 0.0),
) -> Path:
    """Write ``<prefix>_test.c`` for the export in ``out_dir``: ``n`` closed-loop samples on ``plant``.

    In float64 the expected commands are the Python step's (the export must match them bit for bit); in float32
    they are those of a host build of the float32 export (``cc``), which the target must match bit for bit.

    Parameters
    ----------
    controller : BuiltinController
        The exported controller.
    plant : PendulumParams or Rig
        The plant of the closed loop that produces the measurements.
    out_dir : path
        Directory of the export.
    n : int
        Number of samples, 1 to 100000.
    precision : {"float64", "float32"}
        The export's precision.
    prefix : str
        The export's prefix.
    x0 : sequence of 4 floats
        Initial state [rad, rad/s].

    Returns
    -------
    Path
        The file written.
    """
    from furutalab.codegen.c import CompiledController, compile_shared

    if not isinstance(n, int | np.integer) or isinstance(n, bool) or not 1 <= n <= 100_000:
        raise ParameterError(f"the number of test vectors must be an integer in [1, 100000], got {n!r}")
    y, u, status = reference_vectors(controller, plant, int(n), x0)
    source = "the Python step (BuiltinController.step)"
    if precision == "float32":
        with tempfile.TemporaryDirectory(prefix="furutalab-vec-") as tmp:
            for f in (f"{prefix}.h", f"{prefix}.c"):
                shutil.copy(Path(out_dir) / f, Path(tmp) / f)
            c = CompiledController(compile_shared(tmp, prefix=prefix), controller, precision, prefix)
            rows = []
            for k, yk in enumerate(y):
                rows.append((np.atleast_1d(c.step(k * controller.dt, yk)), c.status))
        u = np.array([r[0] for r in rows])
        status = np.array([r[1] for r in rows])
        source = "a host build of this float32 export"
    return write_test_vectors(out_dir, controller, y, u, status, precision=precision, prefix=prefix, source=source)


def check_on_target(src_dir: str | Path, steps: int, *, prefix: str = "furuta_ctrl", timeout: float = 600.0) -> PilRun:
    """Build the export and its test vectors for the Cortex-M4F, run it under QEMU, read the self-test's verdict.

    :func:`build_m4` then :func:`run_m4`; the self-test's line (mismatches and the largest difference) is parsed
    into the result.

    Parameters
    ----------
    src_dir : path
        Directory of the export and its ``<prefix>_test.c`` (:func:`export_test_vectors`).
    steps : int
        The number of test vectors.
    prefix : str
        The export's prefix.
    timeout : float
        Seconds before QEMU is stopped.

    Returns
    -------
    PilRun
        With ``mismatches`` and ``max_error`` set.

    Raises
    ------
    ParameterError
        A tool of :data:`M4_TOOLS` is missing, the build failed, or the target printed no verdict.
    """
    missing = missing_tools()
    if missing:
        raise ParameterError(
            f"the processor-in-the-loop run needs {', '.join(missing)} (Debian: gcc-arm-none-eabi, "
            "libnewlib-arm-none-eabi, qemu-system-arm)"
        )
    run = run_m4(build_m4(src_dir, prefix=prefix), steps, timeout=timeout)
    m = re.search(r"selftest: (\d+) mismatches in (\d+) steps, largest difference (\S+) N m", run.output)
    if not m:
        raise ParameterError(f"the target printed no self-test verdict: {run.output.strip()[:500]!r}")
    return PilRun(run.returncode, run.output, run.instructions, run.steps, run.ops, int(m[1]), float(m[3]))
