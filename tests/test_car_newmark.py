"""Newmark integrator: exact SDOF solution and 2nd-order rate, energy, modal = loop, nonlinear."""

import math

import numpy as np
import pytest

from shoefem.dynamics.car import SHOE_DOFS, CarParams, build_car_matrices
from shoefem.curve.lining_curve import LiningCurve, RollerPair
from shoefem.dynamics.newmark import NewmarkSettings, build_state_map, integrate_linear, integrate_nonlinear

# damped forced SDOF: m x'' + c x' + k x = F0 sin(W t), x(0) = x0, x'(0) = 0
M1, K1, ZETA, F0, W = 2.0, 2.0 * (2 * math.pi) ** 2, 0.05, 3.0, 2 * math.pi * 1.7
OMEGA = math.sqrt(K1 / M1)
C1 = 2 * ZETA * math.sqrt(K1 * M1)
X0 = 0.01


def _exact_sdof(t):
    """Closed form: particular (steady) solution + damped homogeneous part fitted to x0, v0 = 0."""
    wd = OMEGA * math.sqrt(1 - ZETA**2)
    denom = (K1 - M1 * W**2) ** 2 + (C1 * W) ** 2
    a_p, b_p = F0 * (K1 - M1 * W**2) / denom, -F0 * C1 * W / denom  # x_p = a sin + b cos
    x_p0, v_p0 = b_p, a_p * W
    A = X0 - x_p0
    B = (0.0 - v_p0 + ZETA * OMEGA * A) / wd
    decay = np.exp(-ZETA * OMEGA * t)
    return decay * (A * np.cos(wd * t) + B * np.sin(wd * t)) + a_p * np.sin(W * t) + b_p * np.cos(W * t)


def _sdof_error(steps_per_second, settings=NewmarkSettings(), method="modal"):
    h = 1.0 / steps_per_second
    t = np.arange(int(round(3.0 / h)) + 1) * h
    F = (F0 * np.sin(W * t))[:, None]
    result = integrate_linear(np.array([[M1]]), np.array([[C1]]), np.array([[K1]]), F, h, settings,
                              q0=np.array([X0]), method=method)
    return np.max(np.abs(result.q[:, 0] - _exact_sdof(t))) / X0


@pytest.mark.parametrize("gamma, beta", [(0.5, 0.25), (0.5, 1 / 6), (0.5, 1 / 12), (0.5, 0.0)])
def test_sdof_second_order_convergence(gamma, beta):
    settings = NewmarkSettings(gamma=gamma, beta=beta)
    rates = [100, 200, 400, 800]
    errors = [_sdof_error(rate, settings) for rate in rates]
    slope = -np.polyfit(np.log(rates), np.log(errors), 1)[0]
    assert 1.9 < slope < 2.1, (errors, slope)
    assert errors[-1] < 2e-3


def test_first_order_when_gamma_not_half():
    # gamma != 1/2 adds numerical damping of order h: the rate drops to 1
    settings = NewmarkSettings(gamma=0.6, beta=0.3025)
    errors = [_sdof_error(rate, settings) for rate in (200, 400, 800, 1600)]
    slope = -np.polyfit(np.log([200, 400, 800, 1600]), np.log(errors), 1)[0]
    assert 0.9 < slope < 1.15


def test_loop_matches_exact_too():
    assert _sdof_error(400, method="loop") == pytest.approx(_sdof_error(400), rel=1e-6)


def _car(linear_lining=True):
    return build_car_matrices(CarParams(), linear_lining=linear_lining)


def _rail(steps, h, seed=3):
    rng = np.random.default_rng(seed)
    yr = np.cumsum(rng.normal(0, 2e-6, (steps, 4)), axis=0)
    return yr, np.gradient(yr, h, axis=0)


