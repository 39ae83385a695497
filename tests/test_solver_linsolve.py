"""The pluggable linear solvers agree on an elasticity tangent; bad choices are clear errors."""

import numpy as np
import pytest

from shoefem.fe.solve.linear_solvers import LINEAR_SOLVERS, make_linear_solver
from shoefem.fe.solve.krylov import rigid_body_modes
from shoefem.fe.solve.pattern import constrain as _constrain
from shoefem.fe.models.block import BlockParams, build_block_system


@pytest.fixture(scope="module")
def tangent():
    system = build_block_system(BlockParams(divisions=(6, 6, 3)))
    u = system.prescribed(0.3)
    _, K = system.residual_and_tangent(u, 0.3)
    rhs = np.random.default_rng(0).standard_normal(system.n_dofs)
    rhs[system.fixed] = 0.0
    return _constrain(K, system.fixed), rhs, system.coordinates


@pytest.mark.parametrize("name", [n for n in LINEAR_SOLVERS if n != "auto"])
def test_every_solver_solves_the_tangent(tangent, name):
    K, rhs, coordinates = tangent
    solver = make_linear_solver(name, n_dofs=K.shape[0], coordinates=coordinates, krylov_rtol=1e-10)
    for _ in range(2):  # the second call reuses factor / hierarchy
        x = solver.solve(K, rhs)
        assert np.linalg.norm(K @ x - rhs) < 1e-8 * np.linalg.norm(rhs)


def test_auto_picks_by_size(tangent):
    K, _, coordinates = tangent
    assert make_linear_solver("auto", n_dofs=1_000, coordinates=coordinates).name == "pardiso"
    assert make_linear_solver("auto", n_dofs=50_000, coordinates=coordinates).name == "pardiso-pcg"
    assert make_linear_solver("auto", n_dofs=50_000, coordinates=coordinates, contact=True).name == "pardiso"
    assert make_linear_solver("auto", n_dofs=500_000, coordinates=coordinates).name == "amg-cg"


def test_rigid_body_modes_are_in_the_null_space_of_the_free_tangent():
    system = build_block_system(BlockParams(divisions=(3, 3, 2)))
    _, K = system.residual_and_tangent(np.zeros(system.n_dofs), 0.0)
    modes = rigid_body_modes(system.coordinates)
    assert np.abs(K @ modes).max() < 1e-8 * abs(K).max() * np.abs(modes).max()


def test_bad_choices():
    with pytest.raises(ValueError, match="linear_solver"):
        make_linear_solver("cholesky", n_dofs=10)
    with pytest.raises(ValueError, match="coordinates"):
        make_linear_solver("amg-cg", n_dofs=10)


def _unsymmetric(K, seed=1):
    """K plus a random unsymmetric part on its own pattern (like the slip tangent)."""
    noise = K.copy()
    noise.data = np.random.default_rng(seed).uniform(-0.05, 0.05, K.nnz) * np.abs(K.data).max()
    return (K + noise.multiply(abs(K) > 0)).tocsr()


@pytest.mark.parametrize("name", ["auto", "pardiso", "pardiso-pcg", "scipy"])
def test_unsymmetric_tangents_get_an_lu(tangent, name):
    K, rhs, coordinates = tangent
    A = _unsymmetric(K)
    assert abs(A - A.T).max() > 1e-3 * abs(A).max()
    solver = make_linear_solver(name, n_dofs=A.shape[0], coordinates=coordinates, symmetric=False)
    assert solver.name in ("pardiso-unsymmetric", "scipy")
    x = solver.solve(A, rhs)
    assert np.linalg.norm(A @ x - rhs) < 1e-10 * np.linalg.norm(rhs)


def _slip_blocks(K, mu=0.3, seed=4):
    """K plus slip-tangent-like blocks mu k t n^T (t tangential, n normal, k the node's
    diagonal stiffness) on a tenth of the nodes: unsymmetric, local, of friction's size."""
    rng = np.random.default_rng(seed)
    nodes = rng.choice(K.shape[0] // 3, size=K.shape[0] // 30, replace=False)
    k = np.abs(K.diagonal()).reshape(-1, 3).max(axis=1)[nodes]
    t = np.array([1.0, 0.0, 0.0])
    n = np.array([0.0, 0.0, 1.0])
    rows = (3 * nodes[:, None, None] + np.arange(3)[None, :, None]) * np.ones((1, 1, 3), dtype=int)
    cols = (3 * nodes[:, None, None] + np.arange(3)[None, None, :]) * np.ones((1, 3, 1), dtype=int)
    blocks = mu * k[:, None, None] * np.outer(t, n)[None]
    import scipy.sparse as sp

    return (K + sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=K.shape)).tocsr()


