"""OFSMC designer: every check from theory (docs/ofsmc.md)."""

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.signal import cont2discrete

from furutalab import DesignError, DimensionError, Scenario, linearize, lq, simulate
from furutalab import ofsmc as of
from furutalab.control.controllers import build_ofsmc
from ofsmc_systems import random_stable, system_with_zeros

RESIDUAL = 1e-8  # issue 3: spectra within residual 1e-8 (sigma_min(M - lambda I)/||M||, a backward error)


def _residuals(M, expected):
    nrm = max(1.0, np.linalg.norm(M, 2))
    return np.array([np.linalg.svd(M - z * np.eye(M.shape[0]), compute_uv=False)[-1] / nrm for z in expected])


def _matched_both_ways(computed, expected, tol):
    """Multiset match of spectra through characteristic polynomials (robust to ordering/multiplicity)."""
    c1, c2 = np.real(np.poly(computed)), np.real(np.poly(expected))
    return np.max(np.abs(c1 - c2) / np.maximum(np.abs(c2), 1.0)) < tol


def _independent_certificates(d, zeros, lam_s, lam_o):
    """Sliding motion and closed loop rebuilt here from (A, B, C) and the design's F, Fc, H, D, runtime form."""
    A, B, C = d.A, d.B, d.C
    n, m, q = A.shape[0], B.shape[1], d.q
    A_aug = np.block([[A, np.zeros((n, q))], [d.D @ C, d.H]])
    B_aug = np.vstack([B, np.zeros((q, m))])
    S_aug = np.hstack([d.F @ C, d.Fc])
    A_eq = (np.eye(n + q) - B_aug @ np.linalg.solve(S_aug @ B_aug, S_aug)) @ A_aug
    N = sla.null_space(S_aug)
    A_slide = N.T @ A_eq @ N
    exp_slide = np.concatenate([zeros, lam_s, lam_o])
    A_cl = np.block([[A + B @ d.Gy @ C, B @ d.Gw], [d.Bw @ C, d.Aw]])
    exp_cl = np.concatenate([lam_s, zeros, zeros, lam_o, np.linalg.eigvals(d.Phi)])
    return (A_slide, exp_slide), (A_cl, exp_cl)


SHAPES = [(4, 1, 2, 0), (6, 2, 3, 0), (7, 3, 4, 0), (6, 1, 2, 2), (7, 2, 3, 1), (4, 2, 2, 2), (3, 1, 1, 2)]
SHAPE_IDS = ["4-1-2", "6-2-3", "7-3-4", "6-1-2-r2", "7-2-3-r1", "square-4-2-2", "square-3-1-1"]


@pytest.mark.parametrize(("n", "m", "p", "r"), SHAPES, ids=SHAPE_IDS)
def test_random_systems_give_the_requested_spectra(n, m, p, r):
    rng = np.random.default_rng(1000 * n + 100 * m + 10 * p + r)
    for _ in range(100):
        zeros = random_stable(rng, r)
        A, B, C = system_with_zeros(rng, n, m, p, zeros)
        lam_s = random_stable(rng, n - m - r, 1.0, 8.0)
        lam_o = random_stable(rng, n - p - r, 10.0, 20.0).real
        d = of.design(A, B, C, sliding_poles=lam_s, compensator_poles=lam_o, Phi=-10.0, rho=1.0)
        assert d.r == r and d.q == n - p - r
        # canonical form at round-off level
        res = d.canonical.residuals()
        assert max(res.values()) < 1e-10, res
        np.testing.assert_allclose(d.canonical.C, np.hstack([np.zeros((p, n - p)), d.canonical.T]), atol=1e-12)
        # eig(A11o) are the invariant zeros, matching the independent pencil computation
        if r:
            assert _matched_both_ways(d.invariant_zeros, zeros, 1e-8)
            assert _matched_both_ways(of.invariant_zeros(A, B, C), zeros, 1e-8)
        (As, es), (Ac, ec) = _independent_certificates(d, zeros, lam_s, lam_o)
        assert np.max(_residuals(As, es), initial=0) < RESIDUAL
        assert np.max(_residuals(Ac, ec)) < RESIDUAL
        # multiplicities too, through the characteristic polynomial; pitfall 7 of the note: only meaningful
        # while the gains are moderate (a random system can need |gains| ~ 1e6, where eigenvalues of
        # ill-conditioned matrices move by far more than the backward error bounded above)
        for M, e in ((As, es), (Ac, ec)):
            if np.linalg.norm(M, 2) < 1e3:
                assert _matched_both_ways(np.linalg.eigvals(M), e, 1e-6)
        # and the design's own certificates agree
        assert np.max(d.sliding_residuals, initial=0) < RESIDUAL and np.max(d.closed_loop_residuals) < RESIDUAL
        assert d.kimura_davison == (m + p >= n - r + 1)