@pytest.mark.parametrize("gamma, beta", [(0.5, 0.25), (0.6, 0.3025), (0.5, 0.0)])
def test_modal_equals_step_by_step(gamma, beta):
    mats, h = _car(), 1e-3 if beta else 2e-4
    yr, yr_dot = _rail(6000, h)
    F = yr @ mats.Bk.T + yr_dot @ mats.Bc.T
    settings = NewmarkSettings(gamma=gamma, beta=beta)
    q0 = np.linspace(-1e-5, 1e-5, 8)
    fast = integrate_linear(mats.M, mats.C, mats.K, F, h, settings, q0=q0)
    slow = integrate_linear(mats.M, mats.C, mats.K, F, h, settings, q0=q0, method="loop")
    for name in ("q", "v", "a"):
        scale = np.abs(getattr(slow, name)).max()
        assert np.abs(getattr(fast, name) - getattr(slow, name)).max() < 1e-9 * scale, name


def test_modal_equals_step_by_step_when_overdamped():
    # heavy shoe damping makes some modes overdamped: real eigenvalues of the step map
    mats, h = build_car_matrices(CarParams(shoe_spring_damping_n_s_per_m=2e5)), 1e-3
    lam = np.linalg.eigvals(build_state_map(mats.M, mats.C, mats.K, h).A)
    assert np.sum(lam.imag == 0) >= 2
    yr, yr_dot = _rail(3000, h)
    F = yr @ mats.Bk.T + yr_dot @ mats.Bc.T
    fast = integrate_linear(mats.M, mats.C, mats.K, F, h)
    slow = integrate_linear(mats.M, mats.C, mats.K, F, h, method="loop")
    assert np.abs(fast.q - slow.q).max() < 1e-9 * np.abs(slow.q).max()


def test_undamped_energy_is_conserved():
    mats, h = _car(), 1e-3
    steps = 20000
    rng = np.random.default_rng(7)
    q0, v0 = rng.normal(0, 1e-4, 8), rng.normal(0, 1e-3, 8)
    zero_c = np.zeros((8, 8))
    result = integrate_linear(mats.M, zero_c, mats.K, np.zeros((steps, 8)), h, q0=q0, v0=v0)
    energy = 0.5 * np.einsum("ni,ij,nj->n", result.v, mats.M, result.v) \
        + 0.5 * np.einsum("ni,ij,nj->n", result.q, mats.K, result.q)
    assert np.abs(energy / energy[0] - 1).max() < 1e-10
    # and it is not a trivial solution
    assert np.abs(result.q[-1] - q0).max() > 1e-5


def test_state_map_reproduces_one_step_by_hand():
    mats, h = _car(), 1e-3
    A, B0, B1 = build_state_map(mats.M, mats.C, mats.K, h)
    rng = np.random.default_rng(2)
    q, v, f0, f1 = (rng.normal(size=8) for _ in range(4))
    a = np.linalg.solve(mats.M, f0 - mats.C @ v - mats.K @ q)
    q_star, v_star = q + h * v + h * h * 0.25 * a, v + 0.5 * h * a
    a1 = np.linalg.solve(mats.M + 0.5 * h * mats.C + 0.25 * h * h * mats.K, f1 - mats.C @ v_star - mats.K @ q_star)
    expected = np.concatenate([q_star + 0.25 * h * h * a1, v_star + 0.5 * h * a1])
    assert np.allclose(A @ np.concatenate([q, v]) + B0 @ f0 + B1 @ f1, expected, rtol=1e-12, atol=1e-15)


def test_nonlinear_with_linear_table_reproduces_linear_model():
    # two opposed linear rollers of stiffness k_l / 2 each = the linear lining k_l (no lift-off)
    params, h = CarParams(), 1e-3
    yr, yr_dot = _rail(5000, h)
    lin, bare = build_car_matrices(params), build_car_matrices(params, linear_lining=False)
    pair = RollerPair(curve=LiningCurve.linear(params.lining_stiffness_n_per_m / 2))
    assert pair.linear_stiffness_n_per_m == pytest.approx(params.lining_stiffness_n_per_m, rel=1e-14)
    linear = integrate_linear(lin.M, lin.C, lin.K, yr @ lin.Bk.T + yr_dot @ lin.Bc.T, h)
    nonlinear = integrate_nonlinear(bare.M, bare.C, bare.K, yr_dot @ bare.Bc.T, yr, pair.scalar_evaluator(),
                                    SHOE_DOFS, h)
    for name in ("q", "a"):
        scale = np.abs(getattr(linear, name)).max()
        assert np.abs(getattr(nonlinear, name) - getattr(linear, name)).max() < 1e-9 * scale