@pytest.mark.parametrize("name", ["amg-cg", "amg-gmres"])
def test_unsymmetric_tangents_at_scale_get_amg_preconditioned_gmres(tangent, name):
    """GMRES with the AMG of the symmetric part solves the unsymmetric tangent to its
    tolerance (amg-cg, which needs symmetry, is replaced by it)."""
    K, rhs, coordinates = tangent
    A = _slip_blocks(K)
    assert abs(A - A.T).max() > 1e-2 * abs(K.diagonal()).max()
    solver = make_linear_solver(name, n_dofs=A.shape[0], coordinates=coordinates, symmetric=False)
    assert solver.name == "amg-gmres"
    x = solver.solve(A, rhs, rtol=1e-9)
    assert np.linalg.norm(A @ x - rhs) <= 1.01e-9 * np.linalg.norm(rhs)
    assert solver.iterations[-1] > 0


def test_pardiso_analyses_a_pattern_once():
    pytest.importorskip("pypardiso")
    from shoefem.fe.solve.pardiso import PardisoSolver

    system = build_block_system(BlockParams(divisions=(6, 6, 3)))
    _, K = system.residual_and_tangent(np.zeros(system.n_dofs), 0.0)
    K = _constrain(K, system.fixed)   # small-strain stiffness: positive definite
    rhs = np.random.default_rng(2).standard_normal(system.n_dofs)
    solver = PardisoSolver()
    for scale in (1.0, 2.0, 3.0):  # same pattern, new values: numerical factorisation only
        x = solver.solve(scale * K, rhs)
        assert np.linalg.norm(scale * K @ x - rhs) < 1e-10 * np.linalg.norm(rhs)
    assert (solver._pardiso.analyses, solver._pardiso.factorizations, solver._pardiso.mtype) == (1, 3, 2)
    smaller = K[:-3, :-3].tocsr()  # a new pattern is analysed afresh
    x = solver.solve(smaller, rhs[:-3])
    assert np.linalg.norm(smaller @ x - rhs[:-3]) < 1e-10 * np.linalg.norm(rhs)
    assert solver._pardiso.analyses == 2
    solver._pardiso.release()   # frees PARDISO's memory; the next solve analyses again
    x = solver.solve(K, rhs)
    assert np.linalg.norm(K @ x - rhs) < 1e-10 * np.linalg.norm(rhs)
    assert solver._pardiso.analyses == 3


def test_pardiso_leaves_the_prescribed_dofs_stored_zeros_out_of_its_analysis():
    """``constrain`` keeps the zeroed rows and columns of the prescribed DOFs stored; PARDISO
    analyses the pattern without them (less fill), and a later matrix with a value there
    is analysed afresh instead of being factorised on a pattern that misses it."""
    pytest.importorskip("pypardiso")
    import scipy.sparse as sp

    from shoefem.fe.solve.pardiso import _Pardiso

    system = build_block_system(BlockParams(divisions=(6, 6, 3)))
    _, K = system.residual_and_tangent(np.zeros(system.n_dofs), 0.0)
    K = _constrain(K, system.fixed).tocsr()
    rhs = np.random.default_rng(3).standard_normal(system.n_dofs)
    rows = np.repeat(np.arange(K.shape[0]), np.diff(K.indptr))
    fixed_entry = system.fixed[rows] | system.fixed[K.indices]
    stored_zeros = (K.data == 0.0) & fixed_entry & (K.indices != rows)
    assert stored_zeros.sum() > 0
    pardiso = _Pardiso(symmetric=True)
    pardiso.factorize(K)
    # what PARDISO holds: the upper triangle without the fixed rows' and columns' zeros
    assert pardiso._ja.size == np.count_nonzero((K.indices >= rows) & ~stored_zeros)
    x = pardiso.solve(rhs)
    assert np.linalg.norm(K @ x - rhs) < 1e-10 * np.linalg.norm(rhs)
    assert np.allclose(x[system.fixed], rhs[system.fixed] / K.diagonal()[system.fixed])
    # the same pattern with a coupling where a zero was left out: analysed again, solved right
    coupled = K.copy()
    first = np.flatnonzero(stored_zeros)[0]
    i, j = rows[first], K.indices[first]
    coupled.data[first] = 1e-3 * K.diagonal()[i]
    coupled.data[(coupled.indptr[j] + np.searchsorted(coupled.indices[coupled.indptr[j]:coupled.indptr[j + 1]], i))] \
        = coupled.data[first]
    assert coupled[i, j] == coupled[j, i] != 0.0
    pardiso.factorize(coupled)
    assert pardiso.analyses == 2
    x = pardiso.solve(rhs)
    assert np.linalg.norm(coupled @ x - rhs) < 1e-10 * np.linalg.norm(rhs)
    assert np.allclose(x, sp.linalg.spsolve(coupled.tocsc(), rhs), rtol=1e-9, atol=1e-14)


def test_pardiso_falls_back_to_ldlt_on_an_indefinite_tangent(tangent):
    pytest.importorskip("pypardiso")
    from shoefem.fe.solve.pardiso import PardisoSolver

    K, rhs, _ = tangent   # far from equilibrium (top face moved, interior not): indefinite
    assert np.linalg.eigvalsh(K.toarray()).min() < 0.0
    solver = PardisoSolver()
    x = solver.solve(K, rhs)
    assert solver._pardiso.mtype == -2
    assert np.linalg.norm(K @ x - rhs) < 1e-10 * np.linalg.norm(rhs)