def test_invariant_zeros_of_known_transfer_function():
    # G(s) = (s + 1)(s + 3) / ((s + 2)(s + 4)(s + 5)(s - 1)) in controllable canonical form
    num = np.poly([-1.0, -3.0])
    den = np.poly([-2.0, -4.0, -5.0, 1.0])
    A = np.vstack([np.hstack([np.zeros((3, 1)), np.eye(3)]), -den[:0:-1]])
    B = np.array([[0.0], [0], [0], [1]])
    C = np.array([num[::-1].tolist() + [0.0]])
    z = of.invariant_zeros(A, B, C)
    np.testing.assert_allclose(np.sort(z.real), [-3.0, -1.0], atol=1e-9)
    # tall (p = 2): the second output shares only the zero at -1 -> the invariant zero is -1 alone
    C2 = np.array([np.poly([-1.0, -7.0])[::-1].tolist() + [0.0]])
    zt = of.invariant_zeros(A, B, np.vstack([C, C2]))
    np.testing.assert_allclose(zt, [-1.0], atol=1e-8)


def test_invariant_zeros_input_checks():
    with pytest.raises(DimensionError, match="p >= m"):
        of.invariant_zeros(np.eye(3), np.ones((3, 2)), np.ones((1, 3)))
    with pytest.raises(DimensionError, match="must have shapes"):
        of.invariant_zeros(np.eye(3), np.ones((2, 1)), np.ones((1, 3)))


# ------------------------------------------------------------------------------------- pendulum
REF_POLES = [-7.3978 + 3.0029j, -7.3978 - 3.0029j, -2.1146 + 1.7367j, -2.1146 - 1.7367j]


@pytest.fixture(scope="module")
def ref_design(paper):
    """The reference design's inputs (docs/ofsmc.md)."""
    return of.design_pendulum(paper, sliding_poles=REF_POLES, compensator_poles=(-20, -24), Phi=-40, rho=5, delta=1e-3)


def test_plain_pendulum_is_refused_with_relative_degree_message(paper):
    lin = linearize(paper)
    with pytest.raises(
        DesignError, match=r"rank\(CB\) = 0 but must equal m = 1.*relative degree > 1.*dynamic extension"
    ):
        of.design(lin.A, lin.B, lin.C, sliding_poles=REF_POLES[:3], compensator_poles=[-20])


def test_pendulum_structure(ref_design):
    d = ref_design
    assert (d.n, d.m, d.p, d.r, d.q) == (5, 1, 3, 0, 2)
    assert not d.kimura_davison  # 1 + 3 >= 5 - 0 + 1 fails (docs/ofsmc.md)


def test_pendulum_matches_design_note_section_10(paper, ref_design):
    d = ref_design
    # basis-independent quantities: F in measured coordinates (F2 = B2^-1 makes Lambda = 1)
    np.testing.assert_allclose(d.Lambda, [[1.0]], atol=1e-12)
    np.testing.assert_allclose(d.F, [[-25.3636, -53.5075, 1.0]], rtol=2e-5)  # the note quotes the poles to 4 decimals
    # the spectra
    assert np.max(d.sliding_residuals) < 1e-12 and np.max(d.closed_loop_residuals) < 1e-12
    lin_cl = np.linalg.eigvals(d.closed_loop_matrix(linearised_unit_vector=True))
    assert np.min(np.abs(lin_cl - (-102.5))) < 1e-8  # Phi_eff = -40 - rho P / delta = -102.5
    # on s = 0 with an exact compensator, zeta = -K_eq x with K_eq = K_LQ of the note's LQ design
    S = d.equivalent_state_feedback()[0]
    K_eq = S[:4] / S[4]
    K_lq = lq.design(linearize(paper), np.diag([1, 10, 0.01, 0.01]), 1.0).K[0]
    np.testing.assert_allclose(K_eq, K_lq, rtol=1e-4)  # the reference poles are quoted to 4 decimals


