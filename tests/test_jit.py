"""The compilation settings: a strict kernel stays strict whichever caller compiles it first."""

import inspect
import os
import subprocess
import sys

import pytest
from numba import njit

from furutalab import _jit
from furutalab.control import blocks


def _strict_pair():
    @njit(**_jit.EXACT)
    def strict(a, b, c):  # pragma: no cover - compiled
        return a * b + c

    @njit(**{**_jit.FAST, "_nrt": False})
    def fast_caller(a, b, c):  # pragma: no cover - compiled
        return strict(a, b, c)

    return strict, fast_caller


def test_a_strict_kernel_first_compiled_from_a_fast_math_caller_has_no_fast_math_flags():
    strict, fast_caller = _strict_pair()
    assert fast_caller(1.5, 2.0, 3.0) == 6.0  # compiles `strict` as a callee first
    (ir,) = strict.inspect_llvm().values()
    arith = [ln for ln in ir.splitlines() if " fmul " in ln or " fadd " in ln]
    assert arith and not any(flag in ln for ln in arith for flag in (" contract ", " fast ", " nsz ", " arcp "))


def test_without_explicit_options_numba_would_inherit_fast_math():
    """The reason for the explicit options: the same pair without them inherits the caller's flags."""

    @njit(error_model="numpy")
    def loose(a, b, c):  # pragma: no cover - compiled
        return a * b + c

    @njit(fastmath=_jit.FASTMATH)
    def fast_caller(a, b, c):  # pragma: no cover - compiled
        return loose(a, b, c)

    fast_caller(1.5, 2.0, 3.0)
    (ir,) = loose.inspect_llvm().values()
    assert " contract " in ir


@pytest.mark.parametrize("name", [n for n, _ in inspect.getmembers(blocks) if n.startswith("_blk_")])
def test_every_controller_block_is_compiled_strict(name):
    opts = getattr(blocks, name).targetoptions
    assert opts["fastmath"] is False and opts["_nrt"] is False, opts


def test_a_first_lq_run_and_batch_compile_no_controller_block(tmp_path):
    """The built-in LQ program has loops of its own (engine.run_one_lq, soa.run_batch_soa_lq): in a fresh
    environment the first LQ simulate() and simulate_batch() compile neither the interpreter nor any block."""
    code = """
import furutalab as fl
p = fl.PendulumParams.preset("paper")
sc = fl.Scenario(x0=(0, 0.2, 0, 0), t_final=0.05)
fl.simulate(p, fl.build("lq", p), sc)
fl.simulate_batch([p.perturb(s, 0.1) for s in range(9)], fl.build("lq", p), sc)
"""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)
    cached = {f.name.split("-")[0] for f in tmp_path.rglob("*.nbi")}
    assert {"engine.run_one_lq", "soa.run_batch_soa_lq"} <= cached, cached
    assert not {c for c in cached if c.startswith("blocks.") or c.endswith("controller_step")}, cached


def test_a_rig_without_payload_compiles_no_payload_model(tmp_path):
    """The rig loops take ``payload`` as None or an array (engine.payload_arg), and numba prunes the payload's
    branch for None before typing: in a fresh environment a rig period without payload compiles neither the
    payload's sub-steps nor its model; one with a payload compiles both."""
    code = """
import sys, numpy as np
import furutalab as fl
from furutalab.plant.rig import WaterTip, rig_vector
from furutalab.sim.engine import advance_rig, payload_arg, plant_array
rig = fl.Rig.preset("paper-rig")
if sys.argv[1] == "payload":
    rig = fl.Rig(rig.params, rig.hardware, payload=WaterTip())
pv, rv = plant_array(rig.params, rig.hardware.friction), rig_vector(rig.hardware, 0, rig.payload, rig.params)
x = np.zeros(7); x[1] = 0.1
ok, _ = advance_rig(x, 0.0, np.zeros((4, 2)), 0, 1e-3, 4, pv, rv, payload_arg(rv))
assert ok and x[1] != 0.1
"""
    models = {"engine._advance_payload", "rig.accel_payload"}
    for case in ("none", "payload"):
        cache = tmp_path / case
        env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
        subprocess.run([sys.executable, "-c", code, case], env=env, check=True, capture_output=True)
        cached = {f.name.split("-")[0] for f in cache.rglob("*.nbi")}
        assert "engine.advance_rig" in cached, cached
        assert (models <= cached) if case == "payload" else not (models & cached), (case, cached)


def test_the_cache_locator_names_the_file_numbas_cannot_cache_warning_reads():
    from furutalab._jit import KernelCacheLocator
    from furutalab.numerics import trig

    loc = KernelCacheLocator.from_function(trig.sincos.py_func, trig.__file__)
    assert loc is not None and loc._py_file == trig.__file__


def test_scalar_kernels_divide_the_same_wherever_llvm_inlines_them():
    """A scalar kernel is inlined by LLVM or called, as LLVM judges; without ``arcp`` its divisions stay
    divisions either way (with it, one inlined into a loop may multiply by a hoisted reciprocal, and a rig batch
    run then left the single run by 1e-5 rad within 10 s)."""
    from furutalab.numerics import trig
    from furutalab.plant import model, rig, rig_effects
    from furutalab.sim import engine

    for f in (trig.sincos, trig.log_normal, engine._acc, model.accel_friction, rig.actuator_rate,
              rig_effects.joint_torques, rig._splitmix):  # fmt: skip
        opts = f.targetoptions
        assert opts.get("inline", "never") == "never" and "arcp" not in opts["fastmath"], (f.py_func.__name__, opts)
