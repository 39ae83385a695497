"""Batched total-Lagrangian kernels for trilinear hexahedra (2x2x2 Gauss points).

All elements of a body are processed at once (in chunks) with numpy matmuls; scikit-fem
provides only the reference geometry (shape-function gradients dN_a/dX and weights dV).
With M_a = dN_a/dX, F = I + sum_a u_a (x) M_a, J = det F, H = F^-T, I1 = F:F,
a = mu J^(-2/3), and the per-point vectors f_a = F M_a, h_a = H M_a, the element residual
of the Neo-Hookean material (see :mod:`shoefem.materials`) is::

    r_a = sum_q w_q [a f_a - (a I1/3) h_a + p J h_a]

and the consistent tangent dr_ai/du_bk, from dP/dF written as outer products, is::

    K_ai,bk = sum_q w_q [ a (M_a.M_b) d_ik - (2/3) a (f_ai h_bk + h_ai f_bk)
                          + ((2/9) a I1 + p J) h_ai h_bk + (a I1/3 - p J) h_bi h_ak ]
              + volumetric term

Formulations:

* ``full``: p = K (J - 1) at every Gauss point, volumetric term sum_q w K J^2 h_ai h_bk
  (the C3D8 element of CalculiX/Abaqus).
* ``mixed``: Q1/P0 three-field Hu-Washizu with element-constant pressure p and dilatation
  theta, condensed element by element (equivalent to mean dilatation):
  theta = (1/V) sum_q w J, p = K (theta - 1); the volumetric term is the rank one
  (K / V) g_ai g_bk with g = sum_q w J h.

Element matrices are scattered into a block (3x3) sparsity pattern computed once.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

FORMULATIONS = ("mixed", "full")
_CHUNK = 1024   # elements per batch: 1024 beat 4096 by 10-20% (cache), 32x32x16 block


def kernel_threads() -> int:
    """Threads of the element kernels: ``SHOEFEM_THREADS``, else ``OMP_NUM_THREADS`` (Dask
    workers set it to 1, so parallel cases do not oversubscribe the cores), else the
    usable cores.

    NumPy's batched matmul and einsum release the GIL, so chunks of elements run in
    parallel threads: the 32 x 32 x 16 block's tangent took 0.41 s on one thread and
    0.20 s on two (2-core machine, idle).
    """
    for name in ("SHOEFEM_THREADS", "OMP_NUM_THREADS"):
        value = os.environ.get(name)
        if value is not None:
            if not value.strip().isdigit() or int(value) < 1:
                raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
            return int(value)
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


_POOL: dict[int, ThreadPoolExecutor] = {}


def thread_pool(threads: int) -> ThreadPoolExecutor:
    """The process's shared pool of ``threads`` worker threads (kernels, sparse products)."""
    if threads not in _POOL:
        _POOL[threads] = ThreadPoolExecutor(threads, thread_name_prefix="shoefem-kernel")
    return _POOL[threads]


def _map_chunks(function, chunks):
    threads = min(kernel_threads(), len(chunks))
    if threads == 1:
        return [function(chunk) for chunk in chunks]
    return list(thread_pool(threads).map(function, chunks))


class InvertedElementError(ArithmeticError):
    """Raised when det F <= 0 (or the mixed dilatation theta <= 0) in some element."""


@dataclass(frozen=True)
class HexGeometry:
    """Reference geometry of a Hex1 mesh at the 2x2x2 Gauss points.

    Attributes
    ----------
    grad : ndarray (E, Q, 8, 3)
        Shape-function gradients dN_a/dX, 1/m.
    weight : ndarray (E, Q)
        Quadrature weights times |det dX/dxi|, m^3.
    nodes : ndarray (E, 8)
        Node of each local shape function.
    """

    grad: np.ndarray
    weight: np.ndarray
    nodes: np.ndarray

    @property
    def volume(self) -> np.ndarray:
        """Reference volume of each element, m^3."""
        return self.weight.sum(axis=1)

    @property
    def n_elements(self) -> int:
        return self.weight.shape[0]


