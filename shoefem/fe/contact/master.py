"""Contact masters: where a slave node sits relative to the rail, and how its contact
force and tangent are scattered to the global residual and Jacobian.

Both masters map the current slave position ``x`` to its *relative position* ``y`` in
the rail's reference frame and evaluate the analytic face of ``rail_surface`` there, so
a rigid rail and an (effectively rigid) meshed steel rail see exactly the same shape.

Rigid master
    The rail translates by ``t = lambda d e_z`` (load factor ``lambda``, prescribed rail
    displacement ``d``): ``y = x - t``, ``dy/dx = I``. The slave's residual row is
    ``r_s = -f(y)`` (``f`` the force of the rail on the lining, ``K = df/dy``), its
    tangent ``-K``.

Meshed master (the rail's ``rail_face`` quads of a deformable steel body)
    The face is its exact reference shape plus the displacement interpolated by the
    facet's bilinear shape functions at the slave's closest-point projection:
    ``y = x - u_m(xi)``, ``u_m = sum_a N_a(xi) U_a``, where ``xi`` are the facet
    coordinates of the closest point ``p(y)``, found by inverting the facet's bilinear
    map in the x-y plane (the face is a graph over x-y). ``y`` is a fixed point, solved
    by iteration (contraction factor ~ |grad u_m|, i.e. the steel's strain). Linearised,
    ``(I + G Xi) dy = dx - sum_b N_b dU_b`` with ``G = du_m/dxi`` (3x2) and
    ``Xi = dxi/dy = J2^-1 [dp/dy]_xy`` (2x3, ``J2`` the facet's x-y Jacobian), so
    ``dy = M (dx - sum_b N_b dU_b)``, ``M = (I + G Xi)^-1``. The force goes to the facet
    nodes by the shape functions: ``r_s = -f``, ``r_a = N_a f``; hence
    ``dr_s = -K dy`` and ``dr_a = (N_a K + f (Xi^T grad N_a)^T) dy`` -- consistent and
    non-symmetric. A slave whose projection leaves the meshed face carries no force.

    Approximation: the master normal is the reference normal at ``p`` (the rotation of
    the steel face by its deformation is neglected) and the deformed face is represented
    by a rigid shift of the reference shape by the local displacement. Both errors are
    O(|grad u_m|) relative -- of the order of the steel's strain (~1e-5 here) -- and
    vanish for a rigid motion of the rail, for which the two masters coincide exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.sparse

from shoefem.fe.geometry.rail_face import RailSurface, SurfaceProjection, surface_distance_m
from shoefem.validation import check_finite, check_positive

_CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


class MasterKinematics(NamedTuple):
    """Relative positions of the slaves and what the scatter needs."""

    y_m: np.ndarray                  #: (n, 3) slave position in the rail reference frame
    projection: SurfaceProjection    #: closest-point data at ``y_m``
    inside: np.ndarray               #: (n,) bool, projection on the master face
    facet: np.ndarray | None = None  #: (n,) facet index (meshed)
    shape: np.ndarray | None = None  #: (n, 4) bilinear shape functions at xi
    dshape: np.ndarray | None = None   #: (n, 4, 2) their xi derivatives
    xi_map: np.ndarray | None = None   #: (n, 2, 3) dxi/dy
    relax: np.ndarray | None = None    #: (n, 3, 3) M = (I + G Xi)^-1


def _sparse(rows, cols, values, n_dofs):
    return scipy.sparse.coo_matrix((values.ravel(), (rows.ravel(), cols.ravel())),
                                   shape=(n_dofs, n_dofs)).tocsr()


@dataclass(frozen=True, kw_only=True)
class RigidMaster:
    """A rigid analytic rail face translated by ``t = load_factor * rail_displacement_m
    e_z`` plus, if ``drive_dofs`` is given, the displacement ``u[drive_dofs]`` (x, y, z)
    of some node that carries the rail's rigid motion (e.g. a driven node of the solver's
    system, so that the rail can follow the solver's load factor or be force-loaded).

    With a drive, the rail's reaction ``+f`` enters the residual at ``drive_dofs`` and
    the tangent couples them: ``dy/dt = -I``.
    ``half_width_m``/``half_length_m`` bound the face in x/y (reference frame); ``None``
    means unbounded.
    """

    surface: RailSurface
    rail_displacement_m: float = 0.0
    drive_dofs: tuple[int, int, int] | None = None
    half_width_m: float | None = None
    half_length_m: float | None = None

    def __post_init__(self):
        check_finite("rail_displacement_m", self.rail_displacement_m)
        if self.drive_dofs is not None and (len(self.drive_dofs) != 3 or min(self.drive_dofs) < 0):
            raise ValueError(f"drive_dofs must be 3 DOF numbers >= 0, got {self.drive_dofs!r}")
        for name in ("half_width_m", "half_length_m"):
            if getattr(self, name) is not None:
                check_positive(name, getattr(self, name))

    def translation_m(self, u: np.ndarray, load_factor: float) -> np.ndarray:
        """The rail's rigid translation (3,), m."""
        shift = np.array([0.0, 0.0, load_factor * self.rail_displacement_m])
        return shift if self.drive_dofs is None else shift + u[list(self.drive_dofs)]

    @property
    def translation_rate_m(self) -> np.ndarray:
        """d t / d load_factor (3,), m: the rail's motion per unit load factor."""
        return np.array([0.0, 0.0, self.rail_displacement_m])

    def coupling_candidates(self, point_xy: np.ndarray, slave_dofs: np.ndarray):
        """None: a rigid rail couples each slave to nothing but itself (and the drive)."""
        return None

    def kinematics(self, x_m: np.ndarray, u: np.ndarray, load_factor: float) -> MasterKinematics:
        y = x_m - self.translation_m(u, load_factor)
        projection = self.surface.project(y)
        inside = np.ones(len(y), dtype=bool)
        if self.half_width_m is not None:
            inside &= np.abs(projection.point_m[:, 0]) <= self.half_width_m
        if self.half_length_m is not None:
            inside &= np.abs(projection.point_m[:, 1]) <= self.half_length_m
        return MasterKinematics(y, projection, inside)

    def assemble(self, kin, force, stiffness, slave_dofs, n_dofs, active):
        """Residual and Jacobian of the slaves ``active`` (m,) with forces ``force``
        (m, 3), ``stiffness = df/dy`` (m, 3, 3) on ``slave_dofs`` (m, 3)."""
        residual = np.zeros(n_dofs)
        np.add.at(residual, slave_dofs, -force)
        if self.drive_dofs is None:
            rows = np.repeat(slave_dofs[:, :, None], 3, axis=2)
            cols = np.repeat(slave_dofs[:, None, :], 3, axis=1)
            return residual, _sparse(rows, cols, -stiffness, n_dofs)
        count = len(force)
        residual[list(self.drive_dofs)] += force.sum(axis=0)
        dofs = np.concatenate([slave_dofs, np.tile(self.drive_dofs, (count, 1))], axis=1)
        local = np.block([[-stiffness, stiffness], [stiffness, -stiffness]])
        rows = np.repeat(dofs[:, :, None], 6, axis=2)
        cols = np.repeat(dofs[:, None, :], 6, axis=1)
        return residual, _sparse(rows, cols, local, n_dofs)