def _stiffening_pair():
    d = np.linspace(0.0, 3e-3, 13)
    return RollerPair(curve=LiningCurve(deflection_m=d, force_n=2e4 * d + 3e7 * d**2), preload_n=50.0)


def test_nonlinear_steps_satisfy_the_equations():
    # every step: equation of motion at t_{n+1} with the pair forces, and the Newmark updates
    params, h = CarParams(), 1e-3
    bare = build_car_matrices(params, linear_lining=False)
    pair = _stiffening_pair()
    yr = np.zeros((400, 4))
    yr[50:, 0] = 1.5e-3  # a 1.5 mm step on shoe 1: strongly nonlinear, the opposite roller lifts off
    F = np.zeros((400, 8))
    result = integrate_nonlinear(bare.M, bare.C, bare.K, F, yr, pair.scalar_evaluator(), SHOE_DOFS, h)
    delta = yr - result.q[:, list(SHOE_DOFS)]
    assert delta.max() > pair.preload_deflection_m  # lift-off reached
    g, _ = pair.force_and_stiffness(delta)
    force = F.copy()
    force[:, list(SHOE_DOFS)] += g
    residual = result.a @ bare.M.T + result.v @ bare.C.T + result.q @ bare.K.T - force
    assert np.abs(residual).max() < 1e-8 * np.abs(g).max()
    q_pred = result.q[:-1] + h * result.v[:-1] + 0.25 * h * h * (result.a[:-1] + result.a[1:])
    assert np.allclose(result.q[1:], q_pred, rtol=0, atol=1e-12 * np.abs(result.q).max())


def test_full_newton_fallback_agrees():
    # a huge time step couples the shoes strongly; force the full-Jacobian path with one
    # diagonal iteration and compare with the default path
    params, h = CarParams(), 5e-3
    bare = build_car_matrices(params, linear_lining=False)
    pair = _stiffening_pair()
    yr, _ = _rail(300, h)
    yr = yr * 50
    args = (bare.M, bare.C, bare.K, np.zeros((300, 8)), yr, pair.scalar_evaluator(), SHOE_DOFS, h)
    default = integrate_nonlinear(*args)
    forced = integrate_nonlinear(*args, NewmarkSettings(diagonal_newton_iterations=0))
    assert np.allclose(forced.q, default.q, rtol=0, atol=1e-12 * np.abs(default.q).max())


def test_bad_inputs():
    mats = _car()
    with pytest.raises(ValueError, match="time_step_s must be > 0"):
        integrate_linear(mats.M, mats.C, mats.K, np.zeros((10, 8)), 0.0)
    with pytest.raises(ValueError, match=r"force history must have shape \(steps >= 2, 8\)"):
        integrate_linear(mats.M, mats.C, mats.K, np.zeros((10, 3)), 1e-3)
    with pytest.raises(ValueError, match="NaN"):
        integrate_linear(mats.M, mats.C, mats.K, np.full((10, 8), np.nan), 1e-3)
    with pytest.raises(ValueError, match="method must be"):
        integrate_linear(mats.M, mats.C, mats.K, np.zeros((10, 8)), 1e-3, method="fast")
    with pytest.raises(ValueError, match="beta must be >= 0"):
        NewmarkSettings(beta=-0.1)
    with pytest.raises(ValueError, match="max_newton_iterations must be >= 1"):
        NewmarkSettings(max_newton_iterations=0)
    with pytest.raises(ValueError, match="diagonal_newton_iterations must be >= 0"):
        NewmarkSettings(diagonal_newton_iterations=-1)
    with pytest.raises(ValueError, match=r"yr must have shape \(10, 4\)"):
        integrate_nonlinear(mats.M, mats.C, mats.K, np.zeros((10, 8)), np.zeros((9, 4)),
                            lambda d: (0.0, 0.0), SHOE_DOFS, 1e-3)


