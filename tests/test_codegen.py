"""C export: the generated step equals the Python step in the closed loop, compiles cleanly, and refuses bad
input."""

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import furutalab as fl
from furutalab import ParameterError, Scenario, simulate
from furutalab.cli import main
from furutalab.codegen import CompiledController, compile_shared, cost, export_c, pil
from furutalab.control import ofsmc as of
from furutalab.control.controllers import FAULT_MEASUREMENT, FAULT_STATE, STATUS_OK, build_ofsmc
from furutalab.control.swingup import build_swingup
from ofsmc_systems import system_with_zeros

CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc/gcc) on this machine")
PAPER = fl.PendulumParams.preset("paper")
RIG = fl.Rig.preset("paper-rig")


def _case(name, on_rig):
    if name == "swingup":
        # the design rule, not the rig's shipped tuned design (build_swingup's default on a preset): the figures
        # below were measured with it
        ctrl = build_swingup("ofsmc_do", RIG.params if on_rig else PAPER, rig=RIG.hardware if on_rig else None,
                             shipped=False)  # fmt: skip
        sc = Scenario(x0=(0.0, np.pi - 0.05, 0.0, 0.0), t_final=10.0, fall_angle=None)
    else:
        ctrl = fl.build(name, RIG.params, rig=RIG.hardware) if on_rig else fl.build(name, PAPER)
        sc = Scenario(x0=(0.0, 0.3 if not on_rig else 0.1, 0.0, 0.0), t_final=10.0)
    if on_rig:
        sc = sc.replace(substeps=5)
    return (RIG if on_rig else PAPER), ctrl, sc


def _compiled(ctrl, tmp_path, precision):
    export_c(ctrl, tmp_path, precision=precision)
    return CompiledController(compile_shared(tmp_path), ctrl, precision)


class LockStep:
    """Runs the C step in the loop and the Python step beside it on the same measurement."""

    def __init__(self, c, ref):
        self.c, self.ref, self.dt, self.sensor = c, ref, ref.dt, ref.sensor

    def reset(self):
        self.c.reset()
        self.ref.reset()
        self.err = 0.0

    def step(self, t, y):
        a, b = self.c.step(t, y), self.ref.step(t, y)
        self.err = max(self.err, abs(a - b))
        return a


@needs_cc
@pytest.mark.parametrize("on_rig", [False, True], ids=["nominal", "rig"])
@pytest.mark.parametrize("name", ["lq", "ofsmc", "ofsmc_do", "swingup"])
def test_float64_step_equals_the_python_step_in_the_loop(name, on_rig, tmp_path):
    plant, ctrl, sc = _case(name, on_rig)
    lock = LockStep(_compiled(ctrl, tmp_path, "float64"), ctrl)
    r = simulate(plant, lock, sc)
    assert lock.err == 0.0  # the swing-up's sine, cosine and tanh too: the C computes numerics.trig's bits
    assert r.status == "ok" and abs(r.x[-1, 1] - np.round(r.x[-1, 1] / (2 * np.pi)) * 2 * np.pi) < 0.05


class Synced:
    """The float32 C step in the loop; before every sample the float64 Python step is given the C's state, so
    the two differ by one step's float32 arithmetic (docs/codegen.md: a free-running reference would drift on
    the OFSMC's integrator, which has no restoring force of its own)."""

    def __init__(self, c, ref):
        self.c, self.ref, self.dt, self.sensor = c, ref, ref.dt, ref.sensor
        blocks = enumerate(zip(ref.codes, ref.blocks, strict=True))
        self.dob = [(int(ref.soff[i]), b.state0.size) for i, (code, b) in blocks if code == 4]

    def reset(self):
        self.c.reset()
        self.ref.reset()
        self.err = 0.0

    def step(self, t, y):
        a = self.c.arrays()
        self.ref.state[:] = a["st"][: self.ref.state.size]
        if "dst" in a:  # the observers' states are double in the C, concatenated
            d0 = 0
            for s0, n in self.dob:
                self.ref.state[s0 : s0 + n] = a["dst"][d0 : d0 + n]
                d0 += n
        self.ref._reg[:] = a["reg"]
        u = self.c.step(t, y)
        self.err = max(self.err, abs(u - self.ref.step(t, y)))
        return u


