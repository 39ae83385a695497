"""Batched total-Lagrangian kernels for trilinear hexahedra (2x2x2 Gauss points).

All elements of a body are processed at once (in chunks) with numpy matmuls; scikit-fem
provides only the reference geometry (shape-function gradients dN_a/dX and weights dV).
With M_a = dN_a/dX, F = I + sum_a u_a (x) M_a, J = det F, H = F^-T, I1 = F:F,
a = 2 W1 J^(-2/3) (W1 = dW/dI1b; Neo-Hookean: a = mu J^(-2/3)), and the per-point vectors
f_a = F M_a, h_a = H M_a, the element residual of the I1 part of the rubber (see
:mod:`shoefem.fe.materials`, ``docs/materials.md``) is::

    r_a = sum_q w_q [a f_a - (a I1/3) h_a + p J h_a]

and the consistent tangent dr_ai/du_bk, from dP/dF written as outer products, is::

    K_ai,bk = sum_q w_q [ a (M_a.M_b) d_ik - (2/3) a (f_ai h_bk + h_ai f_bk)
                          + ((2/9) a I1 + p J) h_ai h_bk + (a I1/3 - p J) h_bi h_ak
                          + 4 W11 J^(-4/3) d_ai d_bk ]             (Yeoh; d = f - (I1/3) h)
              + volumetric term

The Yeoh term is folded into the same batched product [f, h]^T [., .]. Mooney-Rivlin's
C01 (I2b - 3) adds, with b = 2 C01 J^(-4/3), B = F F^T, g_a = B f_a, I2 = (I1^2 - B:B)/2,
b (I1 f_a - g_a - (2/3) I2 h_a) to r_a and to K (swap(x y)_ai,bk = x_bi y_ak)::

    b [ 2 f f^T - (4/3) I1 (f h^T + h f^T) + (4/3)(g h^T + h g^T) + (8/9) I2 h h^T
        + swap((2/3) I2 h h - f f) + d_ik (I1 M_a.M_b - f_a.f_b) - B_ik M_a.M_b ]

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

import sys
import threading
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from shoefem.threads import kernel_threads, thread_pool  # noqa: F401  (kernel_threads re-exported)

FORMULATIONS = ("mixed", "full")
_CHUNK = 1024   # elements per batch: 1024 beat 4096 by 10-20% (cache), 32x32x16 block


#: Largest count of entries (and position) of an assembled sparsity pattern: positions and
#: indices are int32 (PARDISO's index type; half the memory of int64 at the study's scale).
INDEX_LIMIT = 2 ** 31 - 1


def check_index_size(count: int, what: str) -> None:
    """Raise ValueError when ``count`` entries of ``what`` do not fit int32 positions."""
    if count > INDEX_LIMIT:
        raise ValueError(f"{what} has {count:,} entries; its int32 positions allow at most {INDEX_LIMIT:,} "
                         "(use a coarser mesh)")


class ArrayPool:
    """Float arrays handed out again once no one else holds them, so that the large
    arrays of every tangent (its data, its constrained copy) land in memory that is
    already mapped.

    Writing 320 MB (the study preset's tangent data) into fresh memory took 0.1-1.0 s here
    (page faults, and the kernel's compaction for the huge pages NumPy asks for) against
    0.03 s into memory written before. An array is free when the pool's reference is the
    only one left (a view, e.g. a SciPy matrix's, holds its base); at most ``keep``
    arrays are held, so the pool keeps alive at most ``keep`` arrays no one uses.
    """

    def __init__(self, keep: int = 2):
        if keep < 1:
            raise ValueError(f"keep must be at least 1, got {keep!r}")
        self.keep = keep
        self._arrays: list[np.ndarray] = []
        self._lock = threading.Lock()

    def __getstate__(self):                 # picklable (a system sent to a worker): empty
        return {"keep": self.keep}

    def __setstate__(self, state):
        self.__init__(state["keep"])

    def take(self, size: int, *, zero: bool) -> np.ndarray:
        """A float64 array of ``size`` entries (zeros if ``zero``, else arbitrary values)."""
        with self._lock:                    # two threads must not both find one array free
            array = None
            for index in range(len(self._arrays)):
                # references: the pool's list and getrefcount's argument -> free
                if self._arrays[index].size == size and sys.getrefcount(self._arrays[index]) == 2:
                    array = self._arrays[index]
                    break
            if array is None:
                array = np.empty(size)
                self._arrays = ([kept for kept in self._arrays if kept.size == size] + [array])[-self.keep:]
        if zero:
            array.fill(0.0)
        return array


_WAVE = 4   # chunks per thread computed before they are consumed (scattered)


def _map_chunks(function, chunks, consume=None):
    """``function(index, chunk)`` for every chunk on :func:`kernel_threads` threads; with
    ``consume``, ``consume(chunk, result)`` runs in the calling thread, in chunk order, on
    waves of ``_WAVE * threads`` chunks: ``index % (_WAVE * threads)`` names a buffer that
    is free again once its chunk was consumed.

    A wave is computed in parallel and then consumed while the threads wait: a scatter by
    ``np.add.at`` holds the GIL, and overlapping it with the kernels (whose many short
    numpy calls each need the GIL) stalled them: in a trial on the fine roller under load,
    0.28-0.34 s of kernels on two threads took 0.56-0.67 s with the scatter alongside.
    """
    threads = min(kernel_threads(), len(chunks))
    wave = _WAVE * threads if consume is not None else max(len(chunks), 1)   # nothing to consume: one wave
    for first in range(0, len(chunks), wave):
        batch = list(enumerate(chunks[first:first + wave], start=first))
        if threads == 1:
            results = [function(index, chunk) for index, chunk in batch]
        else:
            results = list(thread_pool(threads).map(lambda job: function(*job), batch))
        if consume is not None:
            for (_, chunk), result in zip(batch, results):
                consume(chunk, result)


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
    # grad u = sum_a u_a (x) M_a: one (3 x 8) @ (8 x 3) product per point (a batched matmul
    # is 4x faster than the equivalent einsum here)
    grad_u = np.swapaxes(ue, 1, 2)[:, None] @ geometry.grad[elements]
    grad_u += np.eye(3)
    return grad_u


@dataclass(frozen=True)
class RubberConstants:
    """Math names of the rubber constants (docs/materials.md): W = c10 (I1b - 3) +
    c01 (I2b - 3) + c20 (I1b - 3)^2 + c30 (I1b - 3)^3 + (kappa / 2) (J - 1)^2, Pa."""

    c10: float
    kappa: float
    c01: float = 0.0
    c20: float = 0.0
    c30: float = 0.0


def rubber_constants(material=None, *, mu: float | None = None, kappa: float | None = None) -> RubberConstants:
    """The one mapping from a material object (``c10_pa``, ``c01_pa``, ``c20_pa``,
    ``c30_pa``, ``bulk_modulus_pa``) or a Neo-Hookean (mu, kappa) to the kernel's constants."""
    if material is None:
        if mu is None or kappa is None:
            raise ValueError("give a material, or mu and kappa")
        return RubberConstants(c10=mu / 2.0, kappa=kappa)
    if isinstance(material, RubberConstants):
        return material
    return RubberConstants(c10=material.c10_pa, kappa=material.bulk_modulus_pa,
                           c01=getattr(material, "c01_pa", 0.0), c20=getattr(material, "c20_pa", 0.0),
                           c30=getattr(material, "c30_pa", 0.0))


def _point_state(F, rubber: RubberConstants):
    """J, F^-1, I1 = F:F and the I1-part coefficients a = 2 W1 J^(-2/3), a4 = 4 W11 J^(-4/3)."""
    J, Finv = _det_and_inverse(F)
    I1 = np.einsum("...ij,...ij->...", F, F)
    jm23 = np.cbrt(J) ** -2
    if rubber.c20 == 0.0 and rubber.c30 == 0.0:
        return J, Finv, I1, (2.0 * rubber.c10) * jm23, None, jm23
    x = jm23 * I1 - 3.0
    W1 = rubber.c10 + x * (2.0 * rubber.c20 + 3.0 * rubber.c30 * x)
    W11 = 2.0 * rubber.c20 + 6.0 * rubber.c30 * x
    return J, Finv, I1, 2.0 * W1 * jm23, 4.0 * W11 * jm23 * jm23, jm23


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


def _pressure(J, w, kappa, formulation):
    if formulation == "full":
        return kappa * (J - 1.0), None
    volume = w.sum(axis=1)
    theta = (w * J).sum(axis=1) / volume
    return np.broadcast_to((kappa * (theta - 1.0))[:, None], J.shape), volume


def hyperelastic_element(geometry: HexGeometry, u_nodes: np.ndarray, *, rubber: RubberConstants,
                         formulation: str, tangent: bool, elements=slice(None), out=None):
    """Element residuals (E, 24) and, if ``tangent``, element matrices (E, 24, 24) of the
    Neo-Hookean, Mooney-Rivlin or Yeoh rubber of ``rubber`` (module docstring).

    Parameters
    ----------
    geometry : HexGeometry
    u_nodes : ndarray (N, 3)
        Nodal displacements of the body, m.
    rubber : RubberConstants
        The constants, Pa (:func:`rubber_constants`).
    formulation : {"mixed", "full"}
    tangent : bool
        Also return the consistent tangent.
    """
    M = geometry.grad[elements]
    w = geometry.weight[elements]
    F = deformation_gradient(geometry, u_nodes, elements)
    J, Finv, I1, a, a4, jm23 = _point_state(F, rubber)
    if not np.all(J > 0.0):
        raise InvertedElementError(f"det F <= 0 in {int(np.sum(np.any(J <= 0.0, axis=1)))} element(s)")
    p, volume = _pressure(J, w, rubber.kappa, formulation)
    n = M.shape[0]
    ch = w * (p * J - a * I1 / 3.0)
    # r_ai = sum_q (w P)_ij M_aj with w P = (w a) F + ch F^-T (+ Mooney-Rivlin's b (I1 F - B F)):
    # f_a = F M_a, h_a = F^-T M_a and g_a = B F M_a written as one stress per point
    stress = (w * a)[..., None, None] * F
    if rubber.c01 != 0.0:
        b = (2.0 * rubber.c01) * jm23 * jm23
        B = F @ np.swapaxes(F, -1, -2)
        I2 = 0.5 * (I1 * I1 - np.einsum("...ij,...ij->...", B, B))
        stress += (w * b * I1)[..., None, None] * F - (w * b)[..., None, None] * (B @ F)
        ch = ch - (2.0 / 3.0) * w * b * I2
    stress += ch[..., None, None] * np.swapaxes(Finv, -1, -2)
    residual = (M @ np.swapaxes(stress, -1, -2)).sum(axis=1).reshape(n, 24)
    if not tangent:
        return residual, None
    f = M @ np.swapaxes(F, -1, -2)                                      # (E, Q, 8, 3)
    h = M @ Finv
    if rubber.c01 != 0.0:
        g = f @ B                                                       # (B F M_a)_i
    Q = M.shape[1]
    cfh = (-2.0 / 3.0) * w * a
    chh = w * ((2.0 / 9.0) * a * I1 + p * J)
    swap_hh = w * (a * I1 / 3.0 - p * J)
    if formulation == "full":
        chh = chh + w * rubber.kappa * J * J
    cff = None
    if a4 is not None:                      # Yeoh: + a4 d d^T, d = f - (I1/3) h
        cff = w * a4
        cfh = cfh - cff * I1 / 3.0
        chh = chh + cff * I1 * I1 / 9.0
    if rubber.c01 != 0.0:
        wb = w * b
        cff = 2.0 * wb if cff is None else cff + 2.0 * wb
        cfh = cfh - (4.0 / 3.0) * wb * I1
        chh = chh + (8.0 / 9.0) * wb * I2
        swap_hh = swap_hh + (2.0 / 3.0) * wb * I2
    f = f.reshape(n, Q, 24)
    h = h.reshape(n, Q, 24)
    right_f = cfh[..., None] * h if cff is None else cff[..., None] * f + cfh[..., None] * h
    left = [f, h]
    right = [right_f, cfh[..., None] * f + chh[..., None] * h]
    if formulation == "mixed":              # + (K / V) g g^T, g = sum_q w J h: one more row
        gv = np.einsum("eq,eqa->ea", w * J, h)[:, None, :]
        left.append(gv)
        right.append((rubber.kappa / volume)[:, None, None] * gv)
    if rubber.c01 != 0.0:                   # + (4/3) b (g h^T + h g^T)
        g = g.reshape(n, Q, 24)
        cgh = (4.0 / 3.0) * wb
        right[1] = right[1] + cgh[..., None] * g
        left.append(g)
        right.append(cgh[..., None] * h)
    K = np.matmul(np.swapaxes(np.concatenate(left, axis=1), 1, 2), np.concatenate(right, axis=1), out=out)
    swap = (np.swapaxes(h, 1, 2) * swap_hh[:, None, :]) @ h
    if rubber.c01 == 0.0:
        gram = _gram(M, w * a)
    else:
        swap -= (np.swapaxes(f, 1, 2) * wb[:, None, :]) @ f
        gram = _gram(M, w * a + wb * I1) - _gram(f.reshape(n, Q, 8, 3), wb)
        # - b B_ik (M_a . M_b), summed over the points: (E, 64, Q) @ (E, Q, 9)
        MM = np.swapaxes((M @ np.swapaxes(M, -1, -2)).reshape(n, Q, 64), 1, 2)
        K.reshape(n, 8, 3, 8, 3)[...] -= (MM @ (wb[..., None] * B.reshape(n, Q, 9))).reshape(
            n, 8, 8, 3, 3).transpose(0, 1, 3, 2, 4)
    K.reshape(n, 8, 3, 8, 3)[...] += swap.reshape(n, 8, 3, 8, 3).transpose(0, 3, 2, 1, 4)
    _add_identity_blocks(K, gram)
    return residual, K


def neo_hookean_element(geometry: HexGeometry, u_nodes: np.ndarray, *, mu: float, kappa: float,
                        formulation: str, tangent: bool, elements=slice(None), out=None):
    """:func:`hyperelastic_element` of the Neo-Hookean rubber of shear modulus ``mu`` and
    bulk modulus ``kappa`` (Pa)."""
    return hyperelastic_element(geometry, u_nodes, rubber=rubber_constants(mu=mu, kappa=kappa),
                                formulation=formulation, tangent=tangent, elements=elements, out=out)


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


def cauchy_stress(geometry: HexGeometry, u_nodes: np.ndarray, *, formulation: str, material=None,
                  mu: float | None = None, kappa: float | None = None) -> np.ndarray:
    """Element-averaged Cauchy stress (E, 3, 3), Pa: sigma = J^-1 P F^T, of ``material``
    (or the Neo-Hookean rubber of ``mu``, ``kappa``)."""
    rubber = rubber_constants(material, mu=mu, kappa=kappa)
    F = deformation_gradient(geometry, u_nodes)
    J, Finv, I1, a, _, jm23 = _point_state(F, rubber)
    w = geometry.weight
    p, _ = _pressure(J, w, rubber.kappa, formulation)
    B = F @ np.swapaxes(F, -1, -2)
    eye = np.eye(3)
    tau = a[..., None, None] * (B - (I1 / 3.0)[..., None, None] * eye)
    if rubber.c01 != 0.0:
        I2 = 0.5 * (I1 * I1 - np.einsum("...ij,...ij->...", B, B))
        b = 2.0 * rubber.c01 * jm23 * jm23
        tau += b[..., None, None] * (I1[..., None, None] * B - B @ B - (2.0 / 3.0) * I2[..., None, None] * eye)
    sigma = tau / J[..., None, None] + p[..., None, None] * eye
    return np.einsum("eq,eqij->eij", w, sigma) / w.sum(axis=1)[:, None, None]


def von_mises(sigma: np.ndarray) -> np.ndarray:
    """Von Mises equivalent stress of (..., 3, 3) Cauchy stresses, Pa."""
    dev = sigma - np.trace(sigma, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
    return np.sqrt(1.5 * np.einsum("...ij,...ij->...", dev, dev))


def assemble_body(geometry: HexGeometry, u_nodes: np.ndarray, *, formulation: str, tangent: bool,
                  material=None, mu: float | None = None, kappa: float | None = None, chunk: int = _CHUNK,
                  scatter=None):
    """Nodal internal forces (N, 3) and element matrices (E, 24, 24) or None of the rubber
    ``material`` (or the Neo-Hookean one of ``mu``, ``kappa``), computed in chunks of
    ``chunk`` elements on :func:`kernel_threads` threads.

    With ``scatter`` (and ``tangent``), ``scatter(elements, matrices)`` receives the element
    matrices of each chunk (a slice of the elements and an (e, 24, 24) array valid only
    during the call) in element order, in the calling thread, and no (E, 24, 24) array is
    kept: None is returned in its place (a summation in element order gives the numbers
    of the kept matrices scattered at once).
    """
    rubber = rubber_constants(material, mu=mu, kappa=kappa)
    n = geometry.n_elements
    residual = np.empty((n, 24))
    keep = tangent and scatter is None
    matrices = np.empty((n, 24, 24)) if keep else None
    buffers = None
    if tangent and not keep:
        waves = min(_WAVE * kernel_threads(), -(-n // chunk))
        buffers = [np.empty((min(chunk, n), 24, 24)) for _ in range(waves)]

    def run(index, part):
        out = None
        if keep:
            out = matrices[part]
        elif tangent:
            out = buffers[index % len(buffers)][:part.stop - part.start]   # index % wave
        residual[part], K = hyperelastic_element(geometry, u_nodes, rubber=rubber, formulation=formulation,
                                                 tangent=tangent, elements=part, out=out)
        return K

    _map_chunks(run, [slice(start, min(start + chunk, n)) for start in range(0, n, chunk)],
                scatter if tangent and not keep else None)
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
        del rows, cols
        block_row, block_col = keys // n_nodes, keys % n_nodes
        block_ptr = np.concatenate([[0], np.cumsum(np.bincount(block_row, minlength=n_nodes))])
        per_node = np.diff(block_ptr)
        # CSR: row 3A + i holds, for each block (A, B) in order, columns 3B, 3B + 1, 3B + 2
        row_length = np.repeat(3 * per_node, 3)
        indptr = np.concatenate([[0], np.cumsum(row_length)])
        self.nnz = int(indptr[-1])
        check_index_size(self.nnz, "the sparsity pattern")
        check_index_size(3 * n_nodes, "the DOF numbering")
        self.indptr = indptr.astype(np.int32)
        columns = (3 * block_col[:, None] + np.arange(3)).astype(np.int32)       # (n_blocks, 3)
        self.indices = columns.reshape(-1)[self._row_gather(block_ptr, per_node)]
        block = block.reshape(-1, 8, 8)
        # position of entry (a i, b k) of each element matrix in the CSR data, int32, built
        # a slice of elements at a time (no (E, 576) int64 array at the study's scale)
        position = np.empty(nodes.shape[0] * 576, dtype=np.int32)
        row_ptr = indptr[:-1].reshape(n_nodes, 3)
        step = 4096
        for start in range(0, nodes.shape[0], step):
            part = slice(start, start + step)
            local = 3 * (block[part] - block_ptr[nodes[part]][:, :, None])                   # (e, 8, 8)
            row_start = row_ptr[nodes[part]]                                             # (e, 8, 3)
            position[576 * start:576 * (start + local.shape[0])] = (
                row_start[:, :, :, None, None] + local[:, :, None, :, None]
                + np.arange(3)[None, None, None, None, :]).reshape(-1)                   # (e, 8, 3, 8, 3)
        self._positions, start = [], 0
        for part in element_nodes:
            self._positions.append(position[576 * start:576 * (start + part.shape[0])])
            start += part.shape[0]
        self.n_nodes = n_nodes

    @staticmethod
    def _row_gather(block_ptr, per_node):
        """Indices into the (n_blocks, 3) column table that list every CSR row in order."""
        starts = 3 * np.repeat(block_ptr[:-1], 3)
        lengths = np.repeat(3 * per_node, 3)
        offsets = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        return np.repeat(starts, lengths) + offsets

    @property
    def positions(self) -> list[np.ndarray]:
        """Per body, the position (int32) in the CSR data of every entry of its element
        matrices, in the order of ``K.reshape(-1)`` of an (E_b, 24, 24) array."""
        return self._positions

    def assemble(self, element_matrices: list[np.ndarray]) -> sp.csr_matrix:
        """Sum element matrices (one (E_b, 24, 24) array per body, in pattern order)."""
        data = np.zeros(self.nnz)
        for position, K in zip(self._positions, element_matrices):
            np.add.at(data, position, K.reshape(-1))     # in element order; int32 indices as they are
        shape = (3 * self.n_nodes, 3 * self.n_nodes)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=shape)