def test_equivalent_feedback_is_the_lq_gain_exactly(paper):
    d = of.design_pendulum(paper)  # default: sliding poles = the default LQ's closed-loop poles
    S = d.equivalent_state_feedback()[0]
    K_lq = lq.design(linearize(paper)).K[0]
    np.testing.assert_allclose(S[:4] / S[4], K_lq, rtol=1e-10)


def _sampled_loop_jacobian(paper, design, dt=1e-3, hold="foh"):
    """Linearise one 1 ms period of (linear plant + runtime controller) by finite differences."""
    lin = linearize(paper)
    Ad, Bd, *_ = cont2discrete((lin.A, lin.B, np.eye(4), np.zeros((4, 1))), dt, method="zoh")
    ctrl = build_ofsmc(design, dt=dt, torque_limit=1e9, hold=hold)
    nst = (design.n - design.p) + design.p + design.m  # block state: w, y_prev, zeta, then the 'started' flag

    def step(z):
        ctrl.state[:nst] = z[4:]
        ctrl.state[nst] = 1.0
        x = z[:4]
        u = ctrl.step(0.0, x[:2])
        return np.concatenate([Ad @ x + Bd[:, 0] * u, ctrl.state[:nst]])

    dim = 4 + nst
    J = np.zeros((dim, dim))
    eps = 1e-9  # keeps ||P s|| << delta: the smoothed unit vector is linear there
    for j in range(dim):
        e = np.zeros(dim)
        e[j] = eps
        J[:, j] = (step(e) - step(-e)) / (2 * eps)
    return J


def test_sampled_loop_is_stable(paper, ref_design):
    z = np.linalg.eigvals(_sampled_loop_jacobian(paper, ref_design))
    assert np.max(np.abs(z)) < 1
    assert np.max(np.abs(z)) == pytest.approx(0.9979, abs=1e-4)  # docs/ofsmc.md
    zd = np.linalg.eigvals(_sampled_loop_jacobian(paper, of.design_pendulum(paper)))
    assert np.max(np.abs(zd)) < 1  # the default design too


@pytest.mark.parametrize(
    ("hold", "expected"),
    [
        ("foh", [-40.7, -24.0, -20.0, -7.45 + 3.01j, -7.45 - 3.01j, -2.11 + 1.73j, -2.11 - 1.73j]),
        ("zoh", [-40.9, -24.6, -18.4, -7.71 + 1.64j, -7.71 - 1.64j, -2.29 + 1.72j, -2.29 - 1.72j]),
    ],
)
def test_sampled_poles_of_section_7(paper, hold, expected):
    d = of.design_pendulum(paper, sliding_poles=REF_POLES, compensator_poles=(-20, -24), Phi=-40, rho=0.0)
    z = np.linalg.eigvals(_sampled_loop_jacobian(paper, d, hold=hold))
    s = np.log(z[np.abs(z) > 1e-3].astype(complex)) / 1e-3
    for lam in expected:
        assert np.min(np.abs(s - lam)) < 0.1, (lam, np.sort_complex(s))  # note quotes 3 significant digits


def test_ofsmc_regulates_from_037(paper):
    from furutalab.control.controllers import build

    r = simulate(paper, build("ofsmc", paper), Scenario(x0=(0, 0.37, 0, 0), t_final=8.0))
    assert r.status == "ok" and r.sensor == "encoders" and r.y.shape[1] == 2
    after = r.t >= 4.0
    assert np.max(np.abs(r.x[after, 1])) < 0.0074
    assert np.max(np.abs(r.x[after, 0])) < 0.02
    assert np.max(np.abs(r.u)) <= 4.0
    # torque is the integrator: continuous, chattering goes into its rate only
    # (the full-state LQ jumps from 0 to 3.8 N m at t = 0; here each step is dt * v, bounded by the reaching law)
    assert r.u[0] == 0.0 and np.max(np.abs(np.diff(r.u))) < 0.25
    assert set(r.signals) >= {"s", "zeta", "u_L", "u_n"}
    np.testing.assert_allclose(r.u, r.signals["zeta"])


