"""The tangent's assembly layout (docs/fe.md, "Assembly"): element matrices added in
element order straight into the union pattern's int32-indexed data, ``constrain`` by a
per-pattern plan, PARDISO's gather by a mask; each against a straightforward reference."""

import numpy as np
import pytest
import scipy.sparse as sp

from shoefem.fe.solve import pattern as kernels
from shoefem.fe.solve.pattern import BlockPattern
from shoefem.fe.kernels.batches import assemble_body
from shoefem.fe.kernels.hexahedra import build_hex_geometry
from shoefem.fe.solve.pattern import constrain
from shoefem.fe.materials.models import LinearElastic, NeoHookean
from shoefem.fe.solve.system import Body, Dirichlet, MechanicalSystem
from shoefem.fe.solve.pattern import TangentPattern
from shoefem.fe.models.block import build_block_mesh
from shoefem.fe.solve.term import Term


class _Coupling(Term):
    """A residual term whose Jacobian couples the two bodies (entries outside the bodies'
    pattern, with duplicates): r = k P u, dr/du = k P, P a fixed sparse pattern."""

    def __init__(self, n, rows, cols, values):
        self.matrix = sp.coo_matrix((values, (rows, cols)), shape=(n, n))

    def evaluate(self, u, load_factor):
        return self.matrix @ u, self.matrix

    def commit(self, u, load_factor):
        pass


def _system(coupling=True):
    rubber = build_block_mesh((0.02, 0.02, 0.01), (3, 2, 2))
    steel = build_block_mesh((0.02, 0.02, 0.01), (2, 2, 1))
    bodies = [Body(name="rubber", mesh=rubber, material=NeoHookean(c10_pa=0.5e6, d1_per_pa=4e-8)),
              Body(name="steel", mesh=steel, material=LinearElastic())]
    conditions = [Dirichlet(body="rubber", boundary="bottom", component=i) for i in range(3)]
    conditions += [Dirichlet(body="steel", boundary="top", component=i, value_m=1e-4 * (i == 2)) for i in range(3)]
    system = MechanicalSystem(bodies, conditions)
    if coupling:
        rng = np.random.default_rng(11)
        rows = rng.integers(0, system.n_dofs, 60)
        cols = rng.integers(0, system.n_dofs, 60)
        rows[:10], cols[:10] = rows[10:20], cols[10:20]               # duplicates
        system.add_term(_Coupling(system.n_dofs, rows, cols, rng.standard_normal(60) * 1e6))
    return system


def _state(system, seed=2):
    return 1e-4 * np.random.default_rng(seed).standard_normal(system.n_dofs)


def _reference_tangent(system, u, load_factor=1.0):
    """scipy's COO -> CSR sum of every element matrix and term Jacobian."""
    _, matrices = system.internal_force(u, tangent=True)
    rows, cols, values = [], [], []
    for body, K in zip(system.bodies, matrices):
        nodes = system.geometry[body.name].nodes + system.node_offset[body.name]
        dofs = (3 * nodes[:, :, None] + np.arange(3)).reshape(-1, 24)
        rows.append(np.repeat(dofs, 24, axis=1).ravel())
        cols.append(np.tile(dofs, (1, 24)).ravel())
        values.append(K.ravel())
    for term in system.terms:
        jacobian = sp.coo_matrix(term.evaluate(u, load_factor)[1])
        rows.append(jacobian.row), cols.append(jacobian.col), values.append(jacobian.data)
    n = system.n_dofs
    return sp.coo_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n)).tocsr()


def _reference_constrain(matrix, fixed):
    """The sparse-product-free constrain as it was first written (a full copy, rows found
    by np.repeat), kept here as the reference."""
    K = sp.csr_matrix(matrix, copy=True)
    K.sort_indices()
    rows = np.repeat(np.arange(K.shape[0]), np.diff(K.indptr))
    on_diagonal = np.flatnonzero(K.indices == rows)
    diagonal = K.data[on_diagonal]
    scale = float(np.mean(np.abs(diagonal[~fixed]))) if np.any(~fixed) else 1.0
    K.data[fixed[rows] | fixed[K.indices]] = 0.0
    K.data[on_diagonal[fixed]] = scale
    return K


def test_the_tangent_is_the_sum_of_its_element_matrices_and_terms():
    """K of residual_and_tangent (streamed into the grown union pattern) equals scipy's sum
    of the kept element matrices and the term's Jacobian, to round-off, with the coupling
    entries that lie outside the bodies' pattern; R is the residual of residual()."""
    system = _system()
    u = _state(system)
    R, K = system.residual_and_tangent(u)
    reference = _reference_tangent(system, u)
    scale = abs(reference).max()
    assert abs(K - reference).max() <= 1e-14 * scale
    assert K.nnz == reference.nnz == system._union.nnz > system.pattern.nnz          # it grew
    np.testing.assert_allclose(R, system.residual(u), rtol=0, atol=1e-12 * np.abs(R).max())


