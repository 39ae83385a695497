"""Actuator lag and saturation: step response against the closed form, the limit never exceeded."""

import math
from dataclasses import replace

import numpy as np
import pytest

from shoefem.dynamics.car import CarParams
from shoefem.config import ConfigError, build_params
from shoefem.dynamics.control import ControlParams, build_actuated_plant
from shoefem.dynamics.control_ride import check_lag_resolved
from shoefem.dynamics.newmark_coupled import NonlinearChannels, integrate_coupled
from shoefem.dynamics.ride_run import RideSettings, run_ride


def _commanded(tau, command_n, limit_n, h, steps):
    """The car's actuators driven by a constant command s through sat_U and the lag, rail still."""
    car, control = CarParams(), ControlParams(actuator_time_constant_s=tau, actuator_force_limit_n=limit_n)
    plant = build_actuated_plant(car, control)
    n, m = plant.n, plant.m
    P = np.vstack([np.zeros((n, 4)), np.eye(4) / tau])

    def saturated(e):
        return (max(-limit_n, min(limit_n, e)), 1.0 if abs(e) < limit_n else 0.0)

    channels = NonlinearChannels(P=P, E=np.zeros((4, 2 * n + m)), e_rail=np.full((steps, 4), command_n),
                                 forces=[saturated] * 4)
    # zero initial state: the lag starts from u = 0 against a command switched on at t = 0
    return integrate_coupled(plant, np.zeros((steps, n)), h, nonlinear=channels)


def test_lag_step_response_matches_its_time_constant():
    tau, h, s0 = 0.005, 5e-5, 7.0
    t = np.arange(2001) * h
    u = _commanded(tau, s0, math.inf, h, t.size).z[:, :4]
    exact = s0 * (1.0 - np.exp(-t / tau))
    # the trapezoidal rule starts from the step's mean (s_0 is already on): error O(h / tau) at t = 0 only
    assert np.abs(u[:, 0] - exact)[t > 2 * tau].max() < 1e-4 * s0
    # 63.2 % of the step at t = tau, identified by interpolation
    t63 = np.interp(1.0 - np.exp(-1.0), u[:, 0] / s0, t)
    assert t63 == pytest.approx(tau, rel=0.01)
    # the shoe springs feel the actuator: the shoes move
    assert np.abs(_commanded(tau, s0, math.inf, h, 400).q[:, 4:]).max() > 0


def test_saturated_step_settles_at_the_limit_and_never_exceeds_it():
    tau, h, limit = 0.005, 1e-3, 4.0
    u = _commanded(tau, 3.0 * limit, limit, h, 200).z[:, :4]
    assert np.abs(u).max() <= limit
    assert u[-1, 0] == pytest.approx(limit, rel=1e-9)
    # the lag still shapes the rise: the limit is approached as U (1 - exp(-t/tau))
    assert u[5, 0] == pytest.approx(limit * (1 - np.exp(-5 * h / tau)), rel=0.01)


@pytest.mark.parametrize("controller, gain", [("skyhook", 1e5), ("lqr", 3e4)])
def test_force_limit_is_honoured_in_a_ride(controller, gain):
    settings = RideSettings(duration_s=3.0)
    free = ControlParams(controller=controller).with_gain(gain)
    unlimited = run_ride(settings=settings, control=free)
    limit = 0.5 * np.abs(unlimited.actuator_force_n).max()
    limited = run_ride(settings=settings, control=replace(free, actuator_force_limit_n=limit))
    force = np.abs(limited.actuator_force_n)
    assert force.max() <= limit * (1.0 + 1e-12)
    # the limit does act: the force comes close to it and the ride changes
    assert force.max() >= 0.95 * limit
    assert np.abs(limited.q - unlimited.q).max() > 1e-3 * np.abs(unlimited.q).max()
    # a limit far above the forces: the Newton path equals the linear (modal) path
    loose = run_ride(settings=settings, control=replace(free, actuator_force_limit_n=1e6))
    assert np.abs(loose.q - unlimited.q).max() < 1e-9 * np.abs(unlimited.q).max()


def test_time_step_must_resolve_the_lag():
    control = ControlParams(controller="skyhook", actuator_time_constant_s=0.002)
    check_lag_resolved(control, 0.004, 0.5)
    with pytest.raises(ValueError, match="time_step_s=0.005 is too long"):
        check_lag_resolved(control, 0.005, 0.5)


def test_control_table_and_validation():
    params = build_params(ControlParams, {"control": {"controller": "lqr", "lqr_mass_weight_kg": 300.0,
                                                      "actuator_force_limit_n": 50.0}})
    assert params.saturates and params.gain == 300.0
    assert build_params(ControlParams, {}, {"actuator_force_limit_n": "inf"}).saturates is False
    for bad in ({"controller": "pid"}, {"actuator_force_limit_n": 0.0}, {"actuator_time_constant_s": -1.0},
                {"skyhook_body": "shoe"}, {"lqr_state": "partial"}, {"skyhook_damping_n_s_per_m": -1.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            ControlParams(**bad)
    with pytest.raises(ConfigError, match="unknown"):
        build_params(ControlParams, {"control": {"gain": 1.0}})