def build_hex_geometry(mesh) -> HexGeometry:
    """Gradients and weights of a scikit-fem ``MeshHex1`` at 2x2x2 Gauss points."""
    from skfem import CellBasis, ElementHex1, MeshHex1

    if not isinstance(mesh, MeshHex1):
        raise ValueError(f"expected a hexahedral mesh (skfem.MeshHex1), got {type(mesh).__name__}")
    basis = CellBasis(mesh, ElementHex1(), intorder=2)
    grad = np.stack([phi[0].grad for phi in basis.basis], axis=0)      # (8, 3, E, Q)
    grad = np.ascontiguousarray(grad.transpose(2, 3, 0, 1))             # (E, Q, 8, 3)
    return HexGeometry(grad=grad, weight=np.ascontiguousarray(basis.dx), nodes=basis.element_dofs.T.copy())


def _det_and_inverse(F):
    """det F and F^-1 of (..., 3, 3) arrays from cofactors."""
    cof = np.empty_like(F)
    cof[..., 0, 0] = F[..., 1, 1] * F[..., 2, 2] - F[..., 1, 2] * F[..., 2, 1]
    cof[..., 0, 1] = F[..., 1, 2] * F[..., 2, 0] - F[..., 1, 0] * F[..., 2, 2]
    cof[..., 0, 2] = F[..., 1, 0] * F[..., 2, 1] - F[..., 1, 1] * F[..., 2, 0]
    cof[..., 1, 0] = F[..., 0, 2] * F[..., 2, 1] - F[..., 0, 1] * F[..., 2, 2]
    cof[..., 1, 1] = F[..., 0, 0] * F[..., 2, 2] - F[..., 0, 2] * F[..., 2, 0]
    cof[..., 1, 2] = F[..., 0, 1] * F[..., 2, 0] - F[..., 0, 0] * F[..., 2, 1]
    cof[..., 2, 0] = F[..., 0, 1] * F[..., 1, 2] - F[..., 0, 2] * F[..., 1, 1]
    cof[..., 2, 1] = F[..., 0, 2] * F[..., 1, 0] - F[..., 0, 0] * F[..., 1, 2]
    cof[..., 2, 2] = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
    J = np.einsum("...j,...j->...", F[..., 0, :], cof[..., 0, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = np.swapaxes(cof, -1, -2) / J[..., None, None]
    return J, inverse


def deformation_gradient(geometry: HexGeometry, u_nodes: np.ndarray, elements=slice(None)) -> np.ndarray:
    """F = I + grad u at the Gauss points, (E, Q, 3, 3), from nodal displacements (N, 3)."""
    ue = u_nodes[geometry.nodes[elements]]                               # (E, 8, 3)
    grad_u = np.einsum("eai,eqaj->eqij", ue, geometry.grad[elements])
    return grad_u + np.eye(3)


def _point_state(F, mu, kappa):
    """Invariants and Piola stress coefficients at the Gauss points."""
    J, Finv = _det_and_inverse(F)
    I1 = np.einsum("...ij,...ij->...", F, F)
    a = mu * np.cbrt(J) ** -2
    return J, Finv, I1, a


def _gram(M, weights):
    """G_ab = sum_q weights_q M_a . M_b, (E, 8, 8), by one batched matmul."""
    n, Q = weights.shape
    Mt = M.transpose(0, 2, 1, 3).reshape(n, 8, 3 * Q)
    return (Mt * np.repeat(weights, 3, axis=1)[:, None, :]) @ np.swapaxes(Mt, 1, 2)


def _add_identity_blocks(K, G):
    """K_ai,bk += G_ab d_ik for (E, 24, 24) matrices."""
    blocks = K.reshape(-1, 8, 3, 8, 3)
    for i in range(3):
        blocks[:, :, i, :, i] += G


def neo_hookean_element(geometry: HexGeometry, u_nodes: np.ndarray, *, mu: float, kappa: float,
                        formulation: str, tangent: bool, elements=slice(None), out=None):
    """Element residuals (E, 24) and, if ``tangent``, element matrices (E, 24, 24).

    Parameters
    ----------
    geometry : HexGeometry
    u_nodes : ndarray (N, 3)
        Nodal displacements of the body, m.
    mu, kappa : float
        Shear and bulk modulus, Pa.
    formulation : {"mixed", "full"}
    tangent : bool
        Also return the consistent tangent.
    """
    M = geometry.grad[elements]
    w = geometry.weight[elements]
    F = deformation_gradient(geometry, u_nodes, elements)
    J, Finv, I1, a = _point_state(F, mu, kappa)
    if not np.all(J > 0.0):
        raise InvertedElementError(f"det F <= 0 in {int(np.sum(np.any(J <= 0.0, axis=1)))} element(s)")
    if formulation == "full":
        p = kappa * (J - 1.0)
    else:
        volume = w.sum(axis=1)
        theta = (w * J).sum(axis=1) / volume
        p = np.broadcast_to((kappa * (theta - 1.0))[:, None], J.shape)
    f = M @ np.swapaxes(F, -1, -2)                                      # (E, Q, 8, 3)
    h = M @ Finv
    n = M.shape[0]
    residual = np.einsum("eq,eqai->eai", w * a, f) + np.einsum("eq,eqai->eai", w * (p * J - a * I1 / 3.0), h)
    residual = residual.reshape(n, 24)
    if not tangent:
        return residual, None
    Q = M.shape[1]
    c1 = (-2.0 / 3.0) * w * a
    c2 = w * ((2.0 / 9.0) * a * I1 + p * J)
    c3 = w * (a * I1 / 3.0 - p * J)
    if formulation == "full":
        c2 = c2 + w * kappa * J * J
    f = f.reshape(n, Q, 24)
    h = h.reshape(n, Q, 24)
    left = np.concatenate([f, h], axis=1)
    right = np.concatenate([c1[..., None] * h, c1[..., None] * f + c2[..., None] * h], axis=1)
    K = np.matmul(np.swapaxes(left, 1, 2), right, out=out)
    swap = (np.swapaxes(h, 1, 2) * c3[:, None, :]) @ h
    K.reshape(n, 8, 3, 8, 3)[...] += swap.reshape(n, 8, 3, 8, 3).transpose(0, 3, 2, 1, 4)
    _add_identity_blocks(K, _gram(M, w * a))
    if formulation == "mixed":
        g = np.einsum("eq,eqa->ea", w * J, h)
        K += (kappa / volume)[:, None, None] * g[:, :, None] * g[:, None, :]
    return residual, K


def linear_elastic_element(geometry: HexGeometry, *, mu: float, lam: float) -> np.ndarray:
    """Small-strain element stiffness matrices (E, 24, 24) of an isotropic material.

    K_ai,bk = sum_q w [lam M_ai M_bk + mu (M_a.M_b) d_ik + mu M_ak M_bi].
    """
    M, w = geometry.grad, geometry.weight
    n, Q = w.shape
    m = M.reshape(n, Q, 24)
    K = lam * np.einsum("eq,eqa,eqb->eab", w, m, m)
    swap = mu * np.einsum("eq,eqa,eqb->eab", w, m, m)
    K += swap.reshape(n, 8, 3, 8, 3).transpose(0, 3, 2, 1, 4).reshape(n, 24, 24)
    _add_identity_blocks(K, _gram(M, mu * w))
    return K


def cauchy_stress(geometry: HexGeometry, u_nodes: np.ndarray, *, mu: float, kappa: float,
                  formulation: str) -> np.ndarray:
    """Element-averaged Cauchy stress (E, 3, 3), Pa: sigma = J^-1 P F^T."""
    F = deformation_gradient(geometry, u_nodes)
    J, Finv, I1, a = _point_state(F, mu, kappa)
    w = geometry.weight
    if formulation == "full":
        p = kappa * (J - 1.0)
    else:
        p = np.broadcast_to((kappa * ((w * J).sum(axis=1) / w.sum(axis=1) - 1.0))[:, None], J.shape)
    B = F @ np.swapaxes(F, -1, -2)
    dev = (a / J)[..., None, None] * (B - (I1 / 3.0)[..., None, None] * np.eye(3))
    sigma = dev + p[..., None, None] * np.eye(3)
    return np.einsum("eq,eqij->eij", w, sigma) / w.sum(axis=1)[:, None, None]


def von_mises(sigma: np.ndarray) -> np.ndarray:
    """Von Mises equivalent stress of (..., 3, 3) Cauchy stresses, Pa."""
    dev = sigma - np.trace(sigma, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
    return np.sqrt(1.5 * np.einsum("...ij,...ij->...", dev, dev))


def assemble_body(geometry: HexGeometry, u_nodes: np.ndarray, *, mu: float, kappa: float,
                  formulation: str, tangent: bool, chunk: int = _CHUNK):
    """Nodal internal forces (N, 3) and element matrices (E, 24, 24) or None, computed in
    chunks of ``chunk`` elements on :func:`kernel_threads` threads."""
    n = geometry.n_elements
    residual = np.empty((n, 24))
    matrices = np.empty((n, 24, 24)) if tangent else None

    def run(part):
        residual[part] = neo_hookean_element(geometry, u_nodes, mu=mu, kappa=kappa, formulation=formulation,
                                             tangent=tangent, elements=part,
                                             out=matrices[part] if tangent else None)[0]

    _map_chunks(run, [slice(start, min(start + chunk, n)) for start in range(0, n, chunk)])
    return scatter_vector(geometry, residual, u_nodes.shape[0]), matrices


def scatter_vector(geometry: HexGeometry, element_vectors: np.ndarray, n_nodes: int) -> np.ndarray:
    """Sum element vectors (E, 24) into nodal vectors (N, 3)."""
    values = element_vectors.reshape(-1, 8, 3)
    nodes = geometry.nodes.ravel()
    return np.stack([np.bincount(nodes, weights=values[:, :, i].ravel(), minlength=n_nodes)
                     for i in range(3)], axis=1)


class BlockPattern:
    """CSR sparsity pattern of hexahedral meshes, built once, reused every iteration.

    The pattern couples the 3 x 3 DOF blocks of every pair of nodes sharing an element;
    each element-matrix entry knows its position in the CSR data array, so assembly is
    one ``np.bincount`` per body.

    Parameters
    ----------
    element_nodes : list of ndarray (E_b, 8)
        Global node numbers of each body's elements (with the body's node offset).
    n_nodes : int
        Number of global nodes; DOF 3 n + i is component i of node n.
    """

    def __init__(self, element_nodes, n_nodes: int):
        if isinstance(element_nodes, np.ndarray):
            element_nodes = [element_nodes]
        nodes = np.concatenate(element_nodes)
        rows = np.repeat(nodes, 8, axis=1).ravel().astype(np.int64)
        cols = np.tile(nodes, (1, 8)).ravel().astype(np.int64)
        keys, block = np.unique(rows * n_nodes + cols, return_inverse=True)
        block_row, block_col = keys // n_nodes, keys % n_nodes
        block_ptr = np.concatenate([[0], np.cumsum(np.bincount(block_row, minlength=n_nodes))])
        per_node = np.diff(block_ptr)
        # CSR: row 3A + i holds, for each block (A, B) in order, columns 3B, 3B + 1, 3B + 2
        row_length = np.repeat(3 * per_node, 3)
        self.indptr = np.concatenate([[0], np.cumsum(row_length)]).astype(np.int64)
        columns = (3 * block_col[:, None] + np.arange(3)).astype(np.int32)       # (n_blocks, 3)
        self.indices = columns.reshape(-1)[self._row_gather(block_ptr, per_node)]
        block = block.reshape(-1, 8, 8)
        A_node = nodes[:, :, None]                                                 # (E, 8, 1)
        local = 3 * (block - block_ptr[A_node])                                    # (E, 8, 8)
        row_start = self.indptr[:-1].reshape(n_nodes, 3)[nodes]                    # (E, 8, 3)
        position = (row_start[:, :, :, None, None] + local[:, :, None, :, None]
                    + np.arange(3)[None, None, None, None, :])                     # (E, 8, 3, 8, 3)
        self._positions, start = [], 0
        for part in element_nodes:
            self._positions.append(position[start:start + part.shape[0]].reshape(-1))
            start += part.shape[0]
        self.n_nodes = n_nodes
        self.nnz = int(self.indptr[-1])

    @staticmethod
    def _row_gather(block_ptr, per_node):
        """Indices into the (n_blocks, 3) column table that list every CSR row in order."""
        starts = 3 * np.repeat(block_ptr[:-1], 3)
        lengths = np.repeat(3 * per_node, 3)
        offsets = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        return np.repeat(starts, lengths) + offsets

    def assemble(self, element_matrices: list[np.ndarray]) -> sp.csr_matrix:
        """Sum element matrices (one (E_b, 24, 24) array per body, in pattern order)."""
        data = np.zeros(self.nnz)
        for position, K in zip(self._positions, element_matrices):
            data += np.bincount(position, weights=K.reshape(-1), minlength=self.nnz)
        shape = (3 * self.n_nodes, 3 * self.n_nodes)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=shape)
