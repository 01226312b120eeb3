"""The batch engine (issue 13): SoA lanes against single runs, the polynomial sin/cos, threads."""

import numba
import numpy as np
import pytest

from furutalab import CONTROLLER_NAMES, PendulumParams, Scenario, build, simulate, simulate_batch
from furutalab.numerics.trig import log_normal, sincos
from furutalab.sim.soa import LANES


@numba.njit
def _sincos_all(x, s, c):  # pragma: no cover - compiled
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])


@pytest.mark.parametrize("span", [np.pi, 50.0, 1e3], ids=["pi", "50", "1e3"])
def test_sincos_is_within_two_ulp_of_numpy(span):
    """Over the engine's range (unwrapped angles, tens of turns) and beyond."""
    x = np.random.default_rng(3).uniform(-span, span, 400_000)
    x = np.concatenate([x, np.arange(-40, 41) * np.pi / 2, np.arange(-40, 41) * np.pi / 2 + 1e-9])
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_all(x, s, c)
    ulp_s = np.abs(s - np.sin(x)) / np.spacing(np.abs(np.sin(x)))
    ulp_c = np.abs(c - np.cos(x)) / np.spacing(np.abs(np.cos(x)))
    big = np.abs(np.sin(x)) > 1e-6  # near a zero of sin the ulp of the result is that of a denormal-small number
    assert ulp_s[big].max() <= 2 and ulp_c[np.abs(np.cos(x)) > 1e-6].max() <= 2
    assert np.abs(s - np.sin(x)).max() < 1e-15 and np.abs(c - np.cos(x)).max() < 1e-15


@pytest.mark.parametrize("name", [n for n in CONTROLLER_NAMES if n != "lq_naive"])  # lq_naive: a rig only
def test_a_batch_run_equals_the_single_run(name):
    """Random plants (+-20 % on every parameter) and every built-in controller: 10 s, to 1e-9 rad."""
    p = PendulumParams.preset("paper")
    ctrl = build(name, p)
    sc = Scenario(x0=(0.0, 0.2, 0.0, 0.0), t_final=10.0)
    plants = [p.perturb(seed, 0.2) for seed in range(LANES + 3)]  # a full block and a short one
    b = simulate_batch(plants, ctrl, sc, record_every=50)
    for i in (0, LANES - 1, LANES + 2):
        r = simulate(plants[i], ctrl, sc)
        assert r.status == b.status[i]
        np.testing.assert_allclose(b.x[i], r.x[::50], rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.u[i], r.u[::50], rtol=0, atol=1e-9)


def _assert_thread_count_invariant(plants, ctrl, sc):
    """The batch with 1 thread and with all of them: bit for bit the same; returns the batches."""
    before = numba.get_num_threads()
    try:
        out = []
        for n in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(n)
            out.append(simulate_batch(plants, ctrl, sc, record_every=10))
    finally:
        numba.set_num_threads(before)
    for b in out[1:]:
        assert np.array_equal(b.x, out[0].x) and np.array_equal(b.u, out[0].u) and b.status == out[0].status
    return out


def test_results_do_not_depend_on_the_number_of_threads():
    p = PendulumParams.preset("paper")
    ctrl = build("ofsmc_do", p)
    plants = [p.perturb(seed, 0.2) for seed in range(37)]
    sc = Scenario(t_final=3.0)
    _assert_thread_count_invariant(plants, ctrl, sc)


def _quiet(rig):
    """The rig without sensor noise, so that every run of a batch sees the same noise as a single run."""
    from furutalab.plant.rig import Rig

    return Rig(rig.params, rig.hardware.replace(noise_std=0.0), rig.payload)


@pytest.mark.parametrize(
    ("preset", "substeps", "loop"),
    [("paper-rig", 5, "karnopp"), ("qube-servo-3", 8, None), ("qube-servo-3-identified", 8, None)],
)
def test_a_rig_batch_run_equals_the_single_run(preset, substeps, loop):
    """Random plants on both rig loops (SoA for Karnopp friction, run after run for the others): 10 s, 1e-9 rad."""
    from furutalab.plant.model import P_FRIC_KIND
    from furutalab.plant.rig import Rig, rig_vector
    from furutalab.plant.rig_effects import R_EXTRA
    from furutalab.sim.engine import plant_array
    from furutalab.sim.soa_rig import soa_friction

    base = _quiet(Rig.preset(preset))
    rv = rig_vector(base.hardware, 0, None, base.params)
    law = soa_friction(int(plant_array(base.params, base.hardware.friction)[P_FRIC_KIND]), rv[R_EXTRA] > 0.5, False)
    assert {None: None, 2: "karnopp"}[law] == loop  # the case is the loop it says
    rigs = [Rig(base.params.perturb(seed, 0.1), base.hardware) for seed in range(LANES + 3)]
    ctrl = build("ofsmc_do", base.params, rig=base.hardware)
    sc = Scenario(x0=(0.0, 0.15, 0.0, 0.0), t_final=10.0, substeps=substeps)
    b = simulate_batch(rigs, ctrl, sc, record_every=50)
    for i in (0, LANES - 1, LANES + 2):
        r = simulate(rigs[i], ctrl, sc)
        assert r.status == b.status[i]
        np.testing.assert_allclose(b.x[i], r.x[::50], rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.u[i], r.u[::50], rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.signals["tau_motor"][i], r.signals["tau_motor"][::50], rtol=0, atol=1e-9)