@needs_cc
@pytest.mark.parametrize("on_rig", [False, True], ids=["nominal", "rig"])
@pytest.mark.parametrize("name", ["lq", "ofsmc", "ofsmc_do", "swingup"])
def test_float32_step_balances_within_a_millinewton_metre(name, on_rig, tmp_path):
    """The float32 C in the closed loop balances (and swings up); each of its steps is within 2e-4 N m of the
    float64 Python step from the same state (docs/codegen.md: measured 4e-7 LQ, 3.5e-5 OFSMC/DO, 1e-4 swing-up)."""
    plant, ctrl, sc = _case(name, on_rig)
    sync = Synced(_compiled(ctrl, tmp_path, "float32"), ctrl)
    r = simulate(plant, sync, sc)
    assert sync.err <= 2e-4
    assert r.status == "ok" and abs(r.x[-1, 1] - np.round(r.x[-1, 1] / (2 * np.pi)) * 2 * np.pi) < 0.05


@needs_cc
def test_general_multi_input_design_exports_bit_for_bit(tmp_path):
    rng = np.random.default_rng(42)
    A, B, C = system_with_zeros(rng, 6, 2, 3, np.zeros(0, dtype=complex))
    d = of.design(
        A, B, C, sliding_poles=[-1, -1.5, -2, -2.5], compensator_poles=[-8, -9, -10], Phi=-10.0, rho=0.5, delta=1e-2
    )
    ctrl = build_ofsmc(d, torque_limit=1e6, extension=False)
    c = _compiled(ctrl, tmp_path, "float64")
    ctrl.reset()
    for k in range(2000):
        y = rng.standard_normal(3)
        np.testing.assert_array_equal(c.step(k * 1e-3, y), ctrl.step(k * 1e-3, y))


@needs_cc
@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_generated_code_is_strict_c99_with_only_math_h(precision, tmp_path):
    _, ctrl, _ = _case("swingup", True)
    res = export_c(ctrl, tmp_path, precision=precision)
    src = res.source.read_text()
    assert [ln for ln in src.splitlines() if ln.startswith("#include")] == [
        "#include <float.h>",
        "#include <math.h>",
        "#include <stdint.h>",
        '#include "furuta_ctrl.h"',
        "#include <avr/pgmspace.h>",  # under #if defined(__AVR__)
    ]
    assert "malloc" not in src and "free(" not in src  # no dynamic memory
    mutable = [ln for ln in src.splitlines() if ln.startswith("static") and "(" not in ln and "const" not in ln]
    assert not mutable, mutable  # no mutable state outside the state struct
    r = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-c", str(res.source),
                        "-o", str(tmp_path / "x.o")], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stderr
    head = res.header.read_text()
    assert "furutalab" in head and "rho0: 5" in head and "sample time 0.001 s" in head and "DOB Q filter" in head


ARM = shutil.which("arm-none-eabi-gcc")