def test_streamed_scatter_is_the_kept_matrices_scattered_at_once(monkeypatch):
    """The chunks handed to ``scatter`` (any chunk size and thread count) add up, in element
    order, to the very numbers of the kept (E, 24, 24) matrices added at once."""
    mesh = build_block_mesh((0.02, 0.02, 0.01), (4, 3, 3))
    geometry = build_hex_geometry(mesh)
    pattern = BlockPattern(geometry.nodes, mesh.nvertices)
    u = 1e-3 * np.random.default_rng(4).standard_normal((mesh.nvertices, 3))
    force, kept = assemble_body(geometry, u, mu=1e6, kappa=1e9, formulation="mixed", tangent=True)
    expected = pattern.assemble([kept]).data
    for threads, chunk in (("1", 5), ("2", 7), ("3", 4), ("2", 10_000)):
        monkeypatch.setenv("SHOEFEM_THREADS", threads)
        data, seen = np.zeros(pattern.nnz), []

        def scatter(elements, matrices):
            seen.append(elements.start)
            np.add.at(data, pattern.positions[0][576 * elements.start:576 * elements.stop], matrices.reshape(-1))

        streamed_force, none = assemble_body(geometry, u, mu=1e6, kappa=1e9, formulation="mixed", tangent=True,
                                             chunk=chunk, scatter=scatter)
        # in element order; as many chunks as a multiple of the threads, at most ``chunk``
        # long, their lengths differing by one at most (kernels._chunks)
        lengths = np.diff(seen + [geometry.n_elements])
        assert none is None and seen[0] == 0 and np.all(lengths > 0)
        assert len(seen) % int(threads) == 0 and len(seen) >= -(-geometry.n_elements // chunk)
        assert lengths.max() <= chunk and lengths.max() - lengths.min() <= 1
        np.testing.assert_array_equal(data, expected)
        np.testing.assert_array_equal(streamed_force, force)


def test_the_layout_is_int32_and_keeps_no_keys():
    system = _system()
    union = system._union
    for array in (*system.pattern.positions, system.pattern.indices, system.pattern.indptr,
                  *union.positions, union.indices, union.indptr):
        assert array.dtype == np.int32
    assert not union.indices.flags.writeable and not union.indptr.flags.writeable
    assert not hasattr(union, "_body_keys") and not hasattr(union, "_body_position")
    _, K = system.residual_and_tangent(_state(system))
    assert K.indices.dtype == K.indptr.dtype == np.int32


def test_a_grown_pattern_stays_put_and_keeps_the_element_positions():
    """A term entry outside the pattern grows it once; the next tangents share that pattern
    (PARDISO keeps its analysis) and still equal the reference."""
    system = _system()
    u = _state(system)
    _, first = system.residual_and_tangent(u)
    grown = system._union.nnz
    v = _state(system, seed=5)
    _, second = system.residual_and_tangent(v)
    assert system._union.nnz == grown
    np.testing.assert_array_equal(second.indices, first.indices)
    assert abs(second - _reference_tangent(system, v)).max() <= 1e-14 * abs(second).max()


def test_union_locates_entries_row_by_row():
    pattern = BlockPattern(build_hex_geometry(build_block_mesh((1.0, 1.0, 1.0), (2, 1, 1))).nodes, 12)
    union = TangentPattern(pattern)
    matrix = sp.csr_matrix((np.arange(pattern.nnz, dtype=float), pattern.indices, pattern.indptr))
    coo = matrix.tocoo()
    np.testing.assert_array_equal(union.locate(coo.row, coo.col), coo.data.astype(np.int64))
    assert union.locate([0, 35], [35, 0]).tolist() == [-1, -1]         # nodes 0 and 11 share no element


@pytest.mark.parametrize("coupling", [False, True])
def test_constrain_matches_the_reference(coupling):
    """constrain gives the reference's numbers on the system's tangents (the cached plan,
    shared index arrays), on a writable CSR copy, and after ``fixed`` changes."""
    system = _system(coupling)
    for seed in (1, 2):                                   # the second call reuses the plan
        _, K = system.residual_and_tangent(_state(system, seed))
        constrained = constrain(K, system.fixed)
        reference = _reference_constrain(K, system.fixed)
        np.testing.assert_array_equal(constrained.data, reference.data)
        np.testing.assert_array_equal(constrained.indices, reference.indices)
        assert np.shares_memory(constrained.indices, K.indices)   # only the data was copied
        assert np.array_equal(K.data, system.residual_and_tangent(_state(system, seed))[1].data)  # K untouched
    writable = sp.csr_matrix(K, copy=True)
    np.testing.assert_array_equal(constrain(writable, system.fixed).data, reference.data)
    other = system.fixed.copy()
    other[np.flatnonzero(~other)[:7]] = True
    np.testing.assert_array_equal(constrain(K, other).data, _reference_constrain(K, other).data)
    np.testing.assert_array_equal(constrain(K, system.fixed).data, reference.data)


def test_pardiso_gathers_the_upper_triangle_of_system_tangents():
    """Successive tangents of one pattern are analysed once and solved as SciPy solves them."""
    pytest.importorskip("pypardiso")
    from scipy.sparse.linalg import spsolve

    from shoefem.fe.solve.pardiso import PardisoSolver

    system = _system(coupling=False)
    solver = PardisoSolver()
    for seed in (1, 2, 3):
        _, K = system.residual_and_tangent(0.01 * _state(system, seed))     # positive definite
        A = constrain(K, system.fixed)
        rhs = np.random.default_rng(seed).standard_normal(system.n_dofs)
        rhs[system.fixed] = 0.0
        x = solver.solve(A, rhs)
        np.testing.assert_allclose(x, spsolve(A.tocsc(), rhs), rtol=1e-8, atol=1e-12 * np.abs(x).max())
    assert solver._pardiso.analyses == 1 and solver._pardiso.factorizations == 3


def test_too_large_a_pattern_is_refused(monkeypatch):
    """int32 positions: a pattern beyond kernels.INDEX_LIMIT entries raises a clear error
    (here with the limit lowered), at layout and when a term grows the pattern."""
    geometry = build_hex_geometry(build_block_mesh((1.0, 1.0, 1.0), (2, 2, 2)))
    nnz = BlockPattern(geometry.nodes, 27).nnz
    monkeypatch.setattr(kernels, "INDEX_LIMIT", nnz - 1)
    with pytest.raises(ValueError, match="sparsity pattern has .* entries; its int32 positions allow at most"):
        BlockPattern(geometry.nodes, 27)
    monkeypatch.setattr(kernels, "INDEX_LIMIT", nnz)
    union = TangentPattern(BlockPattern(geometry.nodes, 27))
    with pytest.raises(ValueError, match="tangent's sparsity pattern"):
        union.seed([0], [80])                                # one entry more than allowed


def test_array_pool_hands_out_only_arrays_no_one_holds():
    from shoefem.fe.solve.pattern import ArrayPool

    pool = ArrayPool(keep=3)
    first = pool.take(6, zero=True)
    second = pool.take(6, zero=True)
    assert first is not second                           # both held by the caller
    first[:] = 5.0
    address = first.ctypes.data
    held = sp.csr_matrix((first, np.arange(6) % 3, [0, 3, 6]), shape=(2, 3))   # a view of it
    del first
    third = pool.take(6, zero=True)
    assert third.ctypes.data != address                  # the matrix still holds it
    del held, third
    again = pool.take(6, zero=True)
    assert again.ctypes.data == address and not again.any()   # dropped: reused, zeroed
    assert pool.take(4, zero=False).size == 4
    small = ArrayPool(keep=1)                            # keeps only the newest array
    one = small.take(3, zero=True)
    two = small.take(3, zero=True)
    assert one is not two and len(small._arrays) == 1


def test_successive_tangents_are_independent_objects():
    """A tangent the engine keeps is never overwritten by the next assembly (the pools
    reuse only dropped arrays)."""
    system = _system()
    _, first = system.residual_and_tangent(_state(system, 1))
    constrained = constrain(first, system.fixed)
    kept, kept_constrained = first.data.copy(), constrained.data.copy()
    for seed in (2, 3, 4):
        _, K = system.residual_and_tangent(_state(system, seed))
        constrain(K, system.fixed)
    np.testing.assert_array_equal(first.data, kept)
    np.testing.assert_array_equal(constrained.data, kept_constrained)


def test_a_system_survives_pickling_with_its_tangent():
    """A pickled system (e.g. sent to a worker) assembles the same tangent."""
    import pickle

    system = _system()
    u = _state(system)
    _, K = system.residual_and_tangent(u)
    copy = pickle.loads(pickle.dumps(system))
    assert not copy._union.indices.flags.writeable
    _, again = copy.residual_and_tangent(u)
    np.testing.assert_array_equal(again.data, K.data)
    np.testing.assert_array_equal(constrain(again, copy.fixed).data, constrain(K, system.fixed).data)
