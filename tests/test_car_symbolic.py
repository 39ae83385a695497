"""The 8-DOF model derived symbolically from its energies (sympy), against the assembled
matrices of ``shoefem.dynamics.car`` and the energy-polarisation assembly of ``shoefem.dynamics.car_verification``;
and its natural frequencies against the spectrum of a free-vibration Newmark run."""

import dataclasses

import numpy as np
import pytest

from shoefem.dynamics.car import CarParams, build_car_matrices, compute_natural_frequencies
from shoefem.dynamics.car_verification import (build_matrices_from_energies, compute_frequencies_from_energies,
                                      compute_spectrum_peaks)

sp = pytest.importorskip("sympy")

PARAMETERS = [field.name for field in dataclasses.fields(CarParams)]


def _perturbed() -> CarParams:
    """Every parameter of the reference car changed (by 7-31%, heights shifted)."""
    reference = CarParams()
    changes = {}
    for i, name in enumerate(PARAMETERS):
        value = getattr(reference, name)
        changes[name] = value + 0.37 if value == 0.0 else value * (1.07 + 0.03 * (i % 9))
    return dataclasses.replace(reference, **changes)


@pytest.fixture(scope="module")
def symbolic():
    """M, C, K, Bk, Bc as sympy matrices of the parameter symbols, from Lagrange's equations."""
    p = {name: sp.Symbol(name) for name in PARAMETERS}
    q = sp.symbols("y1 th1 y2 th2 yd1 yd2 yd3 yd4")
    v = sp.symbols("y1d th1d y2d th2d yd1d yd2d yd3d yd4d")
    yr = sp.symbols("yr1:5")
    yrd = sp.symbols("yrd1:5")
    heights = [p["upper_shoe_height_m"]] * 2 + [p["lower_shoe_height_m"]] * 2

    def elongations(x, rail):
        y1, th1, y2, th2, *yd = x
        h1 = p["car_cg_height_m"]
        rows = []
        for z, name in ((p["bottom_rubber_height_m"], "bottom_rubber"), (p["top_rubber_height_m"], "top_rubber")):
            rows.append((name, (y2 + z * th2) - (y1 + (z - h1) * th1)))
        rows += [("shoe_spring", yd[j] - (y2 + heights[j] * th2)) for j in range(4)]
        rows += [("lining", rail[j] - yd[j]) for j in range(4)]
        return rows

    T = sp.Rational(1, 2) * (p["car_mass_kg"] * v[0]**2 + p["car_inertia_kg_m2"] * v[1]**2
                             + p["frame_mass_kg"] * v[2]**2 + p["frame_inertia_kg_m2"] * v[3]**2
                             + p["shoe_mass_kg"] * sum(x**2 for x in v[4:]))
    V = sp.Rational(1, 2) * sum(p[f"{name}_stiffness_n_per_m"] * d**2 for name, d in elongations(q, yr))
    D = sp.Rational(1, 2) * sum(p[f"{name}_damping_n_s_per_m"] * d**2 for name, d in elongations(v, yrd))
    # Lagrange: d/dt dT/dv + dD/dv + dV/dq = 0, all terms linear: read the coefficients off
    M = sp.hessian(T, v)
    C = sp.hessian(D, v)
    K = sp.hessian(V, q)
    Bk = -sp.Matrix([[sp.diff(V, qi, r) for r in yr] for qi in q])
    Bc = -sp.Matrix([[sp.diff(D, vi, r) for r in yrd] for vi in v])
    symbols = [p[name] for name in PARAMETERS]
    return {name: sp.lambdify(symbols, matrix, "numpy") for name, matrix in
            (("M", M), ("C", C), ("K", K), ("Bk", Bk), ("Bc", Bc))}


@pytest.mark.parametrize("car", [CarParams(), _perturbed()], ids=["reference", "perturbed"])
def test_symbolic_matrices_equal_the_assembled_ones(symbolic, car):
    values = [getattr(car, name) for name in PARAMETERS]
    assembled = build_car_matrices(car)
    for name in ("M", "C", "K", "Bk", "Bc"):
        exact = np.array(symbolic[name](*values), dtype=float)
        scale = np.abs(exact).max()
        np.testing.assert_allclose(getattr(assembled, name), exact, rtol=0, atol=1e-13 * scale, err_msg=name)
    from_energies = build_matrices_from_energies(car)
    for name, matrix in zip(("M", "C", "K"), from_energies):
        exact = np.array(symbolic[name](*values), dtype=float)
        np.testing.assert_allclose(matrix, exact, rtol=0, atol=1e-12 * np.abs(exact).max(), err_msg=name)


def test_perturbed_car_changes_every_parameter():
    reference, perturbed = CarParams(), _perturbed()
    assert all(getattr(reference, name) != getattr(perturbed, name) for name in PARAMETERS)


def test_a_wrong_assembly_is_caught(symbolic):
    # negative control: a sign error in one lever arm is far outside the round-off bound
    car = CarParams()
    values = [getattr(car, name) for name in PARAMETERS]
    exact = np.array(symbolic["K"](*values), dtype=float)
    wrong = build_car_matrices(dataclasses.replace(car, top_rubber_height_m=-car.top_rubber_height_m + 1e-3)).K
    assert np.abs(wrong - exact).max() > 1e-3 * np.abs(exact).max()


@pytest.mark.parametrize("car", [CarParams(), _perturbed()], ids=["reference", "perturbed"])
def test_energy_frequencies_equal_the_model_frequencies(car):
    np.testing.assert_allclose(compute_frequencies_from_energies(car), compute_natural_frequencies(car),
                               rtol=1e-10)


def _distinct(frequencies, resolution):
    groups = [[frequencies[0]]]
    for f in frequencies[1:]:
        if f - groups[-1][-1] < resolution:
            groups[-1].append(f)
        else:
            groups.append([f])
    return [float(np.mean(g)) for g in groups]


def test_free_vibration_spectrum_peaks_at_the_natural_frequencies():
    """Undamped free vibration from a seeded random start, 100 s at 0.2 ms (average
    acceleration: frequency error (w h)^2 / 12 < 1e-4, 0.002 Hz at 24 Hz): every peak of
    the Hann-windowed displacement spectrum lies within the frequency resolution 1/T of a
    natural frequency, and every distinct natural frequency has a peak."""
    car = CarParams()
    peaks = compute_spectrum_peaks(car, duration_s=100.0, time_step_s=2e-4)
    natural = compute_natural_frequencies(car)
    resolution = peaks.resolution_hz
    assert resolution == pytest.approx(0.01)
    expected = _distinct(natural, resolution)
    found = peaks.frequencies_hz
    assert len(expected) == 7 and len(found) == len(expected), (found, expected)   # one double mode
    for f in found:
        assert np.min(np.abs(natural - f)) <= resolution, f
    for f in expected:
        assert np.min(np.abs(found - f)) <= resolution, f
