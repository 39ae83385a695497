"""The 8-DOF car model: Lagrange matrices, natural frequencies, parameter validation."""

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from shoefem.dynamics.car import SHOE_DOFS, CarParams, build_car_matrices, compute_modes, compute_natural_frequencies


def _potential_and_dissipation(params, q, yr):
    """V = 1/2 sum k delta^2 written straight from docs/car.md (independent of car.py)."""
    y1, t1, y2, t2, *yd = q
    p = params
    h1 = p.car_cg_height_m
    springs = [
        (p.bottom_rubber_stiffness_n_per_m,
         (y2 + p.bottom_rubber_height_m * t2) - (y1 + (p.bottom_rubber_height_m - h1) * t1)),
        (p.top_rubber_stiffness_n_per_m, (y2 + p.top_rubber_height_m * t2) - (y1 + (p.top_rubber_height_m - h1) * t1)),
    ]
    heights = [p.upper_shoe_height_m, p.upper_shoe_height_m, p.lower_shoe_height_m, p.lower_shoe_height_m]
    for j in range(4):
        springs.append((p.shoe_spring_stiffness_n_per_m, yd[j] - (y2 + heights[j] * t2)))
        springs.append((p.lining_stiffness_n_per_m, yr[j] - yd[j]))
    return 0.5 * sum(k * d * d for k, d in springs)


@pytest.fixture
def odd_car():
    # every parameter distinct from its neighbours, car centre off the frame's
    return CarParams(car_cg_height_m=0.3, top_rubber_height_m=1.1, bottom_rubber_height_m=-1.4,
                     lower_shoe_height_m=-2.2, upper_shoe_height_m=1.9, car_inertia_kg_m2=1400.0)


def test_stiffness_is_hessian_of_potential(odd_car):
    # Lagrange: K = d2V/dq2 and f = -d2V/dq dyr yr; central differences of V are exact for a quadratic
    mats = build_car_matrices(odd_car)
    rng = np.random.default_rng(1)
    q, yr = rng.normal(size=8) * 1e-3, rng.normal(size=4) * 1e-3
    eps = 1e-4
    basis = np.eye(12)

    def energy(x):
        return _potential_and_dissipation(odd_car, x[:8], x[8:])

    x0 = np.concatenate([q, yr])
    hessian = np.array([[(energy(x0 + eps * (a + b)) - energy(x0 + eps * (a - b)) - energy(x0 - eps * (a - b))
                          + energy(x0 - eps * (a + b))) / (4 * eps * eps) for b in basis] for a in basis])
    scale = np.abs(mats.K).max()
    assert np.allclose(mats.K, hessian[:8, :8], atol=1e-7 * scale)
    assert np.allclose(mats.Bk, -hessian[:8, 8:], atol=1e-7 * scale)


def test_damping_has_the_stiffness_pattern():
    # D = 1/2 sum c delta'^2 has the same elongations: with every c = k / 1000, C = K / 1000
    p = CarParams()
    dampers = [f.name for f in dataclasses.fields(p) if f.name.endswith("damping_n_s_per_m")]
    scaled = dataclasses.replace(p, **{name: getattr(p, name.replace("damping_n_s_per_m", "stiffness_n_per_m")) / 1000
                                       for name in dampers})
    mats = build_car_matrices(scaled)
    assert np.allclose(mats.C, mats.K / 1000, rtol=1e-14, atol=0)
    assert np.allclose(mats.Bc, mats.Bk / 1000, rtol=1e-14, atol=0)


@pytest.mark.parametrize("linear_lining", [True, False])
def test_matrices_symmetric_and_definite(odd_car, linear_lining):
    mats = build_car_matrices(odd_car, linear_lining=linear_lining)
    for name in ("M", "C", "K"):
        matrix = getattr(mats, name)
        assert np.array_equal(matrix, matrix.T), name
    assert np.all(np.linalg.eigvalsh(mats.M) > 0)
    assert np.all(np.linalg.eigvalsh(mats.C) > 0)  # every damper > 0 grounds every DOF
    eig_k = np.linalg.eigvalsh(mats.K)
    if linear_lining:
        assert eig_k.min() > 1e-9 * eig_k.max()
    else:
        # without the linings the whole car floats: exactly two rigid-body modes (y and theta)
        assert np.sum(np.abs(eig_k) < 1e-9 * eig_k.max()) == 2
        assert eig_k.min() > -1e-9 * eig_k.max()
    assert np.diag(mats.M).tolist() == [odd_car.car_mass_kg, odd_car.car_inertia_kg_m2, odd_car.frame_mass_kg,
                                        odd_car.frame_inertia_kg_m2] + [odd_car.shoe_mass_kg] * 4


