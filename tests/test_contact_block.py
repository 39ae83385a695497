"""The contact term inside a Newton solve: a small linear-elastic block (scikit-fem's
small-strain elasticity, standing in for the hyperelastic solver) pressed onto the rail
and slid along it."""

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg
from skfem import Basis, BilinearForm, ElementHex1, ElementVector, MeshHex, asm
from skfem.models.elasticity import lame_parameters, linear_elasticity

from shoefem.fe.contact.law import FRICTION_LAWS, OPEN, SLIP, STICK
from shoefem.fe.contact.params import ContactParams, ContactSettings
from shoefem.fe.contact.term import SurfaceContact
from shoefem.fe.contact.slaves import build_slaves
from shoefem.fe.contact.master import RigidMaster, build_meshed_master
from shoefem.fe.geometry.rail_face import PlaneSurface

FLAT = PlaneSurface(point_m=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0))
RUBBER_E_PA, STEEL_E_PA = 3.0e6, 210.0e9


def stiffness(mesh, youngs_pa, poisson):
    basis = Basis(mesh, ElementVector(ElementHex1()), intorder=2)
    form = BilinearForm(linear_elasticity(*lame_parameters(youngs_pa, poisson)))
    return asm(form, basis)


def rubber_block():
    mesh = MeshHex.init_tensor(np.linspace(-2e-3, 2e-3, 5), np.linspace(-2e-3, 2e-3, 5),
                               np.linspace(0.0, 2e-3, 3))
    return mesh.with_boundaries({"tread": lambda x: np.isclose(x[2], 0.0),
                                 "top": lambda x: np.isclose(x[2], 2e-3)})


def newton(matrix, term, u, free, tol_n=1e-10):
    """Solve K u + r_c(u) = 0 on ``free`` by Newton with a backtracking line search
    (needed where nodes switch between stick and slip); return u and the iterations."""
    def residual_at(v):
        contact_r, contact_j = term.evaluate(v, 0.0)
        return (matrix @ v + contact_r)[free], contact_j

    residual, contact_j = residual_at(u)
    for iteration in range(30):
        if np.abs(residual).max() <= tol_n:
            return u, iteration
        tangent = (matrix + contact_j).tocsr()[free][:, free]
        step = -scipy.sparse.linalg.spsolve(tangent.tocsc(), residual)
        size, start = 1.0, np.linalg.norm(residual)
        for _ in range(12):
            trial = u.copy()
            trial[free] += size * step
            trial_residual, trial_j = residual_at(trial)
            if np.linalg.norm(trial_residual) < (1.0 - 1e-4 * size) * start:
                break
            size /= 2.0
        u, residual, contact_j = trial, trial_residual, trial_j
    raise AssertionError("Newton did not converge")


def top_dofs(mesh):
    nodes = np.unique(mesh.facets[:, mesh.boundaries["top"]])
    return np.stack([3 * nodes, 3 * nodes + 1, 3 * nodes + 2], axis=1)


@pytest.mark.parametrize("law", FRICTION_LAWS)
def test_sliding_block_tangential_force_is_limited_to_mu_times_normal(law):
    mesh = rubber_block()
    matrix = stiffness(mesh, RUBBER_E_PA, 0.3)
    slaves = build_slaves(mesh)
    term = SurfaceContact(slaves=slaves, master=RigidMaster(surface=FLAT),
                          params=ContactParams(friction_coefficient=0.3), settings=ContactSettings(friction_law=law),
                          youngs_modulus_pa=RUBBER_E_PA, n_dofs=matrix.shape[0])
    top = top_dofs(mesh)
    free = np.setdiff1d(np.arange(matrix.shape[0]), top.ravel())
    u = np.zeros(matrix.shape[0])
    history = []
    for slide in [0.0, 1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 4e-5, 8e-5]:
        u[top[:, 2]] = -2e-5
        u[top[:, 1]] = slide
        u, iterations = newton(matrix, term, u, free)
        assert iterations <= 10          # quadratic convergence with the consistent tangent
        term.commit(u, 0.0)
        result = term.committed_result
        history.append((slide, result.normal_force_n, result.tangential_force_n[1],
                        np.bincount(result.state, minlength=3)))
    normal = history[-1][1]
    assert normal > 0.0
    # the press alone lets the outer nodes slip outwards (Poisson); a small slide keeps
    # the centre sticking and the total friction force below mu N
    _, first_n, first_t, first_states = history[1]
    assert first_states[STICK] > 0 and abs(first_t) < 0.3 * first_n
    slide, normal, tangential, states = history[-1]
    assert states[SLIP] == len(slaves.nodes)
    result = term.committed_result
    np.testing.assert_allclose(np.linalg.norm(result.tangential_traction_pa, axis=1),
                               0.3 * result.pressure_pa, rtol=1e-12)
    # the Poisson spreading turns a few node forces slightly away from the slide
    assert 0.999 * 0.3 * normal < -tangential <= 0.3 * normal
    forces = [-entry[2] for entry in history]
    assert all(b >= a - 1e-15 for a, b in zip(forces, forces[1:]))   # grows to the limit


