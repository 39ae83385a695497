"""Active guides: gain 0 is the passive car, closed-loop poles = the integrated free decay, energy balance."""

import numpy as np
import pytest

from shoefem.dynamics.car import CarParams
from shoefem.dynamics.control import (ControlParams, build_actuated_car, close_loop, compute_closed_loop_poles)
from shoefem.dynamics.control_ride import compute_energy_balance, integrate_controlled_ride
from shoefem.dynamics.excitation import ExcitationParams, build_rail_excitation
from shoefem.curve.lining_curve import LiningCurve, RollerPair
from shoefem.dynamics.newmark_coupled import build_continuous_matrices, integrate_coupled
from shoefem.dynamics.ride_run import RideSettings, run_ride

SHORT = RideSettings(duration_s=3.0)
CONTROLS = {
    "skyhook": ControlParams(controller="skyhook", skyhook_damping_n_s_per_m=3e4),
    "skyhook-car": ControlParams(controller="skyhook", skyhook_body="car", skyhook_damping_n_s_per_m=2e3),
    "lqr": ControlParams(controller="lqr", lqr_mass_weight_kg=1e4),
    "lqr-kalman": ControlParams(controller="lqr", lqr_mass_weight_kg=1e4, lqr_state="kalman"),
}


def _relative(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("name", CONTROLS)
@pytest.mark.parametrize("limit", [np.inf, 50.0])
def test_gain_zero_reproduces_the_passive_ride(name, limit):
    # linear closed loop (modal path) and saturated one (Newton per step) with zero gain
    passive = run_ride(settings=SHORT)
    control = CONTROLS[name].with_gain(0.0)
    from dataclasses import replace

    active = run_ride(settings=SHORT, control=replace(control, actuator_force_limit_n=limit))
    assert _relative(active.q, passive.q) < 1e-10
    assert _relative(active.a_floor_m_s2, passive.a_floor_m_s2) < 1e-10
    assert np.abs(active.actuator_force_n).max() == 0.0
    assert active.metrics.pp_max_m_s2 == pytest.approx(passive.metrics.pp_max_m_s2, rel=1e-9)


def test_gain_zero_with_the_nonlinear_lining():
    d = np.linspace(0.0, 3e-3, 13)
    pair = RollerPair(curve=LiningCurve(deflection_m=d, force_n=2e4 * d + 3e7 * d**2), preload_n=50.0)
    settings = RideSettings(duration_s=1.0)
    passive = run_ride(settings=settings, lining=pair)
    active = run_ride(settings=settings, lining=pair, control=CONTROLS["lqr"].with_gain(0.0))
    assert _relative(active.q, passive.q) < 1e-10


def _identify_pole(x, h):
    """Discrete pole of a one-mode record x (steps, k): x_{i+1} = a1 x_i + a2 x_{i-1}, least squares."""
    rows = np.column_stack([x[1:-1].ravel(), x[:-2].ravel()])
    a1, a2 = np.linalg.lstsq(rows, x[2:].ravel(), rcond=None)[0]
    mu = np.roots([1.0, -a1, -a2])
    mu = mu[np.argmax(mu.imag)]
    return np.log(mu) / h


@pytest.mark.parametrize("name", CONTROLS)
def test_closed_loop_poles_match_the_integrated_free_decay(name):
    car, control, h = CarParams(), CONTROLS[name], 5e-4
    system = close_loop(build_actuated_car(car, control))
    Ac, _ = build_continuous_matrices(system)
    lam, vectors = np.linalg.eig(Ac)
    poles = compute_closed_loop_poles(car, control)
    assert np.all(lam.real < 0)
    checked = 0
    for k in np.flatnonzero(lam.imag > 1e-6):
        # free decay from the mode's real part: the response holds this pair alone
        periods = 4.0 * 2 * np.pi / abs(lam[k].imag)
        steps = int(min(periods, 3.0 / -lam[k].real, 4.0) / h)
        if steps < 50:
            continue
        x0 = vectors[:, k].real / np.abs(vectors[:, k]).max()
        result = integrate_coupled(system, np.zeros((steps, system.n)), h, x0=x0)
        identified = _identify_pole(np.hstack([result.q, result.v, result.z]), h)
        f, zeta = abs(identified) / (2 * np.pi), -identified.real / abs(identified)
        i = np.argmin(np.abs(poles.frequencies_hz - abs(lam[k]) / (2 * np.pi)))
        assert f == pytest.approx(poles.frequencies_hz[i], rel=0.01)
        assert zeta == pytest.approx(poles.damping_ratios[i], rel=0.01)
        checked += 1
    assert checked >= 6


def test_active_damping_moves_the_poles():
    # the control changes the car's modes: skyhook adds damping to the lowest pair
    car = CarParams()
    passive = compute_closed_loop_poles(car, CONTROLS["skyhook"].with_gain(0.0))
    active = compute_closed_loop_poles(car, CONTROLS["skyhook"])
    assert active.damping_ratios[0] > 1.5 * passive.damping_ratios[0]


@pytest.mark.parametrize("name, limit", [("skyhook", np.inf), ("lqr", np.inf), ("lqr-kalman", np.inf),
                                         ("skyhook", 8.0), ("lqr", 5.0)])
def test_actuator_work_balances_energy_and_dissipation(name, limit):
    from dataclasses import replace

    car, h = CarParams(), 1e-3
    t = np.arange(3001) * h
    rail = build_rail_excitation(ExcitationParams(), car, 6.0, t)
    control = replace(CONTROLS[name], actuator_force_limit_n=limit)
    ride = integrate_controlled_ride(car, control, rail, h)
    balance = compute_energy_balance(car, ride, rail, h)
    scale = abs(balance.actuator_work_j) + abs(balance.rail_work_j) + balance.dissipated_j
    assert abs(balance.actuator_work_j) > 1e-3 * scale  # the actuators do take part
    assert abs(balance.residual_j) < 1e-9 * scale
    if np.isfinite(limit):
        assert np.abs(ride.force_n).max() <= limit * (1 + 1e-12)


def test_energy_balance_without_the_rail():
    # the rail held still: actuator work = change of the car's energy + damper dissipation
    car, h = CarParams(), 1e-3
    t = np.arange(2001) * h
    rail = build_rail_excitation(ExcitationParams(kind="sine", amplitude_m=0.0), car, 6.0, t)
    system = close_loop(build_actuated_car(car, CONTROLS["lqr"]))
    rng = np.random.default_rng(1)
    x0 = np.concatenate([rng.normal(0, 1e-4, 8), rng.normal(0, 1e-3, 8), rng.normal(0, 5.0, 4)])
    response = integrate_coupled(system, np.zeros((t.size, 8)), h, x0=x0)
    from shoefem.dynamics.control import actuator_rows
    from shoefem.dynamics.control_ride import ControlledRide

    stroke = response.v @ actuator_rows(car)
    ride = ControlledRide(response, response.z[:, :4], stroke, np.sum(response.z[:, :4] * stroke, axis=1))
    balance = compute_energy_balance(car, ride, rail, h)
    assert balance.rail_work_j == 0.0
    assert balance.actuator_work_j == pytest.approx(balance.energy_change_j + balance.dissipated_j,
                                                    rel=1e-9, abs=1e-12 * balance.dissipated_j)