@pytest.mark.skipif(ARM is None, reason="arm-none-eabi-gcc is not installed (Debian package gcc-arm-none-eabi)")
def test_compiles_for_a_cortex_m4(tmp_path):
    _, ctrl, _ = _case("swingup", True)
    res = export_c(ctrl, tmp_path, precision="float32")
    flags = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-Os"]
    r = subprocess.run([ARM, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", *flags, "-c", str(res.source),
                        "-o", str(tmp_path / "m4.o")], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stderr


@needs_cc
def test_swing_up_trig_is_bit_exact_over_wide_measurements(tmp_path):
    """Random encoder angles far outside the swing-up's usual range (phi up to +-2000 rad, and the sensor
    filter's rates from their jumps far beyond any real rate): the C step and the Python step agree bit for bit
    (sincos_ and tanh_ over that range)."""
    ctrl = build_swingup("ofsmc_do", PAPER)
    c = _compiled(ctrl, tmp_path, "float64")
    rng = np.random.default_rng(3)
    for k in range(3000):
        scale = 10.0 ** rng.integers(-3, 4)
        y = rng.uniform(-1, 1, ctrl.n_measurements) * np.array([1.0, 2.0]) * scale
        a, b = c.step(k * 1e-3, y), ctrl.step(k * 1e-3, y)
        assert a == b or (np.isnan(a) and np.isnan(b)), (k, y, a, b)
        if c.status or ctrl.status:
            c.reset()
            ctrl.reset()


def test_trig_kernels_against_numpy():
    from furutalab.numerics.trig import sincos_inline, tanh_inline

    for x in np.concatenate([np.linspace(-1000, 1000, 2001), [0.0, 1e-300, 19.99, 20.0, 25.0, -25.0]]):
        s, co = sincos_inline(x)
        assert abs(s - np.sin(x)) <= 2 * np.spacing(1.0) * max(abs(np.sin(x)), 1e-300) + 1e-300
        assert abs(co - np.cos(x)) <= 2 * np.spacing(1.0) * max(abs(np.cos(x)), 1e-300) + 1e-300
        assert abs(tanh_inline(x / 50) - np.tanh(x / 50)) <= 2.3e-16
    assert np.isnan(tanh_inline(np.nan)) and tanh_inline(np.inf) == 1.0 and tanh_inline(-np.inf) == -1.0


CXX = shutil.which("c++") or shutil.which("g++") or shutil.which("clang++")
needs_cxx = pytest.mark.skipif(CXX is None, reason="no C++ compiler (g++, clang++): the flops are counted in C++")


@needs_cxx
def test_flops_counted_from_the_program_equal_the_hand_count_of_lq(tmp_path):
    """LQ on the paper's plant (full state, no sensor filter): state_fb (1 + ny mul, 2 ny + 1 add with the sum
    into u, 1 compare for the re-seed) and the torque limit (2 compares); nothing else is floating point."""
    from furutalab.codegen.flops import count_flops

    ctrl = fl.build("lq", PAPER)
    ny = ctrl.n_measurements
    export_c(ctrl, tmp_path)
    f = count_flops(tmp_path, ctrl, np.full((5, ny), 0.01))
    want = {"add": 2 * ny + 1, "mul": ny + 1, "div": 0, "sqrt": 0, "compare": 3, "trig": 0, "floor/abs": 0}
    assert {k: f["mean"][k] for k in want} == want and f["max"]["mul"] == ny + 1


def test_cost_report_counts_what_the_step_does():
    c = cost(fl.build("ofsmc_do", PAPER))
    assert c["transcendental_calls"] == {"sin": 0, "cos": 0, "tanh": 0, "sqrt": 2, "floor": 0}
    ctrl = fl.build("ofsmc_do", PAPER)
    assert c["constant_bytes"] == 8 * (ctrl.par.size + ctrl.state0.size)
    s = cost(build_swingup("ofsmc_do", PAPER), "float32")
    assert s["transcendental_calls"]["sin"] == 1 and s["constant_bytes"] % 4 == 0
    assert s["flops"] > c["flops"]


def test_float32_export_keeps_only_the_observer_in_double(tmp_path):
    """The float32 observer's double tables are its own 27 coefficients and 11 states, not a copy of the whole
    table: constants 4 (npar + nst) + 8 (27 + 11) bytes, and the C's double table has 27 entries."""
    from furutalab.codegen.c import dob_sizes

    ctrl = fl.build("ofsmc_do", RIG.params, rig=RIG.hardware)
    nd = dob_sizes(ctrl)
    assert nd == (27, 11) and ctrl.par.size > 100
    c32 = cost(ctrl, "float32")
    assert c32["constant_bytes"] == 4 * (ctrl.par.size + ctrl.state0.size) + 8 * sum(nd)
    src = export_c(ctrl, tmp_path, precision="float32").source.read_text()
    assert "static const double PARD[27]" in src and "static const double ST0D[11]" in src
    assert dob_sizes(fl.build("lq", PAPER)) == (0, 0)


def test_bad_export_requests(tmp_path):
    ctrl = fl.build("lq", PAPER)
    with pytest.raises(ParameterError, match="designed for dt"):
        export_c(ctrl, tmp_path, dt=2e-3)
    with pytest.raises(ParameterError, match="precision"):
        export_c(ctrl, tmp_path, precision="float16")
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ParameterError, match="not a directory"):
        export_c(ctrl, f)
    with pytest.raises(ParameterError, match="only built-in controllers"):
        export_c(object(), tmp_path)


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["export", "--controller", "pid", "--out", "x"], "invalid choice"),
        (["export", "--controller", "lq", "--dt", "0", "--out", "x"], "--dt"),
        (["export", "--controller", "lq", "--out", "/proc/nope"], "cannot be written"),
        (["export", "--controller", "lq", "--out", "x", "--pil"], "--pil needs --vectors"),
    ],
)
def test_export_cli_refuses(argv, msg, capsys):
    assert main(argv) in (1, 2)
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1


