"""Rail excitations: determinism, the shoes' geometry in time, files, bad inputs."""

import math

import numpy as np
import pytest

from shoefem.dynamics.car import CarParams
from shoefem.dynamics.excitation import ExcitationParams, build_rail_excitation

CAR = CarParams()
T = np.arange(4001) * 1e-3


@pytest.mark.parametrize("kind", ["profile", "white-noise"])
def test_seeded_and_deterministic(kind):
    first = build_rail_excitation(ExcitationParams(kind=kind, seed=4), CAR, 6.0, T)
    again = build_rail_excitation(ExcitationParams(kind=kind, seed=4), CAR, 6.0, T)
    other = build_rail_excitation(ExcitationParams(kind=kind, seed=5), CAR, 6.0, T)
    assert first.yr.tobytes() == again.yr.tobytes() and first.yr_dot.tobytes() == again.yr_dot.tobytes()
    assert not np.allclose(first.yr, other.yr)


def test_profile_is_a_function_of_height_only():
    # the same rails whatever the speed or the duration of the ride
    params = ExcitationParams(joint_step_m=1e-4, seed=11)
    fast = build_rail_excitation(params, CAR, 6.0, T)
    slow = build_rail_excitation(params, CAR, 3.0, np.arange(20001) * 1e-3)  # and a longer travel
    assert np.allclose(fast.yr, slow.yr[:8001:2], rtol=0, atol=1e-15)
    assert np.allclose(fast.yr_dot, 2 * slow.yr_dot[:8001:2], rtol=0, atol=1e-12)


def test_profile_lower_shoe_meets_what_upper_met():
    # speed 4 m/s, shoes 4 m apart: the lower ones are exactly 1 s = 1000 steps behind
    rail = build_rail_excitation(ExcitationParams(joint_step_m=2e-4), CAR, 4.0, T)
    assert np.allclose(rail.yr[1000:, 2], rail.yr[:-1000, 0], rtol=0, atol=1e-15)
    assert np.allclose(rail.yr[1000:, 3], rail.yr[:-1000, 1], rtol=0, atol=1e-15)
    assert not np.allclose(rail.yr[:, 0], rail.yr[:, 1])  # two independent rails


def test_profile_velocity_is_the_derivative():
    fine_t = np.arange(40001) * 1e-4
    rail = build_rail_excitation(ExcitationParams(), CAR, 6.0, fine_t)
    centred = (rail.yr[2:] - rail.yr[:-2]) / 2e-4
    assert np.allclose(rail.yr_dot[1:-1], centred, rtol=0, atol=1e-3 * np.abs(rail.yr_dot).max())


def test_rail_joints_are_steps_every_joint_spacing():
    smooth = build_rail_excitation(ExcitationParams(), CAR, 6.0, T)
    jointed = build_rail_excitation(ExcitationParams(joint_step_m=2e-4), CAR, 6.0, T)
    z = CAR.upper_shoe_height_m + 6.0 * T
    offset = jointed.yr[:, 0] - smooth.yr[:, 0]
    # constant between joints (5, 10, 15, 20 m), changing by exactly +-0.2 mm across each
    for below, above in ((4.9, 5.1), (9.9, 10.1), (14.9, 15.1)):
        jump = offset[np.argmin(np.abs(z - above))] - offset[np.argmin(np.abs(z - below))]
        assert abs(jump) == pytest.approx(2e-4, rel=1e-9)
    assert np.ptp(offset[(z > 5.1) & (z < 9.9)]) < 1e-15


def test_profile_and_noise_statistics():
    long_t = np.arange(200001) * 1e-3
    noise = build_rail_excitation(ExcitationParams(kind="white-noise"), CAR, 6.0, long_t)
    assert noise.yr.std() == pytest.approx(6e-5, rel=1e-2)
    assert abs(np.corrcoef(noise.yr[:-1, 0], noise.yr[1:, 0])[0, 1]) < 0.01
    # the spline passes through the N(0, 0.06 mm) samples every 0.1 m: sample at those heights
    profile = build_rail_excitation(ExcitationParams(), CAR, 0.1 / 1e-3 / 100, long_t)  # 1 m/s
    at_samples = profile.yr[::100, 0]
    assert at_samples.std() == pytest.approx(6e-5, rel=0.05)


def test_sine_bump_impulse_shapes():
    sine = build_rail_excitation(ExcitationParams(kind="sine", amplitude_m=1e-4, wavelength_m=3.0), CAR, 6.0, T)
    z = CAR.upper_shoe_height_m + 6.0 * T
    assert np.allclose(sine.yr[:, 0], 1e-4 * np.sin(2 * math.pi * z / 3.0))
    bump = build_rail_excitation(ExcitationParams(kind="bump", sides="left", amplitude_m=2e-4,
                                                  bump_position_m=7.7, bump_length_m=0.6), CAR, 6.0, T)
    assert bump.yr[:, 0].max() == pytest.approx(2e-4, rel=1e-9)
    assert np.all(bump.yr[:, 1] == 0) and np.all(bump.yr[:, 3] == 0)
    assert np.argmax(bump.yr[:, 0]) == 1000  # the peak at rail height 8.0 m = 2.0 m + 6 m/s * 1 s
    impulse = build_rail_excitation(ExcitationParams(kind="impulse", amplitude_m=1e-4, bump_position_m=10.0),
                                    CAR, 6.0, T)
    assert np.count_nonzero(impulse.yr[:, 0]) <= 2


def test_file_profile(tmp_path):
    path = tmp_path / "rail.csv"
    heights = np.linspace(-3.0, 30.0, 331)
    rows = "\n".join(f"{z:.6f},{1e-4 * z / 30:.8e},{-2e-5:.8e}" for z in heights)
    path.write_text("height_m,left_m,right_m\n" + rows + "\n")
    params = ExcitationParams(kind="file", profile_file=str(path))
    rail = build_rail_excitation(params, CAR, 6.0, T)
    z_upper = CAR.upper_shoe_height_m + 6.0 * T
    assert np.allclose(rail.yr[:, 0], 1e-4 * z_upper / 30, atol=1e-12)
    assert np.allclose(rail.yr[:, 3], -2e-5) and np.allclose(rail.yr_dot[:, 0], 6.0 * 1e-4 / 30)
    message = r"covers heights -3 .. 30 m but the shoes travel over -2 .. 74 m; missing 30 .. 74 m"
    with pytest.raises(ValueError, match=message):
        build_rail_excitation(params, CAR, 6.0, np.arange(12001) * 1e-3)


@pytest.mark.parametrize("kwargs, message", [
    ({"kind": "gaussian"}, "kind must be one of profile, white-noise"),
    ({"sides": "top"}, "sides must be one of"),
    ({"roughness_std_m": -1e-5}, "roughness_std_m must be >= 0"),
    ({"profile_spacing_m": 0.0}, "profile_spacing_m must be > 0"),
    ({"seed": -1}, "seed must be >= 0"),
    ({"kind": "file"}, "needs profile_file"),
])
def test_bad_excitation_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ExcitationParams(**kwargs)


def test_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        build_rail_excitation(ExcitationParams(kind="file", profile_file=str(tmp_path / "x.csv")), CAR, 6.0, T)
    path = tmp_path / "bad.csv"
    path.write_text("height_m,left_m\n0,0\n1,0\n")
    with pytest.raises(ValueError, match="lacks column.*right_m"):
        build_rail_excitation(ExcitationParams(kind="file", profile_file=str(path)), CAR, 6.0, T)
    with pytest.raises(ValueError, match="speed_m_s must be > 0"):
        build_rail_excitation(ExcitationParams(), CAR, 0.0, T)
