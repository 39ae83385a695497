"""Pluggable sparse linear solvers for the Newton tangent K du = -R.

Three back ends behind one interface, ``solver.solve(matrix, rhs) -> x``:

* ``pardiso``: MKL PARDISO through pypardiso, Cholesky of the symmetric tangent (only its
  upper triangle is passed; LDL^T once a tangent is indefinite), the fastest direct solver here;
  its unsymmetric LU for the frictional contact tangent (``symmetric=False``). The
  symbolic analysis is kept while the sparsity pattern does not change.
* ``scipy``: SuperLU from SciPy, always available, the fallback.
* ``amg-cg``: conjugate gradients preconditioned by pyamg smoothed aggregation built with
  the six rigid-body modes of every node set as near-null space. The hierarchy is kept and
  reused while CG converges in few iterations, and rebuilt when it does not: the tangent
  changes little between Newton iterations and load steps.

* ``pardiso-pcg``: CG on the current tangent preconditioned by the PARDISO factor of an
  earlier tangent, refactorised when CG gets expensive.
* ``amg-gmres``: restarted GMRES on an unsymmetric tangent (frictional contact),
  preconditioned by the AMG hierarchy of its symmetric part (K + K^T) / 2, which holds
  the elastic bodies and the normal penalty; friction's unsymmetric stick/slip blocks
  are a small perturbation of it.

``make_linear_solver("auto", ...)`` picks pardiso below ``AUTO_REUSE_DOFS`` unknowns,
pardiso-pcg up to ``AUTO_KRYLOV_DOFS`` and amg-cg above (scipy when pypardiso is missing);
for an unsymmetric tangent PARDISO's LU up to ``AUTO_KRYLOV_DOFS`` and amg-gmres above;
for a contact tangent PARDISO (Cholesky or LU) at every size.
"""

from __future__ import annotations

import glob
import os
import site
import sys
import time
from typing import Protocol

import logging

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from shoefem.threads import serial_openblas  # noqa: F401  (re-exported: the FE solve's BLAS policy)

LINEAR_SOLVERS = ("auto", "pardiso", "pardiso-pcg", "scipy", "amg-cg", "amg-gmres")
LOG = logging.getLogger(__name__)
AUTO_KRYLOV_DOFS = 150_000
AUTO_REUSE_DOFS = 20_000
#: indefinite tangents in a row that ``PardisoSolver(indefinite="fail")`` reports before it
#: switches to LDL^T for good (the converged state itself is then indefinite)
INDEFINITE_FAILURES = 2


class LinearSolveError(RuntimeError):
    """The linear solver failed (singular matrix, Krylov method did not converge)."""


class IndefiniteTangentError(LinearSolveError):
    """A tangent that should be positive definite is not (``PardisoSolver`` with
    ``indefinite="fail"``): the load stepping cuts the increment back."""


class LinearSolver(Protocol):
    name: str
    #: True when a matrix passed again costs only a substitution (a kept factor)
    keeps_factor: bool

    def solve(self, matrix: sp.csr_matrix, rhs: np.ndarray, rtol: float | None = None) -> np.ndarray:
        """Solution x of matrix @ x = rhs (symmetric matrix); iterative solvers may stop at
        the relative residual ``rtol`` (direct solvers ignore it). The same matrix object
        passed again is taken as unchanged (a direct solver reuses its factor): pass a new
        object for new values, never a matrix modified in place."""


def _locate_mkl() -> None:
    """Point pypardiso at MKL directly: its own search walks all of sys.prefix (~1 s per call)."""
    if "PYPARDISO_MKL_RT" in os.environ:
        return
    for folder in (sys.prefix, site.USER_BASE or ""):
        found = sorted(glob.glob(os.path.join(folder, "lib", "libmkl_rt.so*")), key=len)
        if found:
            os.environ["PYPARDISO_MKL_RT"] = found[0]
            return


def _has_pardiso() -> bool:
    _locate_mkl()
    try:
        import pypardiso  # noqa: F401
    except ImportError:
        return False
    return True


#: PARDISO's inputs (1-based iparm positions): user-set (1), METIS ordering (2), no
#: refinement unless pivots were perturbed (8), pivot perturbation 1e-8 (10), no scaling
#: (11) or matching (13) (MKL's choices for symmetric matrices), solve with A itself
#: (12), Bunch-Kaufman pivoting of LDL^T (21), one-level parallel factorisation (24),
#: matrix checks off (27), double precision (28), 1-based indices (35). Measured on the
#: fine roller's contact tangent (benchmarks/linear_solvers_offline.py, RESULTS.md):
#: parallel nested dissection (2 = 3) and the two-level factorisation (24 = 1 or 10)
#: were no faster; minimum degree (2 = 0) needed 2.6x the flops; the single-precision
#: factor (28 = 1) broke down (NaN) on the nearly incompressible tangent, scaled or not.
_PARDISO_INPUTS = {1: 1, 2: 2, 8: 0, 10: 8, 11: 0, 12: 0, 13: 0, 21: 1, 24: 0, 25: 0, 27: 0, 28: 0, 35: 0}