def test_reference_run_of_section_10(paper, ref_design):
    """The note's reference row: phi overshoot 62.0 %, max|theta| 1.196 rad, peak torque 3.59 N m (RK4 0.1 ms)."""
    r = simulate(paper, build_ofsmc(ref_design), Scenario(x0=(0, 0.37, 0, 0), t_final=8.0, substeps=10))
    m = r.metrics()
    assert m["phi_overshoot_pct"] == pytest.approx(62.0, abs=0.5)
    assert m["theta_max_abs_rad"] == pytest.approx(1.196, abs=0.005)
    assert m["u_peak_nm"] == pytest.approx(3.59, abs=0.01)
    assert m["phi_settling_s"] == pytest.approx(2.22, abs=0.03)


def test_fast_and_python_paths_agree_for_ofsmc(paper):
    from furutalab.control.controllers import build
    from helpers import PythonWrapper

    c = build("ofsmc", paper)
    sc = Scenario(t_final=2.0)
    a = simulate(paper, c, sc)
    b = simulate(paper, PythonWrapper(c), sc)
    np.testing.assert_allclose(a.x, b.x, atol=1e-12)
    np.testing.assert_allclose(a.signals["s"], b.signals["s"], atol=1e-12)


def test_matched_disturbance_invariance(paper):
    """Linear (extended) plant started on the surface with a warm compensator: the unit-vector term cuts
    the deviation caused by a matched disturbance >= 20x against rho = 0 (E&S invariance)."""
    lin = linearize(paper)
    Aa, Ba, Ca = of.extend_with_integrator(lin.A, lin.B, lin.C)
    dt = 1e-4
    Ad, Bd, *_ = cont2discrete((Aa, Ba, np.eye(5), np.zeros((5, 1))), dt, method="zoh")

    def run(rho, xi_amp):
        d = of.design(Aa, Ba, Ca, sliding_poles=REF_POLES, compensator_poles=(-20, -24), Phi=-40.0, rho=rho, delta=0.0)
        ctrl = build_ofsmc(d, dt=dt, torque_limit=1e9, extension=False)
        y0 = np.array([0.0, 0.05, 0.0])
        Ms = (d.Sw @ d.W0 + d.Sy)[0]
        y0[2] = -(Ms[:2] @ y0[:2]) / Ms[2]  # zeta(0) with s(0) = 0: start on the surface
        x = np.array([0.0, 0.05, 0.0, 0.0, y0[2]])
        ctrl.reset()
        xs = []
        for k in range(int(1.5 / dt)):
            v = ctrl.step(k * dt, Ca @ x)
            xi = xi_amp * np.sin(6.0 * k * dt)  # matched: enters with the input
            x = Ad @ x + Bd[:, 0] * (v + xi)
            xs.append(x[:4].copy())
        return np.array(xs)

    nominal = run(0.0, 0.0)
    dev0 = np.max(np.abs(run(0.0, 2.0) - nominal))
    dev_rho = np.max(np.abs(run(5.0, 2.0) - nominal))
    assert dev0 / dev_rho >= 20.0, (dev0, dev_rho)


# ------------------------------------------------------------------------------------- refusals
def _sys(rng, n=4, m=1, p=2, zeros=()):
    return system_with_zeros(rng, n, m, p, np.array(zeros, dtype=complex))