def _bilinear(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions (n, 4) and derivatives (n, 4, 2) of the unit quad at ``xi``."""
    a = 1.0 + xi[:, None, 0] * _CORNERS[None, :, 0]
    b = 1.0 + xi[:, None, 1] * _CORNERS[None, :, 1]
    dshape = np.stack([_CORNERS[None, :, 0] * b, _CORNERS[None, :, 1] * a], axis=2) / 4.0
    return a * b / 4.0, dshape


def _order_quads(quads: np.ndarray, coords: np.ndarray) -> np.ndarray:
    """Reorder each quad's 4 nodes counter-clockwise in x-y (skfem sorts facet nodes)."""
    xy = coords[quads][:, :, :2]
    centre = xy.mean(axis=1, keepdims=True)
    angle = np.arctan2(xy[:, :, 1] - centre[:, :, 1], xy[:, :, 0] - centre[:, :, 0])
    return np.take_along_axis(quads, np.argsort(angle, axis=1), axis=1)


class MeshedMaster:
    """The ``rail_face`` quads of a deformable rail body as contact master.

    Parameters
    ----------
    surface : RailSurface
        Exact reference shape of the face; its nodes must lie on it.
    coords_m : (n_m, 3) array
        Reference coordinates of the face's nodes, m.
    quads : (n_f, 4) int array
        Facet nodes as rows of ``coords_m`` (any order; reordered counter-clockwise).
    dofs : (n_m, 3) int array
        Global DOF of each face node's x, y, z displacement.
    tolerance_m : float
        Largest allowed distance of a face node from ``surface``, m.
    """

    #: a meshed rail moves through its Dirichlet condition, not by the load factor itself
    drive_dofs = None
    translation_rate_m = None

    def __init__(self, *, surface: RailSurface, coords_m, quads, dofs,
                 tolerance_m: float = 1.0e-7):
        self.surface = surface
        self.coords_m = np.asarray(coords_m, dtype=float)
        self.dofs = np.asarray(dofs, dtype=np.int64)
        self.quads = _order_quads(np.asarray(quads, dtype=np.int64), self.coords_m)
        if self.dofs.shape != self.coords_m.shape:
            raise ValueError(f"dofs shape {self.dofs.shape} differs from coords_m shape "
                             f"{self.coords_m.shape}")
        distance = surface_distance_m(surface, self.coords_m)
        if distance > check_positive("tolerance_m", tolerance_m):
            raise ValueError(f"the meshed rail face is {distance:.3e} m off its analytic "
                             f"shape (tolerance {tolerance_m:.1e} m): wrong shape or placement")
        from scipy.spatial import cKDTree   # here: scipy.spatial takes 0.25 s to import, a rigid rail needs none

        self._tree = cKDTree(self.coords_m[self.quads][:, :, :2].mean(axis=1))

    def coupling_candidates(self, point_xy: np.ndarray, slave_dofs: np.ndarray, k: int = 9):
        """(rows, cols) of the Jacobian entries that slaves at ``point_xy`` (n, 2) with
        DOFs ``slave_dofs`` (n, 3) get on the ``k`` facets nearest to them: the
        couplings a slave sliding over its neighbourhood creates, to lay out the
        tangent's sparsity pattern once (a pattern that grows makes PARDISO re-analyse)."""
        k = min(k, len(self.quads))
        facets = self._tree.query(point_xy, k=k)[1].reshape(len(point_xy), k)
        master = self.dofs[self.quads[facets]].reshape(len(point_xy), k, 12)
        dofs = np.concatenate([np.repeat(slave_dofs[:, None, :], k, axis=1), master], axis=2)   # (n, k, 15)
        rows = np.repeat(dofs[..., :, None], 15, axis=3)
        return rows.ravel(), np.swapaxes(rows, 2, 3).ravel()

    def _candidates(self, point_xy: np.ndarray, k: int):
        """Try the ``k`` facets with the nearest centroids: facet, xi, inside."""
        k = min(k, len(self.quads))
        candidates = self._tree.query(point_xy, k=k)[1].reshape(len(point_xy), k)
        flat = self.coords_m[self.quads[candidates]][..., :2].reshape(-1, 4, 2)
        target = np.repeat(point_xy, k, axis=0)
        xi = np.zeros((len(target), 2))
        for _ in range(20):
            shape, dshape = _bilinear(xi)
            mismatch = np.einsum("na,nai->ni", shape, flat) - target
            jacobian = np.einsum("nai,naj->nij", flat, dshape)
            step = np.linalg.solve(jacobian, mismatch[:, :, None])[:, :, 0]
            xi -= step
            if np.max(np.abs(step)) < 1e-12:
                break
        xi = xi.reshape(len(point_xy), k, 2)
        fits = np.max(np.abs(xi), axis=2) <= 1.0 + 1e-10
        inside = fits.any(axis=1)
        choice = np.where(inside, np.argmax(fits, axis=1), 0)
        rows = np.arange(len(point_xy))
        return candidates[rows, choice], np.clip(xi[rows, choice], -1.0, 1.0), inside

    def _locate(self, point_xy: np.ndarray):
        """Facet, xi (n, 2) and inside flag of the face points ``point_xy`` (n, 2)."""
        facet, xi, inside = self._candidates(point_xy, 4)
        if not inside.all():   # stretched facets: look further
            missed = ~inside
            facet[missed], xi[missed], inside[missed] = self._candidates(point_xy[missed], 32)
        return facet, xi, inside

    def _at(self, y, displacement):
        projection = self.surface.project(y)
        facet, xi, inside = self._locate(projection.point_m[:, :2])
        shape, dshape = _bilinear(xi)
        nodal = displacement[self.quads[facet]]                          # (n, 4, 3)
        return projection, facet, inside, shape, dshape, np.einsum("na,nai->ni", shape, nodal)

    def kinematics(self, x_m: np.ndarray, u: np.ndarray, load_factor: float) -> MasterKinematics:
        displacement = u[self.dofs]
        y = x_m.copy()
        for _ in range(50):
            *_, u_master = self._at(y, displacement)
            y_new = x_m - u_master
            change = np.max(np.abs(y_new - y))
            y = y_new
            if change <= 4.0 * np.finfo(float).eps * np.max(np.abs(x_m)):
                break
        projection, facet, inside, shape, dshape, _ = self._at(y, displacement)
        nodes = self.quads[facet]
        gradient = np.einsum("nai,naj->nij", displacement[nodes], dshape)        # G (n,3,2)
        jacobian = np.einsum("nai,naj->nij", self.coords_m[nodes][..., :2], dshape)
        xi_map = np.linalg.solve(jacobian, projection.point_derivative[:, :2, :])
        relax = np.linalg.inv(np.eye(3) + gradient @ xi_map)
        return MasterKinematics(y, projection, inside, facet, shape, dshape, xi_map, relax)

    def assemble(self, kin, force, stiffness, slave_dofs, n_dofs, active):
        """Residual and Jacobian of the slaves ``active`` (m,) with forces ``force``
        (m, 3), ``stiffness = df/dy`` (m, 3, 3) on ``slave_dofs`` (m, 3)."""
        count = len(force)
        shape, dshape = kin.shape[active], kin.dshape[active]
        dofs = np.concatenate([slave_dofs, self.dofs[self.quads[kin.facet[active]]]
                               .reshape(count, 12)], axis=1)                   # (m, 15)
        grad_y = np.einsum("nkj,nak->naj", kin.xi_map[active], dshape)        # (m, 4, 3)
        master_rows = (shape[:, :, None, None] * stiffness[:, None]
                       + force[:, None, :, None] * grad_y[:, :, None, :])    # (m, 4, 3, 3)
        rows_b = np.concatenate([-stiffness[:, None], master_rows], axis=1).reshape(count, 15, 3)
        spread = np.concatenate([np.ones((count, 1)), -shape], axis=1)       # (m, 5)
        spread = np.einsum("nb,ij->nibj", spread, np.eye(3)).reshape(count, 3, 15)
        local = rows_b @ kin.relax[active] @ spread                          # (m, 15, 15)
        values = np.concatenate([-force[:, None], shape[:, :, None] * force[:, None]],
                                axis=1).reshape(count, 15)
        residual = np.zeros(n_dofs)
        np.add.at(residual, dofs, values)
        rows = np.repeat(dofs[:, :, None], 15, axis=2)
        cols = np.repeat(dofs[:, None, :], 15, axis=1)
        return residual, _sparse(rows, cols, local, n_dofs)


def build_meshed_master(mesh, surface: RailSurface, *, boundary: str = "rail_face",
                        dof_offset: int = 0, tolerance_m: float = 1.0e-7) -> MeshedMaster:
    """The ``boundary`` facets of the rail ``mesh`` (skfem MeshHex1) as contact master.

    DOFs follow the numbering of ``ElementVector(ElementHex1())`` on ``mesh`` (skfem's
    ``Dofs``, ``nodal_dofs[i, n]``), shifted by ``dof_offset`` (the rail body's offset in
    the stacked system).
    """
    from skfem import ElementHex1, ElementVector
    from skfem.assembly import Dofs

    if mesh.boundaries is None or boundary not in mesh.boundaries:
        raise ValueError(f"the rail mesh has no boundary named {boundary!r}")
    facets = mesh.facets[:, mesh.boundaries[boundary]].T
    nodes, quads = np.unique(facets, return_inverse=True)
    nodal_dofs = Dofs(mesh, ElementVector(ElementHex1())).nodal_dofs
    return MeshedMaster(surface=surface, coords_m=mesh.p[:, nodes].T,
                        quads=quads.reshape(-1, 4), dofs=nodal_dofs[:, nodes].T + dof_offset,
                        tolerance_m=tolerance_m)