class _Pardiso:
    """One MKL PARDISO instance (through pypardiso's ctypes binding) that keeps its
    symbolic analysis while the sparsity pattern stays the same.

    pypardiso's own ``solve``/``factorize`` redo the analysis (METIS reordering, a quarter
    of a factorisation of the 32 x 32 x 16 block's tangent) and re-convert, copy and hash
    the matrix at every call. Here a new pattern is analysed once (phase 11): the 1-based
    ``int32`` index arrays of the factorised part (the upper triangle of a symmetric
    matrix) and the positions of its entries in the full CSR data are kept, and every
    later matrix with the same pattern costs one gather (into the same array) and a
    numerical factorisation (phase 22). Read-only index arrays (the system's tangents share theirs) are compared by
    identity, not by value.

    ``symmetric=True`` tries Cholesky (mtype 2) first and falls back for good to the
    symmetric indefinite factorisation (mtype -2) at the first non-positive pivot (a
    tangent that is not positive definite); with ``indefinite="fail"`` it raises
    :class:`IndefiniteTangentError` instead, up to ``INDEFINITE_FAILURES`` times in a row
    (see :class:`PardisoSolver`). ``symmetric=False`` is the real unsymmetric LU (mtype 11).
    """

    def __init__(self, *, symmetric: bool, indefinite: str = "switch"):
        _locate_mkl()
        import pypardiso

        self.symmetric = symmetric
        self._binding = pypardiso.PyPardisoSolver(mtype=2 if symmetric else 11)
        # iparm(1) = 0 (pypardiso's) lets MKL fill in its defaults and ignores every other input.
        # The inputs are set here instead, MKL's defaults but for iparm(8) = 0: no iterative
        # refinement unless pivots were perturbed (MKL then does two steps itself). The
        # defaults refine twice, which took a substitution of the fine roller's contact tangent
        # from 0.11 s to 0.27 s for a residual of 2e-14 either way (docs/fe.md).
        for position, value in _PARDISO_INPUTS.items():
            self._binding.set_iparm(position, value)
        if not symmetric:
            # The frictional tangent is a stiffness matrix with a dominant diagonal and a small
            # unsymmetric part: MKL's own choices for unsymmetric matrices, scaling and weighted
            # matching, cost 22% of each LU (coarse steel-rail roller, mu 0.2: 264 -> 207 ms,
            # residual 4e-13 both), so _PARDISO_INPUTS keeps them off here too; only the pivot
            # perturbation is MKL's unsymmetric one, 1e-13.
            self._binding.set_iparm(10, 13)
        self._pattern = None              # (indptr, indices) of the analysed full matrix
        self._ia = self._ja = self._take = self._data = None
        self.analyses = self.factorizations = 0
        if indefinite not in ("switch", "fail"):
            raise ValueError(f"indefinite must be 'switch' or 'fail', got {indefinite!r}")
        self.indefinite = indefinite
        self.indefinite_failures = 0      # in a row, since the last positive definite tangent

    @property
    def mtype(self) -> int:
        return int(self._binding.mtype)

    def _call(self, phase: int, rhs: np.ndarray) -> np.ndarray:
        import ctypes

        binding = self._binding
        rhs = np.asfortranarray(rhs, dtype=np.float64)
        x = np.zeros_like(rhs)
        error = ctypes.c_int32(0)
        int_p, double_p = ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_double)
        binding._mkl_pardiso(
            binding.pt.ctypes.data_as(ctypes.POINTER(binding._pt_type[0])),
            ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
            ctypes.byref(ctypes.c_int32(binding.mtype)), ctypes.byref(ctypes.c_int32(phase)),
            ctypes.byref(ctypes.c_int32(self._ia.size - 1)), self._data.ctypes.data_as(double_p),
            self._ia.ctypes.data_as(int_p), self._ja.ctypes.data_as(int_p),
            binding.perm.ctypes.data_as(int_p), ctypes.byref(ctypes.c_int32(1)),
            binding.iparm.ctypes.data_as(int_p), ctypes.byref(ctypes.c_int32(0)),
            rhs.ctypes.data_as(double_p), x.ctypes.data_as(double_p), ctypes.byref(error))
        if error.value != 0:
            raise _PardisoError(binding.mtype, phase, error.value)
        return np.ascontiguousarray(x)

    def release(self) -> None:
        """Free PARDISO's analysis and factor (phase -1); the next factorisation analyses."""
        if self._pattern is not None:
            self._pattern = None
            self._call(-1, np.zeros(self._ia.size - 1))

    def __del__(self):
        try:
            self.release()
        except Exception:  # interpreter shutdown or a failed binding: nothing to free
            pass

    def _analyse(self, A: sp.csr_matrix) -> None:
        self.release()
        rows = np.repeat(np.arange(A.shape[0], dtype=np.int32), np.diff(A.indptr))
        # positions of the factorised part in the data (intp: np.take converts no index)
        take = np.flatnonzero(A.indices >= rows) if self.symmetric else slice(None)
        counts = np.bincount(rows[take], minlength=A.shape[0])
        del rows
        if np.any(counts == 0):
            raise LinearSolveError("the tangent has an empty row (singular)")
        # read-only index arrays (the system's tangents) cannot change: kept, not copied
        frozen = not (A.indptr.flags.writeable or A.indices.flags.writeable)
        self._pattern = (A.indptr, A.indices) if frozen else (A.indptr.copy(), A.indices.copy())
        self._take = take
        self._ia = np.concatenate([[1], 1 + np.cumsum(counts)]).astype(np.int32)
        self._ja = (A.indices[take] + 1).astype(np.int32)
        self._data = np.ascontiguousarray(A.data[take], dtype=np.float64)
        self._call(11, np.zeros(A.shape[0]))
        self.analyses += 1

    def _same_pattern(self, A: sp.csr_matrix) -> bool:
        return self._pattern is not None and same_pattern(self._pattern, A)

    def factorize(self, matrix: sp.csr_matrix) -> None:
        """Numerical factorisation of ``matrix`` (analysed first if its pattern is new)."""
        A = matrix.tocsr()
        if not A.has_sorted_indices:
            A = A.sorted_indices()
        if A.dtype != np.float64:
            A = A.astype(np.float64)
        if not self._same_pattern(A):
            self._analyse(A)
        elif isinstance(self._take, slice):
            np.copyto(self._data, A.data)             # in place: no fresh pages per tangent
        else:   # in place; "clip" spares take's temporary copy (the positions are in range)
            np.take(A.data, self._take, out=self._data, mode="clip")
        try:
            self._call(22, np.zeros(A.shape[0]))
        except _PardisoError as error:
            if not (error.code == -4 and self.mtype == 2):
                raise LinearSolveError(str(error)) from None
            if self.indefinite == "fail" and self.indefinite_failures < INDEFINITE_FAILURES:
                self.indefinite_failures += 1
                raise IndefiniteTangentError("the tangent is not positive definite (a non-positive pivot in "
                                             "PARDISO's Cholesky)") from None
            LOG.info("tangent not positive definite: PARDISO switches from Cholesky to LDL^T")
            self.release()
            self._binding.mtype = -2
            self.factorize(A)
            return
        self.factorizations += 1
        if self.mtype == 2:
            self.indefinite_failures = 0

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solution with the last factor (forward and back substitution)."""
        try:
            return self._call(33, rhs)
        except _PardisoError as error:
            raise LinearSolveError(str(error)) from None


class _PardisoError(Exception):
    def __init__(self, mtype, phase, code):
        hint = " (zero or negative pivot: singular tangent?)" if code == -4 else ""
        super().__init__(f"PARDISO (mtype {mtype}, phase {phase}) failed with error {code}{hint}")
        self.code = code


class PardisoSolver:
    """MKL PARDISO: Cholesky, or LDL^T once a tangent is not positive definite, or with
    ``symmetric=False`` the real unsymmetric LU (mtype 11, the frictional contact tangent);
    a factorisation per call, the symbolic analysis reused while the pattern is unchanged.

    ``indefinite="fail"`` (the roller's frictionless contact): a tangent that is not
    positive definite raises :class:`IndefiniteTangentError`, so that the load stepping
    cuts the increment back, instead of a Newton step along a direction of negative or
    near-zero curvature. On the coarse roller such a step moved one tread node by 21 mm
    (median 87 um) and raised the residual 218-fold at every step length down to 1/32;
    the increment then failed after 9 iterations (docs/fe.md). After
    ``INDEFINITE_FAILURES`` failures in a row (an indefinite converged state: the cut-back
    increment starts there) it factorises by LDL^T for good, as ``"switch"`` does at once.
    """

    def __init__(self, *, symmetric: bool = True, indefinite: str = "switch"):
        self._pardiso = _Pardiso(symmetric=symmetric, indefinite=indefinite)
        self._factored = None             # the matrix object of the current factor
        self.keeps_factor = True
        self.name = "pardiso" if symmetric else "pardiso-unsymmetric"
        self.seconds = 0.0

    def solve(self, matrix, rhs, rtol=None):
        start = time.perf_counter()
        try:
            if matrix is not self._factored:
                self._factored = None
                self._pardiso.factorize(matrix)
                self._factored = matrix
            x = self._pardiso.solve(rhs)
        finally:
            self.seconds += time.perf_counter() - start
        if not np.all(np.isfinite(x)):
            raise LinearSolveError("PARDISO returned a non-finite solution (singular tangent?)")
        return x


class ReusedFactorSolver:
    """CG on the current tangent, preconditioned by a PARDISO factorisation of an earlier one.

    The first call factorises (exact solve), and so does the same matrix object passed
    again (a kept tangent: one substitution). Later calls run CG with that factor as the
    preconditioner; after a CG solve that took longer than ``refactor_cost`` times the last
    factorisation, the next matrix is factorised afresh (and whenever CG fails). Between nearby Newton iterates and load steps the old
    factor is an excellent preconditioner, and a triangular solve costs a fraction of a
    factorisation.
    """

    name = "pardiso-pcg"
    keeps_factor = True

    def __init__(self, *, rtol: float = 1e-6, refactor_cost: float = 0.5, max_iterations: int = 40):
        self._pardiso = _Pardiso(symmetric=True)
        self._factored = None             # the matrix object of the current factor
        self._stale = False
        self.rtol = rtol
        self.refactor_cost = refactor_cost
        self._factor_seconds = 0.0
        self.max_iterations = max_iterations
        self.iterations: list[int] = []
        self.factorizations = 0
        self.seconds = 0.0

    def _factorize(self, matrix):
        start = time.perf_counter()
        self._factored = None
        self._pardiso.factorize(matrix)
        self._factored = matrix
        self.factorizations += 1
        self._factor_seconds = time.perf_counter() - start

    def _apply(self, vector):
        return self._pardiso.solve(vector)

    def solve(self, matrix, rhs, rtol=None):
        start = time.perf_counter()
        try:
            if matrix is self._factored:
                self.iterations.append(0)
                return self._checked(self._apply(rhs))
            if self._factored is None or self._stale:
                self._factorize(matrix)
                self._stale = False
                self.iterations.append(0)
                return self._checked(self._apply(rhs))
            counter = [0]

            def count(_):
                counter[0] += 1

            preconditioner = spla.LinearOperator(matrix.shape, matvec=self._apply, dtype=np.float64)
            krylov_start = time.perf_counter()
            x, info = spla.cg(matrix, rhs, rtol=self.rtol if rtol is None else max(rtol, self.rtol), atol=0.0,
                              maxiter=self.max_iterations, M=preconditioner, callback=count)
            if info != 0:
                self._factorize(matrix)
                x = self._apply(rhs)
            # refactorise once CG costs more than half a factorisation
            self._stale = time.perf_counter() - krylov_start > self.refactor_cost * self._factor_seconds
            self.iterations.append(counter[0])
            return self._checked(x)
        finally:
            self.seconds += time.perf_counter() - start

    @staticmethod
    def _checked(x):
        if not np.all(np.isfinite(x)):
            raise LinearSolveError("PARDISO returned a non-finite solution (singular tangent?)")
        return x


class ScipySolver:
    """SciPy SuperLU (``scipy.sparse.linalg.splu``), the fallback; the factor is kept for
    the same matrix object passed again."""

    name = "scipy"
    keeps_factor = True

    def __init__(self):
        self.seconds = 0.0
        self._factored = self._lu = None

    def solve(self, matrix, rhs, rtol=None):
        start = time.perf_counter()
        try:
            if matrix is not self._factored:
                self._factored = None
                try:
                    self._lu = spla.splu(sp.csc_matrix(matrix))
                except RuntimeError as error:  # "Factor is exactly singular"
                    raise LinearSolveError(f"SuperLU failed: {error}") from None
                self._factored = matrix
            x = self._lu.solve(np.asarray(rhs, dtype=np.float64))
        finally:
            self.seconds += time.perf_counter() - start
        if not np.all(np.isfinite(x)):
            raise LinearSolveError("SuperLU returned a non-finite solution (singular tangent?)")
        return x


def constrain(matrix: sp.spmatrix, fixed: np.ndarray) -> sp.csr_matrix:
    """A copy of ``matrix`` with the rows and columns of the ``fixed`` DOFs zeroed and the
    mean free diagonal on their diagonal (their increments are then zero).

    The sparsity pattern is kept (zeros stay stored, no entry is added): a tangent with
    an unchanged pattern keeps PARDISO's symbolic analysis. Every DOF's diagonal entry
    must be in the pattern (it is for element-assembled matrices).

    The positions to zero and the diagonal are found once per pattern and ``fixed`` set
    (:class:`_ConstrainPlan`); a CSR matrix whose index arrays are read-only (the system's
    tangents) shares them with its copy, and only its data is copied.
    """
    K = matrix if sp.isspmatrix_csr(matrix) else sp.csr_matrix(matrix)
    fixed = np.asarray(fixed, dtype=bool)
    shared = not (K.indices.flags.writeable or K.indptr.flags.writeable)
    if not shared or not K.has_sorted_indices:
        K = sp.csr_matrix(K, copy=True)
        K.sort_indices()
    plan = _ConstrainPlan.of(K, fixed)
    if shared:
        data = plan.pool.take(K.nnz, zero=False)
        np.copyto(data, K.data)
    else:
        data = K.data.copy()
    diagonal = data[plan.free_diagonal]
    scale = float(np.mean(np.abs(diagonal))) if diagonal.size else 1.0
    data[plan.zero] = 0.0
    data[plan.fixed_diagonal] = scale
    out = sp.csr_matrix((data, K.indices, K.indptr), shape=K.shape, copy=not shared)
    out.has_sorted_indices = True
    return out


def same_pattern(kept: tuple[np.ndarray, np.ndarray], A: sp.csr_matrix) -> bool:
    """Whether CSR ``A`` has the pattern ``kept`` = (indptr, indices): the same read-only
    arrays (no comparison needed), else equal values."""
    indptr, indices = kept
    if _same_frozen(indptr, A.indptr) and _same_frozen(indices, A.indices):
        return True
    return np.array_equal(indptr, A.indptr) and np.array_equal(indices, A.indices)


def _same_frozen(kept: np.ndarray, array: np.ndarray) -> bool:
    """Whether ``array`` is (a view of all of) the read-only array ``kept``: the same memory,
    shape and type, neither writeable. ``kept`` is held by the caller, so its memory cannot
    be reused by another array; SciPy's constructors return views of the arrays passed."""
    return (not kept.flags.writeable and not array.flags.writeable and kept.shape == array.shape
            and kept.dtype == array.dtype and kept.ctypes.data == array.ctypes.data
            and kept.strides == array.strides)


class _ConstrainPlan:
    """Where :func:`constrain` writes in the data of one CSR pattern for one ``fixed`` set:
    the entries in a fixed row or column, the fixed and the free diagonal (int32)."""

    _last: tuple | None = None      # (indptr, indices, fixed, plan) of the last read-only pattern

    def __init__(self, K: sp.csr_matrix, fixed: np.ndarray):
        rows = np.repeat(np.arange(K.shape[0], dtype=np.int32), np.diff(K.indptr))
        on_diagonal = np.flatnonzero(K.indices == rows)
        if on_diagonal.size != K.shape[0]:
            raise ValueError("constrain needs every diagonal entry in the sparsity pattern")
        index = np.int32 if K.nnz < 2 ** 31 else np.int64
        self.zero = np.flatnonzero(fixed[rows] | fixed[K.indices]).astype(index)
        self.fixed_diagonal = on_diagonal[fixed].astype(index)
        self.free_diagonal = on_diagonal[~fixed].astype(index)
        from shoefem.fe.kernels import ArrayPool

        self.pool = ArrayPool(keep=2)   # the constrained copies' data, reused once dropped

    @classmethod
    def of(cls, K: sp.csr_matrix, fixed: np.ndarray) -> "_ConstrainPlan":
        """The plan of ``K``'s pattern, reused while the (read-only) index arrays and ``fixed``
        are the same objects and values as last time."""
        last = cls._last
        if (last is not None and _same_frozen(last[0], K.indptr) and _same_frozen(last[1], K.indices)
                and np.array_equal(last[2], fixed)):
            return last[3]
        plan = cls(K, fixed)
        if not (K.indices.flags.writeable or K.indptr.flags.writeable):
            cls._last = (K.indptr, K.indices, fixed.copy(), plan)
        return plan


def rigid_body_modes(coordinates: np.ndarray) -> np.ndarray:
    """The six rigid-body modes (3 N, 6) of nodes at ``coordinates`` (N, 3), DOF 3 n + i."""
    x = coordinates - coordinates.mean(axis=0)
    n = x.shape[0]
    modes = np.zeros((n, 3, 6))
    modes[:, 0, 0] = modes[:, 1, 1] = modes[:, 2, 2] = 1.0
    modes[:, 0, 3], modes[:, 1, 3] = -x[:, 1], x[:, 0]
    modes[:, 1, 4], modes[:, 2, 4] = -x[:, 2], x[:, 1]
    modes[:, 0, 5], modes[:, 2, 5] = x[:, 2], -x[:, 0]
    return modes.reshape(3 * n, 6)


class _RowBlocks:
    """A CSR matrix cut into row blocks whose products run in parallel threads (SciPy's
    CSR product releases the GIL: the 40 x 40 x 14 tangent 7.8 ms on one thread, 3.5 ms
    on two). The blocks are copies (SciPy copies a small slice of a large array); one
    thread keeps the matrix itself, so Dask workers (one thread each) copy nothing."""

    def __init__(self, matrix: sp.csr_matrix, threads: int):
        A = sp.csr_matrix(matrix)
        n = A.shape[0]
        cuts = [0] + [n * i // threads for i in range(1, threads)] + [n]
        self.blocks = [A] if threads <= 1 else [A[a:b] for a, b in zip(cuts[:-1], cuts[1:]) if b > a]
        self.shape = A.shape

    def __matmul__(self, x):
        if len(self.blocks) == 1:
            return self.blocks[0] @ x
        from shoefem.fe.kernels import thread_pool

        return np.concatenate(list(thread_pool(len(self.blocks)).map(lambda block: block @ x, self.blocks)))


class _Chebyshev:
    """Chebyshev polynomial smoother on D^-1 A (D the diagonal), degree ``degree``, aimed at
    the eigenvalues in [lambda_max / ratio, lambda_max], lambda_max 1.1 times a Lanczos
    estimate of the largest eigenvalue; the same polynomial before and after
    keeps the V-cycle symmetric. Its products run on threads (:class:`_RowBlocks`): on eight
    Newton tangents of the 40 x 40 x 14 mixed block (2 threads, idle machine) degree 3 took
    6.7 s of CG with 86 iterations in all against 13.0 s and 111 for two block Gauss-Seidel
    sweeps each side (V-cycle 0.067 s against 0.105 s); degree 2 8.9 s, degree 4 6.8 s."""

    def __init__(self, matrix: sp.csr_matrix, *, degree: int = 3, ratio: float = 30.0, threads: int = 1):
        A = sp.csr_matrix(matrix)
        diagonal = A.diagonal()
        if np.any(diagonal <= 0.0):
            raise ValueError("Chebyshev smoothing needs a positive diagonal")
        self.inverse_diagonal = 1.0 / diagonal
        self.product = _RowBlocks(A, threads)
        root = np.sqrt(self.inverse_diagonal)
        scaled = spla.LinearOperator(A.shape, matvec=lambda v: root * (self.product @ (root * v)), dtype=np.float64)
        largest = float(spla.eigsh(scaled, k=1, which="LA", tol=1e-2, maxiter=200, return_eigenvectors=False)[0])
        upper = 1.1 * largest
        lower = upper / ratio
        self.theta, self.delta, self.degree = 0.5 * (upper + lower), 0.5 * (upper - lower), degree

    def __call__(self, A, x, b):
        """One application, x updated in place (PyAMG's smoother interface)."""
        residual = b - self.product @ x
        step = self.inverse_diagonal * residual / self.theta
        x += step
        rho_old = self.delta / self.theta
        for _ in range(self.degree - 1):
            residual -= self.product @ step
            rho = 1.0 / (2.0 * self.theta / self.delta - rho_old)
            step = rho * rho_old * step + (2.0 * rho / self.delta) * (self.inverse_diagonal * residual)
            x += step
            rho_old = rho


class AmgCgSolver:
    """CG preconditioned by smoothed-aggregation AMG with rigid-body near-null space.

    Parameters
    ----------
    coordinates : ndarray (N, 3)
        Current node coordinates, m (for the rigid-body modes).
    rtol : float
        Relative residual tolerance of CG.
    rebuild_iterations : int
        Rebuild the hierarchy when CG needed more iterations than this.
    max_iterations : int
        CG gives up (error) after this many iterations.
    recycled : int
        CG starts from the Galerkin projection of the solution onto the last ``recycled``
        solutions (0: from zero). The Newton corrections of successive load steps are
        alike, so the projection already solves much of the first system of a step.
    """

    name = "amg-cg"
    keeps_factor = False

    def __init__(self, coordinates: np.ndarray, *, rtol: float = 1e-6, rebuild_iterations: int = 40,
                 max_iterations: int = 2000, recycled: int = 8):
        self.recycled = recycled
        self._solutions: list[np.ndarray] = []
        self.modes = rigid_body_modes(np.asarray(coordinates, dtype=float))
        self.rtol = rtol
        self.rebuild_iterations = rebuild_iterations
        self.max_iterations = max_iterations
        self._hierarchy = None
        self.iterations: list[int] = []
        self.seconds = 0.0

    def _build(self, matrix):
        import pyamg

        start = time.perf_counter()
        bsr = sp.bsr_matrix(matrix, blocksize=(3, 3))
        self._hierarchy = pyamg.smoothed_aggregation_solver(
            bsr, B=self.modes, symmetry="symmetric", strength=("symmetric", {"theta": 0.0}),
            smooth=("jacobi", {"omega": 4.0 / 3.0, "degree": 1}), max_coarse=500, coarse_solver="splu",
            # coarse levels: two forward sweeps before, two backward after (the V-cycle stays
            # symmetric, CG needs that). On eight Newton tangents of the 40 x 40 x 14 mixed
            # block (idle machine, all levels) this took 14.5 s with 7-33 CG iterations per
            # solve, one sweep each side 17.9 s (12-54), three 15.8 s, two symmetric 21.1 s
            presmoother=("block_gauss_seidel", {"sweep": "forward", "iterations": 2}),
            postsmoother=("block_gauss_seidel", {"sweep": "backward", "iterations": 2}))
        from shoefem.threads import kernel_threads

        fine, threads = self._hierarchy.levels[0], kernel_threads()
        try:   # the fine level, where nearly all the work is: threaded Chebyshev
            fine.presmoother = fine.postsmoother = _Chebyshev(fine.A.tocsr(), threads=threads)
        except (ValueError, spla.ArpackNoConvergence) as error:
            LOG.info("AMG keeps Gauss-Seidel on the fine level (%s)", error)
        LOG.debug("AMG hierarchy %s built in %.1f s", [level.A.shape[0] for level in self._hierarchy.levels],
                  time.perf_counter() - start)

    def solve(self, matrix, rhs, rtol=None):
        start = time.perf_counter()
        rtol = self.rtol if rtol is None else max(rtol, self.rtol)
        if self._hierarchy is None:
            self._build(matrix)
        x, count = self._cg(matrix, rhs, rtol, x0=self._galerkin_start(matrix, rhs))
        if count > self.rebuild_iterations:
            self._build(matrix)
            x, more = self._cg(matrix, rhs, rtol, x0=x)
            count += more
        if self.recycled:
            self._solutions = (self._solutions + [x])[-self.recycled:]
        self.iterations.append(count)
        LOG.debug("AMG-CG: %d iterations to rtol %.1e, %.1f s", count, rtol, time.perf_counter() - start)
        self.seconds += time.perf_counter() - start
        return x

    def _galerkin_start(self, matrix, rhs):
        """x0 = W (W^T A W)^-1 W^T b on an orthonormal basis W of the kept solutions: the
        best start in that span in the energy norm; None (start from zero) without kept
        solutions or when x0 would leave a larger residual than zero."""
        if not self._solutions:
            return None
        basis, triangle = np.linalg.qr(np.column_stack(self._solutions))
        keep = np.abs(np.diag(triangle)) > 1e-10 * np.abs(np.diag(triangle)).max()
        basis = basis[:, keep]
        image = matrix @ basis
        reduced = basis.T @ image
        try:
            coefficients = np.linalg.solve(0.5 * (reduced + reduced.T), basis.T @ rhs)
        except np.linalg.LinAlgError:
            return None
        if np.linalg.norm(rhs - image @ coefficients) >= np.linalg.norm(rhs):
            return None
        return basis @ coefficients

    def _cg(self, matrix, rhs, rtol, x0=None):
        """The preconditioned Krylov solve (CG here; GMRES in :class:`AmgGmresSolver`)."""
        counter = [0]

        def count(_):
            counter[0] += 1

        from shoefem.threads import kernel_threads

        preconditioner = self._hierarchy.aspreconditioner(cycle="V")
        product = _RowBlocks(matrix, kernel_threads())
        operator = spla.LinearOperator(matrix.shape, matvec=lambda v: product @ v, dtype=np.float64)
        atol = rtol * float(np.linalg.norm(rhs))  # relative to rhs also when restarting from x0
        x, info = self._krylov(operator, rhs, x0=x0, atol=atol, M=preconditioner, callback=count)
        if info != 0 or not np.all(np.isfinite(x)):
            raise LinearSolveError(f"AMG-preconditioned {self.method} did not converge in {counter[0]} iterations")
        return x, counter[0]

    method = "CG"

    def _krylov(self, operator, rhs, **options):
        return spla.cg(operator, rhs, rtol=0.0, maxiter=self.max_iterations, **options)


class AmgGmresSolver(AmgCgSolver):
    """Restarted GMRES preconditioned by the smoothed-aggregation AMG of the symmetric
    part (K + K^T) / 2 of an unsymmetric tangent (same parameters as :class:`AmgCgSolver`;
    ``restart`` is GMRES's Krylov dimension between restarts)."""

    name = "amg-gmres"

    def __init__(self, coordinates: np.ndarray, *, restart: int = 60, **options):
        super().__init__(coordinates, recycled=0, **options)
        self.restart = restart

    def _build(self, matrix):
        A = sp.csr_matrix(matrix)
        super()._build(0.5 * (A + A.T).tocsr())

    method = "GMRES"

    def _krylov(self, operator, rhs, **options):
        return spla.gmres(operator, rhs, rtol=0.0, restart=self.restart, callback_type="pr_norm",
                          maxiter=max(1, self.max_iterations // self.restart), **options)


def make_linear_solver(name: str = "auto", *, n_dofs: int, coordinates: np.ndarray | None = None,
                       krylov_rtol: float = 1e-6, symmetric: bool = True, contact: bool = False) -> LinearSolver:
    """The linear solver called ``name`` (one of :data:`LINEAR_SOLVERS`).

    ``auto`` takes pardiso (scipy when pypardiso is missing) below ``AUTO_REUSE_DOFS``
    unknowns, pardiso-pcg up to ``AUTO_KRYLOV_DOFS`` and amg-cg above; ``coordinates``
    (N, 3) are needed by amg-cg. With ``contact`` (the roller's tangent: penalty contact
    on a nearly incompressible lining) ``auto`` factorises afresh at every size: on saved
    contact tangents of the fine roller (111,843 unknowns) CG preconditioned by the factor
    of the previous Newton iteration's tangent needed 120-210 iterations to 1e-10, and
    AMG-CG 109 iterations to 1e-3 and 883 to 1e-8 at 0.28 s each, against 3 s for a
    factorisation; at the study preset (524,799) a factorisation took 49 s and 4.3 GB
    (docs/fe.md, benchmarks/RESULTS.md). With ``contact`` PARDISO reports an indefinite
    tangent (:class:`IndefiniteTangentError`, the increment is cut back) instead of
    switching to LDL^T at once.

    ``symmetric=False`` (frictional contact) asks for a solver of unsymmetric matrices:
    ``auto`` gives PARDISO's unsymmetric LU (SuperLU without pypardiso) up to
    ``AUTO_KRYLOV_DOFS`` unknowns, and with ``contact`` at every size, and amg-gmres
    above, ``pardiso`` that LU, ``scipy`` SuperLU; ``amg-cg`` becomes amg-gmres, and
    ``pardiso-pcg`` (CG needs a symmetric tangent) becomes the LU, with a warning.
    """
    if name not in LINEAR_SOLVERS:
        raise ValueError(f"linear_solver must be one of {', '.join(LINEAR_SOLVERS)}, got {name!r}")
    if not symmetric:
        if name == "pardiso-pcg":
            LOG.warning("linear_solver 'pardiso-pcg' needs a symmetric tangent; the unsymmetric (frictional) "
                        "tangent is factorised by PARDISO's LU instead")
            name = "pardiso"
        if name == "amg-cg" or (name == "auto" and n_dofs > AUTO_KRYLOV_DOFS and coordinates is not None
                                and not (contact and _has_pardiso())):
            name = "amg-gmres"
        if name == "amg-gmres":
            if coordinates is None:
                raise ValueError("linear_solver 'amg-gmres' needs the node coordinates (rigid-body modes)")
            return AmgGmresSolver(coordinates, rtol=krylov_rtol)
        if name == "scipy" or (name == "auto" and not _has_pardiso()):
            return ScipySolver()
        if not _has_pardiso():
            raise ValueError("linear_solver 'pardiso' needs pypardiso, which is not installed")
        return PardisoSolver(symmetric=False)
    if name == "amg-gmres":
        if coordinates is None:
            raise ValueError("linear_solver 'amg-gmres' needs the node coordinates (rigid-body modes)")
        return AmgGmresSolver(coordinates, rtol=krylov_rtol)
    if name == "auto":
        if contact and _has_pardiso():
            name = "pardiso"
        elif n_dofs > AUTO_KRYLOV_DOFS and coordinates is not None:
            name = "amg-cg"
        elif not _has_pardiso():
            name = "scipy"
        else:
            name = "pardiso-pcg" if n_dofs > AUTO_REUSE_DOFS and not contact else "pardiso"
    if name == "pardiso":
        if not _has_pardiso():
            raise ValueError("linear_solver 'pardiso' needs pypardiso, which is not installed")
        return PardisoSolver(indefinite="fail" if contact else "switch")
    if name == "pardiso-pcg":
        if not _has_pardiso():
            raise ValueError("linear_solver 'pardiso-pcg' needs pypardiso, which is not installed")
        return ReusedFactorSolver(rtol=krylov_rtol)
    if name == "scipy":
        return ScipySolver()
    if coordinates is None:
        raise ValueError("linear_solver 'amg-cg' needs the node coordinates (rigid-body modes)")
    return AmgCgSolver(coordinates, rtol=krylov_rtol)