def test_export_cli_writes_both_files_and_replaces_them(tmp_path, capsys):
    out = tmp_path / "gen"
    assert main(["export", "--controller", "ofsmc_do", "--rig", "paper-rig", "--swingup", "--out", str(out)]) == 0
    first = (out / "furuta_ctrl.c").read_text()
    printed = capsys.readouterr().out
    if CXX:  # counted from the generated program, by kind
        m = re.search(
            r"flops per step \(float64, counted from furuta_ctrl.c over 300 closed-loop samples\): (.*)", printed
        )
        assert m, printed
        kinds = dict(kv.rsplit(" ", 1) for kv in m[1].split(", "))
        # sqrt: OFSMC's two norms, and the braking curve's two roots, taken by the barrier and again by the catch
        assert float(kinds["mul"]) > 100 and float(kinds["trig"]) == 2 and float(kinds["sqrt"]) == 6, printed
    assert main(["export", "--controller", "lq", "--precision", "float32", "--out", str(out)]) == 0
    assert (out / "furuta_ctrl.c").read_text() != first and "float" in (out / "furuta_ctrl.h").read_text()
    assert sorted(p.name for p in out.iterdir()) == ["furuta_ctrl.c", "furuta_ctrl.h"]  # no temporary files left


def _vectors(name, n=300):
    plant, ctrl, sc = _case(name, True)
    y, u, status = pil.reference_vectors(ctrl, plant, n, sc.x0, substeps=5)
    return ctrl, y


@needs_cc
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e300], ids=["nan", "+inf", "-inf", "huge"])
@pytest.mark.parametrize("name", ["lq", "ofsmc", "ofsmc_do", "swingup"])
def test_fault_latch_is_the_same_in_python_and_c(name, bad, tmp_path):
    ctrl, y = _vectors(name)
    c = _compiled(ctrl, tmp_path, "float64")
    y = y.copy()
    y[120, 1] = bad  # one bad sample of the pendulum angle, then good measurements again
    for run in range(2):  # the second run after reset: the latch is cleared and the step is exact again
        ctrl.reset()
        c.reset()
        yy = y if run == 0 else y[:110]
        for k, yk in enumerate(yy):
            a, b = c.step(k * 1e-3, yk), ctrl.step(k * 1e-3, yk)
            assert np.array_equal(a, b) and c.status == ctrl.status, (k, a, b, c.status, ctrl.status)
            if k >= 120 and bad != 1e300:
                assert ctrl.status == FAULT_MEASUREMENT and a == 0.0
            if ctrl.status != STATUS_OK:
                assert a == 0.0
        assert ctrl.status == (STATUS_OK if run else ctrl.status)
    if bad == 1e300:  # a finite but absurd angle overflows the compensator: a state fault (never a NaN command)
        assert ctrl.step(0.0, y[0]) == 0.0 or ctrl.status == STATUS_OK
        ctrl.reset()
        seen = set()
        for k, yk in enumerate(y):
            u = ctrl.step(k * 1e-3, yk)
            seen.add(ctrl.status)
            assert np.isfinite(u)
        assert seen <= {STATUS_OK, FAULT_STATE}


@needs_cc
def test_float32_fault_latch_on_nan_and_inf(tmp_path):
    ctrl, y = _vectors("swingup", 200)
    c = _compiled(ctrl, tmp_path, "float32")
    for bad in (np.nan, np.inf, -np.inf, 1e39):  # 1e39 rounds to +Inf in float32
        c.reset()
        for k, yk in enumerate(y):
            u = c.step(k * 1e-3, [bad, yk[1]] if k == 50 else yk)
            assert c.status == (FAULT_MEASUREMENT if k >= 50 else STATUS_OK)
            assert u == 0.0 if k >= 50 else np.isfinite(u)
        c.reset()
        c.step(0.0, y[0])
        assert c.status == STATUS_OK


CLANG = shutil.which("clang")
GCC = shutil.which("gcc")


def _x86_64_v3():
    try:
        with open("/proc/cpuinfo") as f:
            flags = f.read().split()
    except OSError:
        return False
    return "avx2" in flags and "fma" in flags