def test_refusals():
    rng = np.random.default_rng(5)
    A, B, C = _sys(rng)
    good = dict(sliding_poles=[-1, -2, -3], compensator_poles=[-10, -12])
    of.design(A, B, C, **good)  # sanity
    with pytest.raises(DesignError, match="assumption A2 fails.*non-minimum-phase"):
        A2, B2, C2 = _sys(rng, 5, 1, 2, zeros=[0.7])
        of.design(A2, B2, C2, sliding_poles=[-1, -2, -3], compensator_poles=[-10, -12])
    with pytest.raises(DesignError, match="assumption A3 fails: .* not controllable"):
        Au = sla.block_diag(A, [[-1.0]])
        of.design(
            Au,
            np.vstack([B, [[0.0]]]),
            np.hstack([C, np.zeros((2, 1))]),
            sliding_poles=[-1, -2, -3, -4],
            compensator_poles=[-10, -12],
        )
    with pytest.raises(DesignError, match="rank B = 1 but must equal m = 2"):
        of.design(A, np.hstack([B, B]), C, **good)
    with pytest.raises(DesignError, match="rank C = 1 but must equal p = 2"):
        of.design(A, B, np.vstack([C[0], 2 * C[0]]), **good)
    with pytest.raises(DesignError, match="m <= p < n"):
        of.design(A, B, np.eye(4), **good)
    with pytest.raises(DesignError, match="sliding_poles must hold 3 poles"):
        of.design(A, B, C, sliding_poles=[-1, -2], compensator_poles=[-10, -12])
    with pytest.raises(DesignError, match="compensator_poles must hold 2 poles"):
        of.design(A, B, C, sliding_poles=[-1, -2, -3], compensator_poles=[-10])
    with pytest.raises(DesignError, match="open left half plane"):
        of.design(A, B, C, sliding_poles=[-1, 2, -3], compensator_poles=[-10, -12])
    with pytest.raises(DesignError, match="complex conjugation"):
        of.design(A, B, C, sliding_poles=[-1 + 1j, -2, -3], compensator_poles=[-10, -12])
    with pytest.raises(DesignError, match="Phi must be Hurwitz"):
        of.design(A, B, C, Phi=1.0, **good)
    with pytest.raises(DesignError, match=r"Phi must be \(1, 1\)"):
        of.design(A, B, C, Phi=-np.eye(2), **good)
    with pytest.raises(DesignError, match="k1 kappa"):
        of.design(A, B, C, uncertainty=(1.5, 0.1, 0.1), **good)
    with pytest.raises(DesignError, match="either rho or uncertainty"):
        of.design(A, B, C, rho=1.0, uncertainty=(0.1, 0.1, 0.1), **good)
    with pytest.raises(DesignError, match="F2 must be a nonsingular"):
        of.design(A, B, C, F2=[[0.0]], **good)
    with pytest.raises(DimensionError, match="A must be square"):
        of.design(np.ones((4, 3)), B, C, **good)


def test_rho_from_uncertainty_bound():
    rng = np.random.default_rng(9)
    A, B, C = _sys(rng)
    d = of.design(A, B, C, sliding_poles=[-1, -2, -3], compensator_poles=[-10, -12], uncertainty=(0.2, 0.5, 0.1))
    # Lambda = I (F2 = B2^-1): kappa = 1, ||Lambda|| = 1 -> rho = (0.2 ||u_L|| + 0.5 + 0.1) / 0.8
    assert d.rho0 == pytest.approx(0.75) and d.rho_k1 == pytest.approx(0.25)


def test_build_ofsmc_options(paper):
    from furutalab import ParameterError

    d = of.design_pendulum(paper)
    with pytest.raises(ParameterError, match="hold must be 'foh' or 'zoh'"):
        build_ofsmc(d, hold="tustin")
    with pytest.raises(ParameterError, match="start must be"):
        build_ofsmc(d, start="cold")
    c = build_ofsmc(d, start="on-surface")
    c.reset()
    c.step(0.0, np.array([0.0, 0.37]))
    assert abs(c.signals()["s"]) < 1e-12