def test_pardiso_reports_a_singular_matrix():
    pytest.importorskip("pypardiso")
    import scipy.sparse as sp

    from shoefem.fe.solve.linear import LinearSolveError
    from shoefem.fe.solve.pardiso import PardisoSolver

    empty_row = sp.csr_matrix(np.diag([1.0, 0.0, 2.0]))
    empty_row.eliminate_zeros()
    with pytest.raises(LinearSolveError, match="empty row"):
        PardisoSolver().solve(empty_row, np.ones(3))


@pytest.mark.parametrize("name", ["pardiso", "pardiso-pcg", "scipy"])
def test_the_same_matrix_object_reuses_its_factor(tangent, name):
    """A kept Newton tangent (modified Newton) passes the same object again: one substitution."""
    if name.startswith("pardiso"):
        pytest.importorskip("pypardiso")
    K, rhs, coordinates = tangent
    solver = make_linear_solver(name, n_dofs=K.shape[0], coordinates=coordinates, krylov_rtol=1e-10)
    for rhs_k in (rhs, 2.0 * rhs, -rhs):
        x = solver.solve(K, rhs_k)
        assert np.linalg.norm(K @ x - rhs_k) < 1e-8 * np.linalg.norm(rhs)
    copy = K.copy()   # an equal matrix in a new object counts as new
    copy.data *= 1.5
    x = solver.solve(copy, rhs)
    assert np.linalg.norm(copy @ x - rhs) < 1e-8 * np.linalg.norm(rhs)
    if name.startswith("pardiso"):
        expected = 1 if name == "pardiso-pcg" else 2   # pcg preconditions the new one with the old factor
        assert solver._pardiso.factorizations == expected
    else:
        assert solver._factored is copy


def test_openblas_runs_serially_inside_the_solvers():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from shoefem.threads import serial_openblas

    def openblas_threads():
        return [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["internal_api"] == "openblas"]

    before = openblas_threads()
    if not before:
        pytest.skip("NumPy is not linked to OpenBLAS here")
    with serial_openblas():
        assert openblas_threads() == [1] * len(before)
    assert openblas_threads() == before


def test_amg_cg_starts_from_the_projection_on_earlier_solutions():
    system = build_block_system(BlockParams(divisions=(12, 12, 6)))
    _, K = system.residual_and_tangent(np.zeros(system.n_dofs), 0.0)
    K = _constrain(K, system.fixed)
    rng = np.random.default_rng(5)
    first, second = (rng.standard_normal(system.n_dofs) * ~system.fixed for _ in range(2))
    solver, cold = (make_linear_solver("amg-cg", n_dofs=K.shape[0], coordinates=system.coordinates, krylov_rtol=1e-9)
                    for _ in range(2))
    cold.recycled = 0
    mixed = 2.0 * first - 0.5 * second   # in the span of the two kept solutions
    for s in (solver, cold):
        for rhs in (first, second, mixed):
            x = s.solve(K, rhs)
            assert np.linalg.norm(K @ x - rhs) < 1e-8 * np.linalg.norm(rhs)
    assert cold.iterations[-1] > 5
    assert solver.iterations[-1] <= 2
    assert len(solver._solutions) == 3 and not cold._solutions


def test_threaded_products_and_the_chebyshev_smoother():
    from shoefem.fe.solve.krylov import _Chebyshev, _RowBlocks

    system = build_block_system(BlockParams(divisions=(8, 8, 4)))
    _, K = system.residual_and_tangent(np.zeros(system.n_dofs), 0.0)
    K = _constrain(K, system.fixed)
    rng = np.random.default_rng(3)
    x = rng.standard_normal(K.shape[0])
    for threads in (1, 2, 3):
        assert np.allclose(_RowBlocks(K, threads) @ x, K @ x, rtol=1e-14, atol=0.0)
    assert np.shares_memory(_RowBlocks(K, 1).blocks[0].data, K.data)   # one thread: no copy
    smoother = _Chebyshev(K, threads=2)

    def apply(b, x0=None):
        out = np.zeros_like(b) if x0 is None else x0.copy()
        smoother(K, out, b)
        return out

    u, v = rng.standard_normal((2, K.shape[0]))
    assert u @ apply(v) == pytest.approx(v @ apply(u), rel=1e-10)   # symmetric: fit for CG
    # a smoother: one application removes most of a rough (random) error's energy
    # (0.13 of it is left on this block)
    exact = rng.standard_normal(K.shape[0])
    b = K @ exact
    error = apply(b) - exact
    assert error @ K @ error < 0.3 * (exact @ K @ exact)
    with pytest.raises(ValueError, match="positive diagonal"):
        _Chebyshev(-K)