def test_natural_frequencies_equal_independent_eigensolve(odd_car):
    mats = build_car_matrices(odd_car)
    # independent route: non-symmetric standard problem M^-1 K with a general (QR) eigen-solver
    omega2 = np.sort(np.linalg.eigvals(np.linalg.solve(mats.M, mats.K)).real)
    expected = np.sqrt(omega2) / (2 * math.pi)
    frequencies = compute_natural_frequencies(odd_car)
    assert frequencies.shape == (8,)
    assert np.all(np.diff(frequencies) >= 0)
    assert np.allclose(frequencies, expected, rtol=1e-10)


def test_mode_shapes_are_m_orthonormal_eigenvectors(odd_car):
    mats = build_car_matrices(odd_car)
    modes = compute_modes(odd_car)
    phi, omega2 = modes.shapes, (2 * math.pi * modes.frequencies_hz) ** 2
    assert np.allclose(phi.T @ mats.M @ phi, np.eye(8), atol=1e-12)
    assert np.allclose(mats.K @ phi, mats.M @ phi * omega2, rtol=0, atol=1e-8 * np.abs(mats.K).max())


def test_decoupled_shoe_mode_closed_form():
    # shoes 1 and 2 hang on the same frame point: yd1 = -yd2, all else still, is a mode
    # with omega^2 = (k_g + k_l) / m_d exactly
    p = CarParams()
    mats = build_car_matrices(p)
    phi = np.zeros(8)
    phi[SHOE_DOFS[0]], phi[SHOE_DOFS[1]] = 1.0, -1.0
    omega2 = (p.shoe_spring_stiffness_n_per_m + p.lining_stiffness_n_per_m) / p.shoe_mass_kg
    assert np.allclose(mats.K @ phi, omega2 * mats.M @ phi, rtol=1e-14)
    frequencies = compute_natural_frequencies(p)
    assert np.min(np.abs(frequencies - math.sqrt(omega2) / (2 * math.pi))) < 1e-9


def test_rigid_car_limit():
    # very stiff rubbers and shoe springs: car + frame + shoes move as one rigid body on the
    # four linings; lateral/rocking frequencies then follow from a 2-DOF closed form
    p = CarParams(bottom_rubber_stiffness_n_per_m=1e13, top_rubber_stiffness_n_per_m=1e13,
                  shoe_spring_stiffness_n_per_m=1e13, lower_shoe_height_m=-2.0, upper_shoe_height_m=2.0)
    mass = p.car_mass_kg + p.frame_mass_kg + 4 * p.shoe_mass_kg
    # about the frame centre (car centre at h1 = 0): J = J1 + J2 + 4 md z^2, k_theta = 4 k_l z^2
    inertia = p.car_inertia_kg_m2 + p.frame_inertia_kg_m2 + 4 * p.shoe_mass_kg * 4.0
    expected = sorted([math.sqrt(4 * p.lining_stiffness_n_per_m / mass),
                       math.sqrt(4 * p.lining_stiffness_n_per_m * 4.0 / inertia)])
    lowest = compute_natural_frequencies(p)[:2] * 2 * math.pi
    assert np.allclose(lowest, expected, rtol=1e-5)


@pytest.mark.parametrize("field, value, message", [
    ("car_mass_kg", 0.0, "car_mass_kg must be > 0, got 0.0"),
    ("frame_inertia_kg_m2", -5.0, "frame_inertia_kg_m2 must be > 0, got -5.0"),
    ("shoe_spring_stiffness_n_per_m", 0.0, "shoe_spring_stiffness_n_per_m must be > 0"),
    ("lining_damping_n_s_per_m", -1.0, "lining_damping_n_s_per_m must be >= 0, got -1.0"),
    ("car_cg_height_m", float("nan"), "car_cg_height_m must be a number, got NaN"),
    ("lower_shoe_height_m", 2.5, r"lower_shoe_height_m \(2.5\) must be below upper_shoe_height_m \(2.0\)"),
    ("top_rubber_height_m", -1.3, "must differ"),
])
def test_bad_car_parameters_are_named(field, value, message):
    with pytest.raises(ValueError, match=message):
        CarParams(**{field: value})


def test_zero_damping_allowed():
    p = CarParams(shoe_spring_damping_n_s_per_m=0.0)
    assert scipy.linalg.issymmetric(build_car_matrices(p).C)
