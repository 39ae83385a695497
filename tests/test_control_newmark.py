"""The coupled Newmark step (second-order DOFs + first-order states): exactness, rate, modal = loop."""

from dataclasses import replace

import numpy as np
import pytest

from shoefem.dynamics.car import CarParams, build_car_matrices
from shoefem.dynamics.control import ControlParams, build_actuated_car, close_loop
from shoefem.curve.lining_curve import LiningCurve, RollerPair
from shoefem.dynamics.newmark import NewmarkSettings, build_state_map
from shoefem.dynamics.newmark_coupled import CoupledSystem, build_coupled_state_map, integrate_coupled
from shoefem.dynamics.ride_run import RideSettings, run_ride


def _bare(m=0, **blocks):
    mats = build_car_matrices(CarParams())
    z = np.zeros
    parts = dict(Bz=z((8, m)), Ga=z((m, 8)), Gq=z((m, 8)), Gv=z((m, 8)), Gz=z((m, m)))
    parts.update(blocks)
    return CoupledSystem(M=mats.M, C=mats.C, K=mats.K, **parts)


@pytest.mark.parametrize("gamma, beta", [(0.5, 0.25), (0.6, 0.3025)])
def test_without_first_order_states_it_is_the_newmark_map(gamma, beta):
    settings = NewmarkSettings(gamma=gamma, beta=beta)
    mats = build_car_matrices(CarParams())
    coupled = build_coupled_state_map(_bare(), 1e-3, settings)
    plain = build_state_map(mats.M, mats.C, mats.K, 1e-3, settings)
    for a, b in zip(coupled, plain):
        assert np.array_equal(a, b)


def test_accelerometer_integrator_tracks_the_velocity_exactly():
    # z' = y1'' integrated by the trapezoidal rule = the Newmark velocity update: z - y1' stays constant
    Ga = np.zeros((1, 8))
    Ga[0, 0] = 1.0
    system = _bare(1, Ga=Ga)
    rng = np.random.default_rng(4)
    F = rng.normal(0, 10.0, (3000, 8))
    result = integrate_coupled(system, F, 1e-3, x0=np.r_[np.zeros(16), 0.3])
    assert np.abs(result.z[:, 0] - result.v[:, 0] - 0.3).max() < 1e-12


def test_first_order_lag_converges_at_second_order():
    # a lag tau z' + z = y1 driven by a car at rest with a known motion is not available in closed form;
    # instead a single mass on a spring driving the lag: the exact solution by the matrix exponential
    import scipy.linalg

    from shoefem.dynamics.newmark_coupled import build_continuous_matrices

    tau = 0.01
    Gq = np.zeros((1, 8))
    Gq[0, 0] = 1.0 / tau
    system = _bare(1, Gq=Gq, Gz=np.array([[-1.0 / tau]]), Bz=np.eye(8, 1) * 50.0)
    x0 = np.r_[1e-4, np.zeros(7), np.zeros(8), 0.0]
    Ac, _ = build_continuous_matrices(system)
    errors = []
    for h in (2e-3, 1e-3, 5e-4):
        steps = int(round(0.5 / h)) + 1
        z = integrate_coupled(system, np.zeros((steps, 8)), h, x0=x0).z[-1, 0]
        errors.append(abs(z - (scipy.linalg.expm(Ac * 0.5) @ x0)[-1]))
    rates = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all((rates > 1.9) & (rates < 2.1)), rates


@pytest.mark.parametrize("control", [ControlParams(controller="skyhook"), ControlParams(controller="lqr"),
                                     ControlParams(controller="lqr", lqr_state="kalman")])
def test_modal_equals_step_by_step_for_the_closed_loops(control):
    system = close_loop(build_actuated_car(CarParams(), control))
    rng = np.random.default_rng(5)
    F = np.cumsum(rng.normal(0, 0.5, (4000, 8)), axis=0)
    x0 = rng.normal(0, 1e-5, 2 * system.n + system.m)
    fast = integrate_coupled(system, F, 1e-3, x0=x0)
    slow = integrate_coupled(system, F, 1e-3, x0=x0, method="loop")
    for a, b in zip(fast, slow):
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max()


def test_active_ride_with_the_nonlinear_lining_path():
    # a linear roller table is the linear lining: the Newton path (lining + saturation channels) and
    # the modal path give the same active ride
    car, settings = CarParams(), RideSettings(duration_s=1.5)
    pair = RollerPair(curve=LiningCurve.linear(car.lining_stiffness_n_per_m / 2))
    for control in (ControlParams(controller="skyhook"), ControlParams(controller="lqr", lqr_state="kalman")):
        linear = run_ride(car, settings=settings, control=control)
        newton = run_ride(car, settings=settings, control=replace(control, actuator_force_limit_n=1e6), lining=pair)
        assert np.abs(newton.q - linear.q).max() < 1e-9 * np.abs(linear.q).max()
    # a stiffening lining with a binding limit runs and keeps the force within it
    d = np.linspace(0.0, 3e-3, 13)
    stiff = RollerPair(curve=LiningCurve(deflection_m=d, force_n=2e4 * d + 3e7 * d**2), preload_n=50.0)
    ride = run_ride(car, settings=settings, lining=stiff,
                    control=ControlParams(controller="skyhook", actuator_force_limit_n=4.0))
    assert 3.0 < np.abs(ride.actuator_force_n).max() <= 4.0
