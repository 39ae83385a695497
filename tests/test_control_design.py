"""LQR and Kalman designs: the integrated cost equals x0' P x0 and is minimal; separation principle."""

import numpy as np
import pytest
import scipy.linalg

from shoefem.dynamics.car import CarParams
from shoefem.dynamics.control import (ControlParams, _design_matrices, build_actuated_car, build_observer_model, close_loop,
                             design_kalman, design_lqr)
from shoefem.dynamics.newmark_coupled import build_continuous_matrices, integrate_coupled


def _cost(actuated, control, x0, h=5e-4, duration=12.0):
    """int (m_w^2 a_floor^2 + |s|^2) dt of the free closed loop from x0, trapezoidal quadrature."""
    car = CarParams()
    system = close_loop(actuated)
    steps = int(round(duration / h)) + 1
    result = integrate_coupled(system, np.zeros((steps, 8)), h, x0=x0)
    x = np.hstack([result.q, result.v, result.z])
    s = x @ actuated.command_gain.T
    integrand = control.lqr_mass_weight_kg**2 * (result.a @ car.floor_row) ** 2 + np.sum(s**2, axis=1)
    return h * (integrand.sum() - 0.5 * (integrand[0] + integrand[-1]))


@pytest.mark.parametrize("weight", [1e3, 1e4])
def test_lqr_cost_is_x0_P_x0_and_minimal(weight):
    car, control = CarParams(), ControlParams(controller="lqr", lqr_mass_weight_kg=weight)
    A, B, floor = _design_matrices(car, control)
    P = scipy.linalg.solve_continuous_are(A, B, weight**2 * np.outer(floor, floor), np.eye(4))
    rng = np.random.default_rng(3)
    x0 = np.concatenate([rng.normal(0, 1e-4, 8), rng.normal(0, 1e-3, 8), rng.normal(0, 2.0, 4)])
    actuated = build_actuated_car(car, control)
    # the integrated cost converges at second order to the Riccati value
    exact = x0 @ P @ x0
    costs = [_cost(actuated, control, x0, h=h) for h in (1e-3, 5e-4, 2.5e-4)]
    errors = np.abs(np.array(costs) / exact - 1.0)
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all((rates > 1.8) & (rates < 2.2)), (errors, rates)
    # Richardson: the h^2 term removed, what is left is far below the raw error
    extrapolated = costs[-1] + (costs[-1] - costs[-2]) / 3.0
    assert abs(extrapolated / exact - 1.0) < 0.05 * errors[-1]
    optimal = _cost(actuated, control, x0)
    for factor in (0.8, 1.25):
        detuned = actuated._replace(command_gain=factor * actuated.command_gain)
        assert _cost(detuned, control, x0) > optimal * (1 + 1e-4)


def test_observer_closed_loop_obeys_the_separation_principle():
    # poles of plant + Kalman observer + LQR = eig(A_p - B_p K) and eig(A - L C), when model = plant
    car, control = CarParams(), ControlParams(controller="lqr", lqr_state="kalman")
    A, B, _ = _design_matrices(car, control)
    K, L = design_lqr(car, control), design_kalman(car, control)
    model = build_observer_model(car, control)
    expected = np.concatenate([np.linalg.eigvals(A - B @ K), np.linalg.eigvals(model.A - L @ model.C)])
    closed, _ = build_continuous_matrices(close_loop(build_actuated_car(car, control)))
    poles = np.linalg.eigvals(closed)
    assert poles.size == expected.size == 36
    for pole in poles:
        assert np.min(np.abs(expected - pole)) < 1e-6 * abs(pole)
    assert np.all(expected.real < 0)
