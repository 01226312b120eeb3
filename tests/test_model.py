import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from furutalab import (
    BuiltinController,
    Scenario,
    energy,
    linearize,
    simulate,
    state_derivative,
    transfer_functions,
)
from furutalab.plant.model import coriolis_matrix, gravity_vector, mass_matrix


def _fd_jacobian(params, x_eq, eps=1e-6):
    """Central differences of the nonlinear model (Eq. 1) in x and u."""
    A = np.zeros((4, 4))
    for j in range(4):
        dx = np.zeros(4)
        dx[j] = eps
        A[:, j] = (state_derivative(params, x_eq + dx) - state_derivative(params, x_eq - dx)) / (2 * eps)
    B = (state_derivative(params, x_eq, eps) - state_derivative(params, x_eq, -eps)) / (2 * eps)
    return A, B


@pytest.mark.parametrize("about", ["upright", "hanging"])
@pytest.mark.parametrize("b_p", [0.0, 5e-4], ids=["bp0", "bp5e-4"])
def test_linearisation_equals_finite_difference_jacobian(paper, about, b_p):
    p = paper.replace(b_p=b_p)
    lin = linearize(p, about)
    A_fd, B_fd = _fd_jacobian(p, lin.x_eq)
    # central differences with eps = 1e-6 have truncation error ~eps^2 * |f'''| and round-off ~1e-16/eps
    assert np.max(np.abs(A_fd - lin.A)) / np.max(np.abs(lin.A)) < 1e-7
    assert np.max(np.abs(B_fd - lin.B[:, 0])) / np.max(np.abs(lin.B)) < 1e-7


def test_reference_numbers_of_design_note(paper):
    # docs/ofsmc.md...md Section 0
    lin = linearize(paper)
    A_ref = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [0, -2.65765, -1.45984, 0], [0, 44.43346, 1.77786, 0]])
    np.testing.assert_allclose(lin.A, A_ref, atol=5e-5)
    np.testing.assert_allclose(lin.B[:, 0], [0, 0, 11.58601, -14.10999], atol=5e-5)
    np.testing.assert_allclose(np.sort(lin.poles.real), [-6.7327, -1.3490, 0.0, 6.6218], atol=1e-4)
    np.testing.assert_allclose(lin.C @ lin.B, 0.0)  # CB = 0: relative degree 2
    assert lin.is_controllable()


def test_erratum_sign_of_B3(paper):
    """Eq. (2) prints B(3) = G/(F^2 - EG) < 0; the model has +G/(EG - F^2) (B(4) is printed right)."""
    p = paper
    printed_B3 = p.G / (p.F**2 - p.E * p.G)
    printed_B4 = p.F / (p.F**2 - p.E * p.G)
    lin = linearize(p)
    assert printed_B3 < 0 < lin.B[2, 0]
    assert np.isclose(lin.B[2, 0], -printed_B3)
    assert np.isclose(lin.B[3, 0], printed_B4)
    # physical check: positive torque at rest accelerates the arm positively
    assert state_derivative(p, [0, 0, 0, 0], 1.0)[2] > 0
    # a controller tuned on the printed B destabilises the true plant (docs/ofsmc.md)
    from furutalab import lq

    wrong = lin.__class__(
        A=lin.A,
        B=lin.B * np.array([[1], [1], [-1], [1]]),
        C=lin.C,
        D=lin.D,
        Bd=lin.Bd,
        x_eq=lin.x_eq,
        about=lin.about,
    )
    K_wrong = lq.design(wrong, np.diag([1, 10, 0.01, 0.01]), 1.0).K
    assert np.max(np.linalg.eigvals(lin.A - lin.B @ K_wrong).real) > 0


def test_positive_torque_at_rest(paper):
    for phi in (0.0, 0.3, np.pi):
        assert state_derivative(paper, [0.0, phi, 0.0, 0.0], 0.5)[2] > 0


@pytest.mark.parametrize(
    "x_eq",
    [[0, 0, 0, 0], [0, np.pi, 0, 0], [1.3, 0, 0, 0], [-2, -np.pi, 0, 0]],
    ids=["upright", "hanging", "upright-theta", "hanging-neg"],
)
def test_equilibria(paper, x_eq):
    # sin(pi) = 1.2e-16 in floating point, times m g l / det ~ 45: accelerations of ~5e-15 remain
    np.testing.assert_allclose(state_derivative(paper.replace(b_p=1e-3), x_eq), 0.0, atol=1e-13)