def test_car_converges_to_an_independent_integrator_at_second_order():
    # scipy.signal.lsim (matrix-exponential discretisation, exact for an input that is linear
    # between samples) on the first-order form of the same car; smooth sine rail input
    import scipy.signal

    params = CarParams()
    mats = build_car_matrices(params)
    n = 8
    Minv = np.linalg.inv(mats.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ mats.K, -Minv @ mats.C]])
    B = np.vstack([np.zeros((n, 8)), Minv @ np.hstack([mats.Bk, mats.Bc])])
    system = scipy.signal.StateSpace(A, B, np.hstack([np.eye(n), np.zeros((n, n))]), np.zeros((n, 8)))
    omega = 2 * math.pi * 3.0
    phase = np.array([0.0, 0.4, 1.1, 2.0])

    def rail(t):
        return 1e-4 * np.sin(omega * t[:, None] + phase), 1e-4 * omega * np.cos(omega * t[:, None] + phase)

    fine = np.arange(40001) * 2.5e-5  # 1 s
    yr, yr_dot = rail(fine)
    q0 = np.linalg.solve(mats.K, mats.Bk @ yr[0])
    x0 = np.concatenate([q0, np.linalg.solve(mats.K, mats.Bk @ yr_dot[0])])
    _, reference, _ = scipy.signal.lsim(system, np.hstack([yr, yr_dot]), fine, X0=x0)
    errors = []
    for stride in (40, 20, 10):  # h = 1 ms, 0.5 ms, 0.25 ms
        t = fine[::stride]
        yr, yr_dot = rail(t)
        F = yr @ mats.Bk.T + yr_dot @ mats.Bc.T
        q = integrate_linear(mats.M, mats.C, mats.K, F, t[1] - t[0], q0=q0, v0=x0[n:]).q
        errors.append(np.abs(q - reference[::stride]).max() / np.abs(reference).max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((rates > 1.9) & (rates < 2.1)), (errors, rates)


def test_nonlinear_generic_number_of_springs():
    # a 3-mass chain with roller pairs on two of its masses: the generic (not 4-shoe) path,
    # against the full-Jacobian path and against the linear model for a linear table
    M = np.diag([5.0, 1.0, 2.0])
    K = np.array([[2e4, -1e4, 0.0], [-1e4, 2e4, -1e4], [0.0, -1e4, 1e4]])
    C = K * 1e-3
    h, steps = 1e-3, 2000
    t = np.arange(steps) * h
    yr = 4e-4 * np.column_stack([np.sin(9 * t), np.sin(13 * t + 1)])
    F = np.zeros((steps, 3))
    pair = _stiffening_pair()
    evaluate = pair.scalar_evaluator()
    default = integrate_nonlinear(M, C, K, F, yr, evaluate, (1, 2), h)
    full = integrate_nonlinear(M, C, K, F, yr, evaluate, (1, 2), h, NewmarkSettings(diagonal_newton_iterations=0))
    assert np.allclose(default.q, full.q, rtol=0, atol=1e-12 * np.abs(full.q).max())
    k = 2e4
    linear_pair = RollerPair(curve=LiningCurve.linear(k / 2))
    nonlinear = integrate_nonlinear(M, C, K, F, yr, linear_pair.scalar_evaluator(), (1, 2), h)
    K_lin = K + np.diag([0.0, k, k])
    F_lin = np.column_stack([np.zeros(steps), k * yr])
    linear = integrate_linear(M, C, K_lin, F_lin, h)
    assert np.allclose(nonlinear.q, linear.q, rtol=0, atol=1e-9 * np.abs(linear.q).max())