@pytest.mark.parametrize("compiler", ["gcc", "clang"])
@pytest.mark.parametrize("name", ["ofsmc_do", "swingup"])
def test_bit_exact_under_gnu11_and_x86_64_v3(compiler, name, tmp_path):
    cc = shutil.which(compiler)
    if cc is None:
        pytest.skip(f"{compiler} is not installed")
    if not _x86_64_v3():
        pytest.skip("this CPU lacks AVX2/FMA: a -march=x86-64-v3 build cannot run here")
    ctrl, y = _vectors(name, 1000)
    export_c(ctrl, tmp_path)
    lib = compile_shared(tmp_path, cc=cc, flags=("-std=gnu11", "-O2", "-march=x86-64-v3"))
    c = CompiledController(lib, ctrl)
    ctrl.reset()
    for k, yk in enumerate(y):
        assert c.step(k * 1e-3, yk) == ctrl.step(k * 1e-3, yk), k


ARM_FMA = [
    ("float32", ["-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16"]),
    ("float64", ["-mcpu=cortex-m7", "-mfpu=fpv5-d16"]),
]


@pytest.mark.skipif(ARM is None, reason="arm-none-eabi-gcc is not installed (Debian package gcc-arm-none-eabi)")
@pytest.mark.parametrize("precision, cpu", ARM_FMA, ids=["m4-float32", "m7-float64"])
def test_no_fused_multiply_add_in_the_arm_build_under_gnu11(precision, cpu, tmp_path):
    _, ctrl, _ = _case("swingup", True)
    res = export_c(ctrl, tmp_path, precision=precision)
    plain = tmp_path / "no_pragma.c"  # the control: the same code without the pragmas does contract
    plain.write_text("\n".join(ln for ln in res.source.read_text().splitlines() if not ln.startswith("#pragma")))
    counts = []
    for src in (res.source, plain):
        obj = tmp_path / (src.stem + ".o")
        r = subprocess.run([ARM, "-std=gnu11", "-O2", "-mthumb", "-mfloat-abi=hard", *cpu, f"-I{tmp_path}", "-c",
                            str(src), "-o", str(obj)], capture_output=True, text=True)  # fmt: skip
        assert r.returncode == 0, r.stderr
        dis = subprocess.run([ARM.replace("gcc", "objdump"), "-d", str(obj)], capture_output=True, text=True).stdout
        counts.append(sum("vfma" in ln or "vfms" in ln or "vfnm" in ln for ln in dis.splitlines()))
    assert counts[0] == 0 and counts[1] > 0, counts


@pytest.mark.skipif(CLANG is None, reason="clang is not installed")
def test_clang_pedantic_werror_on_every_controller(tmp_path):
    from furutalab.control.controllers import CONTROLLER_NAMES, build

    failures, n = [], 0
    for on_rig in (False, True):
        plant = RIG.params if on_rig else PAPER
        hw = RIG.hardware if on_rig else None
        for name, swing in ((nm, sw) for nm in CONTROLLER_NAMES for sw in (False, True)):
            try:
                ctrl = build_swingup(name, plant, rig=hw) if swing else build(name, plant, rig=hw)
            except ParameterError:  # lq_naive exists for a rig only
                continue
            if True:
                for precision in ("float64", "float32"):
                    d = tmp_path / f"{n}"
                    res = export_c(ctrl, d, precision=precision)
                    cmd = [CLANG, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-c"]
                    r = subprocess.run([*cmd, str(res.source), "-o", str(d / "x.o")], capture_output=True, text=True)
                    if r.returncode:
                        failures.append((ctrl.name, precision, r.stderr.splitlines()[0]))
                    n += 1
    assert n >= 2 * (2 * len(CONTROLLER_NAMES) - 1) * 2 - 4 and not failures, failures


@needs_cc
def test_two_prefixed_controllers_link_into_one_program(tmp_path):
    a, b = fl.build("lq", PAPER), build_swingup("ofsmc_do", RIG.params, rig=RIG.hardware)
    export_c(a, tmp_path, prefix="bal")
    export_c(b, tmp_path, precision="float32", prefix="swing")
    main_c = tmp_path / "main.c"
    main_c.write_text(
        '#include <stdio.h>\n#include "bal.h"\n#include "swing.h"\n'
        "int main(void)\n{\n    bal_state s1;\n    swing_state s2;\n    bal_real y1[4] = {0, 0.1, 0, 0}, u1[1];\n"
        "    swing_real y2[2] = {0.0f, 3.0f}, u2[1];\n    bal_init(&s1);\n    swing_init(&s2);\n"
        "    int r1 = bal_step(&s1, 0, y1, u1), r2 = swing_step(&s2, 0, y2, u2);\n"
        '    printf("%d %d %.17g %.9g %s %s\\n", r1, r2, u1[0], (double)u2[0], BAL_CHECKSUM, SWING_CHECKSUM);\n'
        "    return 0;\n}\n"
    )
    exe = tmp_path / "both"
    r = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", str(main_c),
                        str(tmp_path / "bal.c"), str(tmp_path / "swing.c"), "-o", str(exe), "-lm"],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True).stdout.split()
    assert out[:2] == ["0", "0"] and float(out[2]) == a.step(0.0, [0, 0.1, 0, 0]) and out[4] != out[5]


