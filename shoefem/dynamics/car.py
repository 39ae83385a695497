"""The 8-DOF transverse vibration model of an elevator car (docs/car.md).

Coordinates ``q = [y1, theta1, y2, theta2, yd1, yd2, yd3, yd4]``: car (mass m1,
inertia J1, centre of mass at height h1), frame (m2, J2, the origin of heights) and
four shoe masses md (1 upper-left, 2 upper-right at z_u; 3 lower-left, 4 lower-right
at z_l). A point at height h above body i's centre moves laterally by y_i + h theta_i.

Every spring-damper pair has an elongation that is linear in q (and in the rail
displacements yr_j for the linings), ``delta = b . q (+ yr_j)``:

- bottom isolation rubber at z_b: delta_b = (y2 + z_b theta2) - (y1 + (z_b - h1) theta1)
- top (side) isolation rubber at z_s: delta_s likewise with z_s
- guide-shoe spring j:  delta_gj = yd_j - (y2 + z_j theta2)
- lining j:             delta_lj = yr_j - yd_j

With T = 1/2 q'^T M q', V = 1/2 sum k delta^2 and D = 1/2 sum c delta'^2, Lagrange's
equations give ``M q'' + C q' + K q = f(t)`` with M = diag(m1, J1, m2, J2, md x 4),
K = sum k b b^T, C = sum c b b^T and, on the shoe rows, f_j = k_l yr_j + c_l yr_j'.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np
import scipy.linalg

from shoefem.validation import check_finite, check_nonnegative, check_positive

DOF_NAMES = ("y1_m", "theta1_rad", "y2_m", "theta2_rad", "yd1_m", "yd2_m", "yd3_m", "yd4_m")
SHOE_DOFS = (4, 5, 6, 7)
N_DOF = 8


@dataclass(frozen=True, kw_only=True)
class CarParams:
    """Physical parameters of the car-frame-shoe model; defaults = the reference elevator.

    Heights in m are measured from the frame's centre of mass, upward (docs/car.md).

    Parameters
    ----------
    car_mass_kg, car_inertia_kg_m2, car_cg_height_m : float
        The car (m1, J1) and the height h1 of its centre of mass.
    frame_mass_kg, frame_inertia_kg_m2 : float
        The frame (m2, J2).
    shoe_mass_kg : float
        Each of the four guide shoes (md).
    upper_shoe_height_m, lower_shoe_height_m : float
        Heights z_u, z_l of the upper and lower shoe pairs.
    bottom_rubber_height_m, bottom_rubber_stiffness_n_per_m, bottom_rubber_damping_n_s_per_m : float
        Bottom isolation rubber between car and frame: height z_b, k_b, c_b.
    top_rubber_height_m, top_rubber_stiffness_n_per_m, top_rubber_damping_n_s_per_m : float
        Top (side) isolation rubber: height z_s, k_s, c_s.
    shoe_spring_stiffness_n_per_m, shoe_spring_damping_n_s_per_m : float
        Guide-shoe spring between shoe and frame, k_g and c_g.
    lining_stiffness_n_per_m, lining_damping_n_s_per_m : float
        Linear lining between rail and shoe, k_l and c_l (a ride's nonlinear roller pair
        replaces k_l).
    """

    SECTION: ClassVar[str] = "car"

    car_mass_kg: float = 1800.0
    car_inertia_kg_m2: float = 1500.0
    car_cg_height_m: float = 0.0
    frame_mass_kg: float = 800.0
    frame_inertia_kg_m2: float = 2500.0
    shoe_mass_kg: float = 8.0
    upper_shoe_height_m: float = 2.0
    lower_shoe_height_m: float = -2.0
    bottom_rubber_height_m: float = -1.3
    bottom_rubber_stiffness_n_per_m: float = 1.0e6
    bottom_rubber_damping_n_s_per_m: float = 2.0e3
    top_rubber_height_m: float = 1.3
    top_rubber_stiffness_n_per_m: float = 2.0e5
    top_rubber_damping_n_s_per_m: float = 1.0e3
    shoe_spring_stiffness_n_per_m: float = 8.0e4
    shoe_spring_damping_n_s_per_m: float = 500.0
    lining_stiffness_n_per_m: float = 1.0e5
    lining_damping_n_s_per_m: float = 100.0

    def __post_init__(self):
        for field in dataclasses.fields(self):
            name, value = field.name, getattr(self, field.name)
            if name.endswith(("_kg", "_kg_m2", "_stiffness_n_per_m")):
                check_positive(name, value)
            elif name.endswith("_damping_n_s_per_m"):
                check_nonnegative(name, value)
            else:
                check_finite(name, value)
        if self.lower_shoe_height_m >= self.upper_shoe_height_m:
            raise ValueError(f"lower_shoe_height_m ({self.lower_shoe_height_m!r}) must be below "
                             f"upper_shoe_height_m ({self.upper_shoe_height_m!r})")
        if self.bottom_rubber_height_m == self.top_rubber_height_m:
            raise ValueError("bottom_rubber_height_m and top_rubber_height_m must differ "
                             f"(both {self.top_rubber_height_m!r}): the car would be free to rotate")

    @property
    def shoe_heights_m(self) -> np.ndarray:
        """Heights z_j of shoes 1..4 (upper-left, upper-right, lower-left, lower-right), m."""
        z_u, z_l = self.upper_shoe_height_m, self.lower_shoe_height_m
        return np.array([z_u, z_u, z_l, z_l])

    @property
    def floor_row(self) -> np.ndarray:
        """Row vector c with a_floor = c . q'' (car floor centre at z_b), dimensionless / m."""
        row = np.zeros(N_DOF)
        row[0], row[1] = 1.0, self.bottom_rubber_height_m - self.car_cg_height_m
        return row


class CarMatrices(NamedTuple):
    """M, C, K (8 x 8) of ``M q'' + C q' + K q = Bk yr + Bc yr'`` and the input maps.

    ``Bk``/``Bc`` (8 x 4) map the rail displacements yr (m) and velocities yr' (m/s)
    of shoes 1..4 to generalised forces (N). Without the linear lining (nonlinear
    model), K and C lack the lining stiffness and Bk is zero.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Bk: np.ndarray
    Bc: np.ndarray