def test_frictionless_symmetric_press_gives_symmetric_patch():
    mesh = rubber_block()
    matrix = stiffness(mesh, RUBBER_E_PA, 0.45)
    slaves = build_slaves(mesh)
    term = SurfaceContact(slaves=slaves, master=RigidMaster(surface=FLAT),
                          params=ContactParams(), youngs_modulus_pa=RUBBER_E_PA,
                          n_dofs=matrix.shape[0])
    top = top_dofs(mesh)
    free = np.setdiff1d(np.arange(matrix.shape[0]), top.ravel())
    u = np.zeros(matrix.shape[0])
    x, y = mesh.p[0, top[:, 2] // 3], mesh.p[1, top[:, 2] // 3]
    u[top[:, 2]] = -2e-5 * (1.0 - (x**2 + y**2) / 6e-6)          # a dome-shaped press
    u, _ = newton(matrix, term, u, free)
    result = term.compute_result(u, 0.0)
    assert OPEN in result.state and result.active_nodes >= 5
    pressure = dict(zip(map(tuple, np.round(slaves.coords_m[:, :2] * 1e6)), result.pressure_pa))
    for (px, py), value in pressure.items():
        for image in ((-px, py), (px, -py), (py, px)):
            assert pressure[image] == pytest.approx(value, rel=1e-9,
                                                    abs=1e-9 * result.peak_pressure_pa)
    assert result.patch_length_m == pytest.approx(result.patch_width_m)
    assert np.abs(result.total_force_n[:2]).max() < 1e-9 * result.normal_force_n


@pytest.mark.parametrize("law", FRICTION_LAWS)
@pytest.mark.parametrize("mu", [0.0, 0.4])
def test_steel_rail_and_rigid_rail_give_the_same_force(mu, law):
    lining = rubber_block()
    rail = MeshHex.init_tensor(np.linspace(-3e-3, 3e-3, 5), np.linspace(-3e-3, 3e-3, 7),
                               np.linspace(-2e-3, 0.0, 3))
    rail = rail.with_boundaries({"rail_face": lambda x: np.isclose(x[2], 0.0),
                                 "rail_base": lambda x: np.isclose(x[2], -2e-3)})
    k_lining = stiffness(lining, RUBBER_E_PA, 0.3)
    k_rail = stiffness(rail, STEEL_E_PA, 0.3)
    n_lining = k_lining.shape[0]
    slaves = build_slaves(lining)
    params = dict(params=ContactParams(friction_coefficient=mu), settings=ContactSettings(friction_law=law))
    top = top_dofs(lining)
    base_nodes = np.unique(rail.facets[:, rail.boundaries["rail_base"]])
    base = (n_lining + np.stack([3 * base_nodes + i for i in range(3)], axis=1)).ravel()
    forces = {}
    for name in ("rigid", "steel"):
        if name == "rigid":
            matrix = k_lining
            master = RigidMaster(surface=FLAT)
            fixed = top.ravel()
        else:
            matrix = scipy.sparse.block_diag([k_lining, k_rail]).tocsr()
            master = build_meshed_master(rail, FLAT, dof_offset=n_lining)
            fixed = np.concatenate([top.ravel(), base])
        term = SurfaceContact(slaves=slaves, master=master, **params,
                              youngs_modulus_pa=RUBBER_E_PA, n_dofs=matrix.shape[0])
        free = np.setdiff1d(np.arange(matrix.shape[0]), fixed)
        u = np.zeros(matrix.shape[0])
        for step in (0.1, 0.25, 0.5, 0.75, 1.0):
            u[top[:, 2]] = -2e-5 * step
            u[top[:, 1]] = 1e-5 * step
            u, _ = newton(matrix, term, u, free)
            term.commit(u, 0.0)
        forces[name] = term.committed_result.total_force_n
    # the steel is 7e4 times stiffer than the rubber: its compliance changes the force
    # by ~1e-5 of it
    np.testing.assert_allclose(forces["steel"], forces["rigid"], rtol=1e-4,
                               atol=1e-4 * np.abs(forces["rigid"]).max())
    assert not np.allclose(forces["steel"], forces["rigid"], rtol=1e-9, atol=0.0)


def test_slave_and_master_dofs_are_the_vector_basis_numbering():
    """The slaves' and the meshed master's DOFs (from skfem's ``Dofs`` alone) are those of
    ``Basis(mesh, ElementVector(ElementHex1()))``, which assembles the stiffness."""
    lining = rubber_block()
    slaves = build_slaves(lining, dof_offset=6)
    nodal = Basis(lining, ElementVector(ElementHex1())).nodal_dofs
    assert np.array_equal(slaves.dofs, nodal[:, slaves.nodes].T + 6)
    rail = MeshHex.init_tensor(np.linspace(-3e-3, 3e-3, 5), np.linspace(-3e-3, 3e-3, 7), np.linspace(-2e-3, 0.0, 3))
    rail = rail.with_boundaries({"rail_face": lambda x: np.isclose(x[2], 0.0)})
    master = build_meshed_master(rail, FLAT, dof_offset=100)
    face = np.unique(rail.facets[:, rail.boundaries["rail_face"]])
    assert np.array_equal(master.dofs, Basis(rail, ElementVector(ElementHex1())).nodal_dofs[:, face].T + 100)