def test_multi_input_runtime_regulates_a_general_system():
    """The runtime controller for any (A, B, C): a random (6, 2, 3) system, exact ZOH plant, stepped by hand."""
    rng = np.random.default_rng(42)
    A, B, C = system_with_zeros(rng, 6, 2, 3, np.zeros(0, dtype=complex))
    d = of.design(
        A, B, C, sliding_poles=[-1, -1.5, -2, -2.5], compensator_poles=[-8, -9, -10], Phi=-10.0, rho=0.5, delta=1e-2
    )
    dt = 1e-3
    ctrl = build_ofsmc(d, dt=dt, torque_limit=1e6, extension=False)
    assert ctrl.sensor == "outputs" and ctrl.n_measurements == 3
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(6), np.zeros((6, 2))), dt, method="zoh")
    x = rng.standard_normal(6) * 0.5
    ctrl.reset()
    norms = []
    for k in range(12000):
        u = ctrl.step(k * dt, C @ x)
        assert u.shape == (2,)
        x = Ad @ x + Bd @ u
        norms.append(np.linalg.norm(x))
    # after the transient the state decays at the slowest designed closed-loop pole, -1 rad/s
    rate = np.log(norms[11999] / norms[8000]) / 4.0
    assert rate == pytest.approx(-1.0, rel=0.1)
    assert norms[-1] < 1e-3 * norms[0]


@pytest.mark.parametrize(("n", "m", "p"), [(7, 1, 5), (8, 2, 6)], ids=["p5", "p6"])
def test_runtime_reads_every_output(n, m, p):
    """Any number of outputs (issue 17, bug 1: the runtime used to read at most 4).

    With rho = 0 the law is linear: the first sample is u_0 = Gw W0 y_0 + Gy y_0 exactly, and the sampled
    closed loop decays at the slowest designed pole (-1 rad/s).
    """
    rng = np.random.default_rng(7 * n + p)
    A, B, C = system_with_zeros(rng, n, m, p, np.zeros(0, dtype=complex))
    d = of.design(
        A,
        B,
        C,
        sliding_poles=-np.linspace(1.0, 3.0, n - m),
        compensator_poles=-np.linspace(8.0, 10.0, n - p),
        Phi=-10.0,
        rho=0.0,
    )
    dt = 1e-3
    ctrl = build_ofsmc(d, dt=dt, torque_limit=1e9, extension=False)
    assert ctrl.n_measurements == p
    x = rng.standard_normal(n)
    y0 = C @ x
    u0_ref = d.Gw @ (d.W0 @ y0) + d.Gy @ y0
    u0 = np.atleast_1d(ctrl.step(0.0, y0))
    np.testing.assert_allclose(u0, u0_ref, rtol=1e-9, atol=1e-9 * np.abs(u0_ref).max())
    # the last output alone moves the command (it would be ignored if only 4 were read)
    ctrl.reset()
    e = np.zeros(p)
    e[-1] = 1.0
    ref_last = d.Gw @ (d.W0 @ e) + d.Gy @ e
    np.testing.assert_allclose(np.atleast_1d(ctrl.step(0.0, e)), ref_last, rtol=1e-9, atol=1e-12)
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(n), np.zeros((n, m))), dt, method="zoh")
    ctrl.reset()
    norms = []
    for k in range(10000):
        u = np.atleast_1d(ctrl.step(k * dt, C @ x))
        x = Ad @ x + Bd @ u
        norms.append(np.linalg.norm(x))
    rate = np.log(norms[9999] / norms[7000]) / 3.0
    assert rate == pytest.approx(-1.0, rel=0.1)


def test_multi_input_commands_respect_the_torque_limit():
    """Every channel of a multi-input design is saturated (issue 17, bug 2: only channel 0 was)."""
    rng = np.random.default_rng(42)
    A, B, C = system_with_zeros(rng, 6, 2, 3, np.zeros(0, dtype=complex))
    d = of.design(
        A, B, C, sliding_poles=[-1, -1.5, -2, -2.5], compensator_poles=[-8, -9, -10], Phi=-10.0, rho=0.5, delta=1e-2
    )
    free = build_ofsmc(d, dt=1e-3, torque_limit=1e6, extension=False)
    ctrl = build_ofsmc(d, dt=1e-3, torque_limit=0.1, extension=False)
    y = C @ (rng.standard_normal(6) * 5.0)
    u_free = free.step(0.0, y)
    assert np.all(np.abs(u_free) > 0.1)  # the unlimited law asks for more than the limit on both channels
    u = ctrl.step(0.0, y)
    np.testing.assert_allclose(u, np.clip(u_free, -0.1, 0.1), rtol=0, atol=1e-15)