def test_exports_are_reproducible_and_the_header_states_the_conventions(tmp_path):
    ctrl = build_swingup("ofsmc_do", RIG.params, rig=RIG.hardware)
    r1, r2 = export_c(ctrl, tmp_path / "a"), export_c(ctrl, tmp_path / "b")
    assert r1.header.read_bytes() == r2.header.read_bytes() and r1.source.read_bytes() == r2.source.read_bytes()
    head = r1.header.read_text()
    assert "phi = 0 UPRIGHT" in head and "continuous" in head and "FAULT_STATE" in head and "-ffp-contract=off" in head
    assert "furutalab " in head and "checksum" in head
    other = export_c(fl.build("ofsmc_do", RIG.params, rig=RIG.hardware), tmp_path / "c").header.read_text()
    crc = [h.split('CHECKSUM "')[1][:8] for h in (head, other)]
    assert crc[0] != crc[1]
    lines = head.splitlines()
    for a, b in zip(lines, lines[1:], strict=False):  # the parameter lines wrap between numbers, never inside one
        assert len(a) <= 120 and not (re.search(r"[0-9.e-]$", a) and re.match(r" \*\s+[0-9.e-]", b)), (a, b)
    with pytest.raises(ParameterError, match="prefix must be a C identifier"):
        export_c(ctrl, tmp_path, prefix="9lives")


PIL_MISSING = pil.missing_tools()
needs_pil = pytest.mark.skipif(
    bool(PIL_MISSING), reason=f"{', '.join(PIL_MISSING)} not installed (gcc-arm-none-eabi, qemu-system-arm)"
)


@pytest.mark.slow
@needs_cc
@needs_pil
@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("name", ["lq", "ofsmc", "ofsmc_do", "swingup"])
def test_processor_in_the_loop_on_an_emulated_cortex_m4(name, precision, tmp_path):
    plant, ctrl, sc = _case(name, True)
    n = 300
    export_c(ctrl, tmp_path, precision=precision)
    vec = pil.export_test_vectors(ctrl, plant, tmp_path, n, precision=precision, x0=sc.x0)
    assert "selftest" in vec.read_text()
    run = pil.run_m4(pil.build_m4(tmp_path), n)
    ops = ", ".join(f"{k} {v:.1f}" for k, v in run.ops_per_step().items())
    print(f"{name} {precision}: {run.per_step:.0f} instructions per step on the Cortex-M4F ({ops}); {run.output}")
    m = re.search(r"selftest: (\d+) mismatches in (\d+) steps, largest difference (\S+) N m", run.output)
    assert m and int(m[2]) == n, run.output
    bad, err = int(m[1]), float(m[3])
    # exact, the swing-up too: its sine, cosine and tanh are the export's own arithmetic, not newlib's libm
    assert bad == 0 and err == 0.0 and run.returncode == 0, run.output
    assert 50 < run.per_step < 100_000
    kinds = run.ops_per_step()
    if precision == "float32" and name in ("lq", "ofsmc"):  # no double arithmetic left without the observer
        assert "f64 mul" not in kinds and kinds["f32 mul"] > 5
    if precision == "float64":  # the M4F's FPU is single precision: every double operation is a library call
        assert kinds["f64 mul"] > 5 and "f32 mul" not in kinds


AVR = shutil.which("avr-gcc")