@settings(max_examples=40, deadline=None)
@given(
    phi=st.floats(-np.pi, np.pi),
    thd=st.floats(-10, 10),
    phd=st.floats(-10, 10),
    u=st.floats(-4, 4),
    tp=st.floats(-0.5, 0.5),
)
def test_kernel_satisfies_eq1_in_matrix_form(paper, phi, thd, phd, u, tp):
    """M(q) q'' + C(q, q') q' + g(q) = [u, tau_pen] with the kernel's accelerations."""
    p = paper.replace(b_p=7e-4)
    x = np.array([0.2, phi, thd, phd])
    qdd = state_derivative(p, x, u, tp)[2:]
    lhs = mass_matrix(p, phi) @ qdd + coriolis_matrix(p, x) @ x[2:] + gravity_vector(p, phi)
    np.testing.assert_allclose(lhs, [u, tp], atol=1e-9 * (1 + np.abs(lhs).max()))


@settings(max_examples=30, deadline=None)
@given(phi=st.floats(-3, 3), thd=st.floats(-5, 5), phd=st.floats(-5, 5))
def test_odd_symmetry(paper, phi, thd, phd):
    """Eq. (1) is odd: f(-x, -u) = -f(x, u)."""
    x = np.array([0.4, phi, thd, phd])
    np.testing.assert_allclose(state_derivative(paper, -x, -0.7), -state_derivative(paper, x, 0.7), atol=1e-12)


@pytest.mark.parametrize(
    "x0",
    [(0, 3.0, 2, 5), (0, 0.5, -4, 8), (1, 2.9, 10, 0), (0, np.pi - 0.01, 0, 0)],
    ids=["swing", "fast", "spin", "near-bottom"],
)
def test_energy_conserved_without_friction(paper, x0):
    p = paper.replace(c=0.0, b_p=0.0)
    zero = BuiltinController("zero", [], dt=1e-3, sensor="encoders")
    r = simulate(p, zero, Scenario(x0=x0, t_final=10.0, dt=1e-3, substeps=4, fall_angle=None))  # 0.25 ms RK4
    E = energy(p, r.x)
    assert np.max(np.abs(E - E[0])) < 1e-9 * p.m * p.g * p.l


def test_energy_decreases_with_friction(paper):
    p = paper.replace(b_p=1e-3)
    zero = BuiltinController("zero", [], dt=1e-3, sensor="encoders")
    r = simulate(p, zero, Scenario(x0=(0, 2.0, 1.0, 3.0), t_final=5.0, fall_angle=None))
    E = energy(p, r.x)
    assert np.all(np.diff(E) <= 1e-12)
    assert E[-1] < E[0] - 0.01


def test_rk4_fourth_order_convergence(paper):
    zero = BuiltinController("zero", [], dt=1e-2, sensor="encoders")
    x0 = (0.0, 2.5, 3.0, -4.0)
    ref = simulate(paper, zero, Scenario(x0=x0, t_final=2.0, dt=1e-2, substeps=64, fall_angle=None)).x[-1]
    errs = [
        np.linalg.norm(
            simulate(paper, zero, Scenario(x0=x0, t_final=2.0, dt=1e-2, substeps=n, fall_angle=None)).x[-1] - ref
        )
        for n in (1, 2, 4)
    ]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # classical RK4: halving h divides the error by ~16 (order 4); allow 3.7-4.3 for pre-asymptotic effects
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


@pytest.mark.parametrize("about", ["upright", "hanging"])
@pytest.mark.parametrize("b_p", [0.0, 1e-3], ids=["bp0", "bp1e-3"])
def test_transfer_functions_match_state_space(paper, about, b_p):
    p = paper.replace(b_p=b_p)
    lin = linearize(p, about)
    th, ph = transfer_functions(p, about)
    for w in (0.3, 2.0, 6.6, 40.0):
        s = 1j * w
        G = lin.C @ np.linalg.solve(s * np.eye(4) - lin.A, lin.B)
        np.testing.assert_allclose([th(s), ph(s)], G[:, 0], rtol=1e-10)


def test_theta_channel_is_non_minimum_phase(paper):
    th, ph = transfer_functions(paper)
    z = np.sort(np.real(th.zeros()))
    np.testing.assert_allclose(z, [-np.sqrt(-paper.H / paper.G), np.sqrt(-paper.H / paper.G)], rtol=1e-10)
    np.testing.assert_allclose(z, [-6.418, 6.418], atol=1e-3)  # docs/model.md


def test_to_control(paper):
    sys = linearize(paper).to_control()
    assert sys.ninputs == 1 and sys.noutputs == 2 and sys.nstates == 4


def test_energy_shapes(paper):
    assert isinstance(energy(paper, [0, 0, 0, 0]), float)
    assert np.isclose(energy(paper, [0, np.pi, 0, 0]), -paper.m * paper.g * paper.l)
    with pytest.raises(ValueError, match=r"x must have shape \(4,\) or \(N, 4\), got \(3,\)"):
        energy(paper, [0, 0, 0])