def _spring_rows(params: CarParams) -> list[tuple[float, float, np.ndarray]]:
    """(k, c, b) of the frame/shoe springs: elongation = b . q."""
    h1 = params.car_cg_height_m
    rows = []
    for z, k, c in ((params.bottom_rubber_height_m, params.bottom_rubber_stiffness_n_per_m,
                     params.bottom_rubber_damping_n_s_per_m),
                    (params.top_rubber_height_m, params.top_rubber_stiffness_n_per_m,
                     params.top_rubber_damping_n_s_per_m)):
        rows.append((k, c, np.array([-1.0, -(z - h1), 1.0, z, 0, 0, 0, 0])))
    for j, z in enumerate(params.shoe_heights_m):
        b = np.zeros(N_DOF)
        b[2], b[3], b[SHOE_DOFS[j]] = -1.0, -z, 1.0
        rows.append((params.shoe_spring_stiffness_n_per_m, params.shoe_spring_damping_n_s_per_m, b))
    return rows


def build_car_matrices(params: CarParams, *, linear_lining: bool = True,
                       lining_damping: bool = True) -> CarMatrices:
    """Assemble M, C, K and the rail-input maps from Lagrange's equations.

    Parameters
    ----------
    params
        The car model.
    linear_lining
        Include the linear lining stiffness k_l (N/m). ``False`` for the nonlinear
        roller pair, whose force the integrator adds itself.
    lining_damping
        Include the lining damping c_l (N s/m) in C and Bc.

    Examples
    --------
    >>> import numpy as np
    >>> from shoefem import CarParams, build_car_matrices
    >>> car = build_car_matrices(CarParams())
    >>> car.M.shape, car.Bk.shape, bool(np.allclose(car.K, car.K.T))    # 8 DOFs, 4 rail inputs
    ((8, 8), (8, 4), True)
    """
    M = np.diag([params.car_mass_kg, params.car_inertia_kg_m2, params.frame_mass_kg,
                 params.frame_inertia_kg_m2] + [params.shoe_mass_kg] * 4)
    K = np.zeros((N_DOF, N_DOF))
    C = np.zeros((N_DOF, N_DOF))
    for k, c, b in _spring_rows(params):
        K += k * np.outer(b, b)
        C += c * np.outer(b, b)
    P = np.zeros((N_DOF, 4))
    P[list(SHOE_DOFS), range(4)] = 1.0
    # lining elongation yr_j - yd_j: b = -e_j, with the yr_j part moved to the right-hand side
    k_l = params.lining_stiffness_n_per_m if linear_lining else 0.0
    c_l = params.lining_damping_n_s_per_m if lining_damping else 0.0
    K += k_l * P @ P.T
    C += c_l * P @ P.T
    return CarMatrices(M=M, C=C, K=K, Bk=k_l * P, Bc=c_l * P)


class Modes(NamedTuple):
    """Undamped modes: frequencies (Hz, ascending) and M-orthonormal shapes (columns)."""

    frequencies_hz: np.ndarray
    shapes: np.ndarray


def compute_modes(params: CarParams) -> Modes:
    """Natural frequencies and mode shapes from the eigenproblem K phi = w^2 M phi.

    Examples
    --------
    >>> from shoefem import CarParams, compute_modes
    >>> modes = compute_modes(CarParams(shoe_spring_stiffness_n_per_m=6.0e4))
    >>> [round(float(f), 1) for f in modes.frequencies_hz]     # Hz
    [1.1, 1.9, 4.6, 9.7, 22.5, 22.5, 22.6, 22.6]
    """
    mats = build_car_matrices(params)
    omega2, shapes = scipy.linalg.eigh(mats.K, mats.M)
    return Modes(np.sqrt(np.clip(omega2, 0.0, None)) / (2.0 * np.pi), shapes)


def compute_natural_frequencies(params: CarParams) -> np.ndarray:
    """Undamped natural frequencies (Hz), ascending."""
    return compute_modes(params).frequencies_hz