@pytest.mark.skipif(AVR is None, reason="avr-gcc is not installed (Debian packages gcc-avr, avr-libc)")
def test_avr_tables_in_flash_and_the_double_guard(tmp_path):
    """On an ATmega328P double is 32-bit: float32 exports without the observer compile with their tables in
    flash; an export that needs double stops at compile time, saying what to export instead."""
    avr = [AVR, "-mmcu=atmega328p", "-std=gnu99", "-Os", "-Wall", "-Wextra", "-Werror", "-c"]
    for name, precision, ok in [("lq", "float32", True), ("ofsmc", "float32", True), ("lq", "float64", False),
                                ("ofsmc_do", "float32", False), ("ofsmc_do", "float64", False)]:  # fmt: skip
        d = tmp_path / f"{name}-{precision}"
        ctrl = fl.build(name, RIG.params, rig=RIG.hardware)
        res = export_c(ctrl, d, precision=precision)
        obj = d / "avr.o"
        r = subprocess.run([*avr, str(res.source), "-o", str(obj)], capture_output=True, text=True)
        if ok:
            assert r.returncode == 0, r.stderr
            size = subprocess.run(["avr-size", "-A", str(obj)], capture_output=True, text=True).stdout
            sections = {ln.split()[0]: int(ln.split()[1]) for ln in size.splitlines() if ln.startswith(".")}
            assert sections.get(".progmem.data", 0) >= 4 * ctrl.par.size  # the coefficient table is in flash
            assert sections.get(".rodata", 0) + sections.get(".data", 0) < 4 * ctrl.par.size
        else:
            want = "--precision float32" if precision == "float64" and name == "lq" else "without the observer"
            assert r.returncode != 0 and "64-bit double" in r.stderr and want in r.stderr, r.stderr


@needs_cc
def test_double_guard_on_a_host_emulation_of_32_bit_double(tmp_path):
    """The guard reads DBL_MANT_DIG: with <float.h> pre-included and DBL_MANT_DIG set to 24 (AVR's), the host
    compiler refuses the float64 export and the observer, and accepts the float32 LQ."""
    emu = tmp_path / "double32.h"
    emu.write_text("#include <float.h>\n#undef DBL_MANT_DIG\n#define DBL_MANT_DIG 24\n")
    for name, precision, ok in [("lq", "float32", True), ("lq", "float64", False), ("ofsmc_do", "float32", False)]:
        d = tmp_path / f"{name}-{precision}"
        res = export_c(fl.build(name, PAPER), d, precision=precision)
        r = subprocess.run([CC, "-std=c99", "-include", str(emu), "-c", str(res.source), "-o", str(d / "x.o")],
                           capture_output=True, text=True)  # fmt: skip
        assert (r.returncode == 0) == ok and (ok or "this target's double is 32-bit" in r.stderr), r.stderr


@needs_cc
@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_cost_state_bytes_is_the_c_sizeof(precision, tmp_path):
    for i, ctrl in enumerate([fl.build("lq", PAPER), fl.build("ofsmc_do", RIG.params, rig=RIG.hardware),
                              build_swingup("ofsmc_do", RIG.params, rig=RIG.hardware)]):  # fmt: skip
        c = _compiled(ctrl, tmp_path / str(i), precision)
        assert cost(ctrl, precision)["state_bytes"] == c.state_size


CMAKE = shutil.which("cmake")
FIRMWARE = Path(__file__).resolve().parents[1] / "firmware" / "exported_controller"