def test_rig_batch_results_do_not_depend_on_the_number_of_threads():
    """The SoA rig loop with sensor noise (each run its own stream) and a short last block."""
    from furutalab.plant.rig import Rig

    rig = Rig.preset("paper-rig")
    ctrl = build("ofsmc_do", rig.params, rig=rig.hardware)
    sc = Scenario(t_final=2.0, substeps=5)
    rigs = [Rig(rig.params.perturb(seed, 0.1), rig.hardware) for seed in range(2 * LANES + 5)]
    out = _assert_thread_count_invariant(rigs, ctrl, sc)
    assert not np.array_equal(out[0].y[0], out[0].y[1])  # the noise streams differ between runs


@pytest.mark.parametrize("kind", ["nominal", "rig"])
def test_lanes_too_fast_for_the_stage_shift_take_the_single_runs_step(kind):
    """A pendulum thrown so fast that the stage increments are beyond the shift's range (SHIFT_MAX; a coarse
    sub-step for the plant, 600 rad/s on the rig, whose actuator needs short ones): the lane loop's fallback to
    the single run's step is what these runs take."""
    from furutalab import Rig
    from furutalab.sim.engine import SHIFT_MAX

    if kind == "rig":
        rig = _quiet(Rig.preset("paper-rig"))  # the SoA rig loop (Karnopp friction)
        sc = Scenario(x0=(0.0, 0.5, 0.0, 600.0), t_final=1.0, substeps=5, fall_angle=None)
        plants = [Rig(rig.params.perturb(seed, 0.2), rig.hardware) for seed in range(LANES + 1)]
        ctrl = build("lq", rig.params, rig=rig.hardware)
    else:
        p = PendulumParams.preset("paper")
        sc = Scenario(x0=(0.0, 0.5, 0.0, 15.0), t_final=3.0, dt=0.02, substeps=1, torque_limit=0.02, fall_angle=None)
        plants, ctrl = [p.perturb(seed, 0.2) for seed in range(LANES + 1)], build("lq", p, dt=sc.dt)
    b = simulate_batch(plants, ctrl, sc, record_every=1)
    assert np.abs(b.x[:, :, 3]).max() * sc.dt / sc.substeps > 1.5 * SHIFT_MAX  # the last stage's increment
    for i in (0, LANES):
        r = simulate(plants[i], ctrl, sc)
        np.testing.assert_allclose(b.x[i], r.x, rtol=0, atol=1e-9)


def test_the_lane_work_array_rows_do_not_overlap():
    """Every named row of an SoA block's work array is its own, before the 8 parameter rows."""
    from furutalab.sim import soa

    rows = {n: getattr(soa, n) for n in dir(soa) if n.startswith("W_") and n != "W_PAR"}
    assert len(set(rows.values())) == len(rows) and max(rows.values()) < soa.W_PAR, rows
    assert soa.N_W == soa.W_PAR + 8


@numba.njit(cache=False)
def _log_all(x, out):  # pragma: no cover - compiled
    for i in range(x.size):
        out[i] = log_normal(x[i])


def test_log_normal_is_within_one_ulp_of_numpy():
    """The noise's logarithm on what Box-Muller feeds it (uniform samples (m + 1/2) 2^-53 in (0, 1), from the
    smallest up), on log-uniform numbers over 1e-300 .. 1e300, and around the mantissa split at sqrt(2)."""
    rng = np.random.default_rng(11)
    m = np.concatenate([np.arange(0, 10**5), rng.integers(0, 2**53, 10**6, dtype=np.int64)])
    x = np.concatenate([(m.astype(float) + 0.5) * 2.0**-53, 10.0 ** rng.uniform(-300, 300, 10**6),
                        np.sqrt(2.0) * 2.0 ** rng.integers(-60, 60, 1000) * (1 + rng.uniform(-1e-12, 1e-12, 1000)),
                        [1.0, 2.0, 0.5, np.nextafter(1.0, 0.0), np.nextafter(1.0, 2.0)]])  # fmt: skip
    out = np.empty_like(x)
    _log_all(x, out)
    ref = np.log(x)
    ulp = np.abs(out - ref) / np.spacing(np.abs(ref))
    assert np.all(ulp[ref != 0] <= 1.0) and np.all(out[ref == 0] == 0.0), ulp.max()
