"""Independent computations of the 8-DOF car model: matrices from its energies, and
natural frequencies from the spectrum of a free-vibration Newmark run.

The first is an assembly independent of :func:`shoefem.dynamics.car.build_car_matrices`: the kinetic energy T,
the potential energy V and Rayleigh's dissipation function D of the model in
``docs/theory.md`` (the coordinates of :mod:`shoefem.dynamics.car`) are written term by term as
functions of the coordinates, and M, K, C are read off them as the Hessians of these
quadratic forms, by polarisation (exact for a quadratic form, up to round-off)::

    Q(q) = 1/2 q^T H q:   H_ii = 2 Q(e_i),   H_ij = Q(e_i + e_j) - Q(e_i) - Q(e_j)

with the rail held still (yr = 0). ``reproduce`` compares the natural frequencies of
these matrices, found by a different eigen-solver route (the eigenvalues of M^-1 K),
with :func:`shoefem.dynamics.car.compute_natural_frequencies` (the study's Table 2).

The second (:func:`compute_spectrum_peaks`) integrates the undamped model in time from a
seeded random start (average-acceleration Newmark, whose frequency error is about
(omega h)^2 / 12) and returns the peaks of the Hann-windowed displacement spectrum,
resolved to 1 / T: modes closer than that show as one peak.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from shoefem.dynamics.car import N_DOF, CarParams, build_car_matrices
from shoefem.validation import check_positive


def _elongations(params: CarParams, q, yr=(0.0, 0.0, 0.0, 0.0)) -> list[tuple[str, float]]:
    """(spring, elongation) of every spring-damper pair at the coordinates ``q``."""
    y1, th1, y2, th2, *yd = q
    h1 = params.car_cg_height_m
    z_b, z_s = params.bottom_rubber_height_m, params.top_rubber_height_m
    heights = (params.upper_shoe_height_m,) * 2 + (params.lower_shoe_height_m,) * 2
    out = [("bottom", (y2 + z_b * th2) - (y1 + (z_b - h1) * th1)),
           ("top", (y2 + z_s * th2) - (y1 + (z_s - h1) * th1))]
    out += [("shoe", yd[j] - (y2 + heights[j] * th2)) for j in range(4)]
    out += [("lining", yr[j] - yd[j]) for j in range(4)]
    return out


def _constants(params: CarParams, kind: str) -> dict[str, float]:
    suffix = "stiffness_n_per_m" if kind == "k" else "damping_n_s_per_m"
    return {name: getattr(params, f"{field}_{suffix}")
            for name, field in (("bottom", "bottom_rubber"), ("top", "top_rubber"),
                                ("shoe", "shoe_spring"), ("lining", "lining"))}


def kinetic_energy_j(params: CarParams, qdot) -> float:
    """T = 1/2 (m1 y1'^2 + J1 th1'^2 + m2 y2'^2 + J2 th2'^2 + sum md yd_j'^2), J."""
    y1, th1, y2, th2, *yd = qdot
    return 0.5 * (params.car_mass_kg * y1**2 + params.car_inertia_kg_m2 * th1**2
                  + params.frame_mass_kg * y2**2 + params.frame_inertia_kg_m2 * th2**2
                  + params.shoe_mass_kg * sum(v**2 for v in yd))


def potential_energy_j(params: CarParams, q, yr=(0.0, 0.0, 0.0, 0.0)) -> float:
    """V = 1/2 sum k delta^2 over the springs, J (rail displacements ``yr``, m)."""
    k = _constants(params, "k")
    return 0.5 * sum(k[name] * delta**2 for name, delta in _elongations(params, q, yr))


def dissipation_w(params: CarParams, qdot, yrdot=(0.0, 0.0, 0.0, 0.0)) -> float:
    """D = 1/2 sum c delta'^2 over the dampers, W (rail velocities ``yrdot``, m/s)."""
    c = _constants(params, "c")
    return 0.5 * sum(c[name] * rate**2 for name, rate in _elongations(params, qdot, yrdot))


def quadratic_form_matrix(form: Callable[[np.ndarray], float], n: int = N_DOF) -> np.ndarray:
    """The symmetric H of ``form(q) = 1/2 q^T H q``, by polarisation on unit vectors."""
    unit = np.eye(n)
    diagonal = np.array([form(unit[i]) for i in range(n)])
    H = np.diag(2.0 * diagonal)
    for i in range(n):
        for j in range(i + 1, n):
            H[i, j] = H[j, i] = form(unit[i] + unit[j]) - diagonal[i] - diagonal[j]
    return H


def build_matrices_from_energies(params: CarParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, K) of the linear lining model from T, D and V."""
    M = quadratic_form_matrix(lambda v: kinetic_energy_j(params, v))
    C = quadratic_form_matrix(lambda v: dissipation_w(params, v))
    K = quadratic_form_matrix(lambda q: potential_energy_j(params, q))
    return M, C, K


def compute_frequencies_from_energies(params: CarParams) -> np.ndarray:
    """Undamped natural frequencies (Hz, ascending) from the eigenvalues of M^-1 K of the
    energy-derived matrices (a general, non-symmetric eigen-solver)."""
    M, _, K = build_matrices_from_energies(params)
    omega2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    return np.sqrt(np.clip(omega2, 0.0, None)) / (2.0 * np.pi)


class SpectrumPeaks(NamedTuple):
    """Peaks of a free-vibration spectrum."""

    frequencies_hz: np.ndarray   #: peak frequencies, ascending, Hz
    resolution_hz: float         #: the bin spacing 1 / T, Hz


def compute_spectrum_peaks(params: CarParams, *, duration_s: float = 100.0, time_step_s: float = 2e-4,
                           seed: int = 7, max_frequency_hz: float = 40.0) -> SpectrumPeaks:
    """Peaks below ``max_frequency_hz`` of the summed, per-DOF normalised power spectrum
    of the undamped free vibration from a random start (seed ``seed``)."""
    import scipy.signal

    from shoefem.dynamics.newmark import integrate_linear

    duration, h = check_positive("duration_s", duration_s), check_positive("time_step_s", time_step_s)
    mats = build_car_matrices(params)
    steps = int(round(duration / h))
    scale = np.array([1e-3] * 4 + [1e-4] * 4)
    q0 = np.random.default_rng(seed).normal(size=N_DOF) * scale
    result = integrate_linear(mats.M, np.zeros_like(mats.M), mats.K, np.zeros((steps, N_DOF)), h, q0=q0)
    window = scipy.signal.windows.hann(steps)
    spectrum = np.abs(np.fft.rfft(result.q * window[:, None], axis=0))
    power = np.sum((spectrum / spectrum.max(axis=0)) ** 2, axis=1)   # every DOF counts alike
    frequency = np.fft.rfftfreq(steps, h)
    kept = frequency < max_frequency_hz      # prominence over the whole noisy tail costs seconds
    peaks, _ = scipy.signal.find_peaks(power[kept], prominence=1e-6 * power[kept].max())
    return SpectrumPeaks(frequency[kept][peaks], 1.0 / (steps * h))