@needs_cc
@pytest.mark.skipif(CMAKE is None, reason="cmake is not installed")
def test_cmake_build_runs_the_selftest_on_the_host(tmp_path, capsys):
    gen, build = tmp_path / "gen", tmp_path / "build"
    argv = ["export", "--controller", "ofsmc_do", "--rig", "paper-rig", "--vectors", "200", "--out", str(gen)]
    assert main(argv) == 0
    assert "furuta_ctrl_test.c" in capsys.readouterr().out
    configure = [CMAKE, "-S", str(FIRMWARE), "-B", str(build), f"-DFURUTA_CTRL_DIR={gen}"]
    for cmd in (configure, [CMAKE, "--build", str(build)], ["ctest", "--test-dir", str(build), "--output-on-failure"]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr
    out = subprocess.run([str(build / "furuta_ctrl_selftest")], capture_output=True, text=True)
    assert out.returncode == 0 and "0 mismatches" in out.stdout


AVR_CORE = Path("/usr/share/arduino/hardware/arduino/avr")
_UNO_NEED = {"avr-g++": shutil.which("avr-g++"), "make": shutil.which("make"), "arduino-core-avr": AVR_CORE.is_dir()}
needs_uno = pytest.mark.skipif(
    not all(_UNO_NEED.values()),
    reason=f"{', '.join(k for k, v in _UNO_NEED.items() if not v)} missing (Debian: gcc-avr avr-libc arduino-core-avr)",
)


def _uno_build(tmp_path, name, *target, vectors=None):
    gen, build = tmp_path / f"gen-{name}", tmp_path / f"uno-{name}"
    argv = ["export", "--controller", name, "--rig", "paper-rig", "--precision", "float32", "--out", str(gen)]
    assert main(argv + (["--vectors", str(vectors)] if vectors else [])) == 0
    r = subprocess.run(["make", "-C", str(FIRMWARE), f"GEN={gen}", f"BUILD={build}", *target],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return build, r.stdout


@needs_uno
def test_sketch_builds_for_an_uno_with_strict_warnings(tmp_path):
    """The sketch with a float32 OFSMC export, built as the IDE builds it for an Uno, the sketch and the export's
    C under -Wall -Wextra -Werror; it fits the ATmega328P (32 KB flash less the boot loader, 2 KB RAM)."""
    build, out = _uno_build(tmp_path, "ofsmc")
    line = next(ln for ln in out.splitlines() if ln.endswith("exported_controller.elf") and ln.split()[0].isdigit())
    text, data, bss = (int(v) for v in line.split()[:3])
    assert text + data < 32256 and data + bss < 2048, out
    assert (build / "exported_controller.hex").stat().st_size > 0


SIMAVR = shutil.which("simavr")


@needs_uno
@pytest.mark.skipif(SIMAVR is None or shutil.which("avr-gcc") is None, reason="simavr or avr-gcc is not installed")
@pytest.mark.parametrize("name", ["lq", "ofsmc"])
def test_selftest_on_a_simulated_uno_is_bit_exact(name, tmp_path):
    """The float32 export's test vectors (from a host build) replayed on an emulated ATmega328P (simavr): avr-libc's
    soft float gives the same bits as the host's IEEE single precision."""
    build, _ = _uno_build(tmp_path, name, "selftest", vectors=100)
    r = subprocess.run([SIMAVR, "-m", "atmega328p", "-f", "16000000", str(build / "selftest.elf")],
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    m = re.search(r"selftest: (\d+) mismatches, largest difference (-?\d+) nN m", r.stdout + r.stderr)
    assert m and int(m[1]) == 0 and int(m[2]) == 0, r.stdout + r.stderr


@pytest.mark.slow
@needs_cxx
@needs_pil
@pytest.mark.parametrize("name", ["ofsmc_do", "swingup"])
def test_flops_counted_on_the_host_agree_with_the_target(name, tmp_path):
    """The host's count of the generated program against the double operations the Cortex-M4F executes (each a
    soft-float call there, counted under QEMU): the compiler only removes operations (common subexpressions,
    x * 2 as x + x), so the target never does more; on the OFSMC/DO, which has none to share, within 3 %."""
    from furutalab.codegen.flops import count_flops

    plant, ctrl, sc = _case(name, True)
    export_c(ctrl, tmp_path)
    y, u, status = pil.reference_vectors(ctrl, plant, 100, sc.x0, substeps=5)
    host = count_flops(tmp_path, ctrl, y)["mean"]
    pil.write_test_vectors(tmp_path, ctrl, y, u, status)
    run = pil.check_on_target(tmp_path, 100)
    target = run.ops_per_step()
    assert run.mismatches == 0
    for h, t in (("add", "f64 add/sub"), ("mul", "f64 mul"), ("div", "f64 div")):
        assert target[t] <= host[h] + 1e-9, (h, host, target)
        if name == "ofsmc_do":
            assert target[t] >= 0.97 * host[h], (h, host, target)


@pytest.mark.slow
@needs_cxx
@needs_pil
def test_export_cli_runs_the_pil_and_prints_its_instructions(tmp_path, capsys):
    argv = ["export", "--controller", "lq", "--rig", "paper-rig", "--vectors", "50", "--pil", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    m = re.search(r"Cortex-M4F \(QEMU mps2-an386\): (\d+) instructions per step; selftest: 0 mismatches in 50", out)
    assert m and 100 < int(m[1]) < 20_000 and "flops per step" in out, out
