"""Quality of hexahedral meshes: corner Jacobians, aspect ratio, volume, counts.

Corners are numbered as in VTK/gmsh (0-3 the bottom face counter-clockwise seen from
above, 4-7 the top face), which is how the ``.msh`` and ``.vtu`` files store them and
how CalculiX/Abaqus orient C3D8 elements. At corner i with edge vectors e1, e2, e3 to
its neighbours along the reference axes (signed so that they point in +xi, +eta,
+zeta), the corner Jacobian is det[e1 e2 e3] and the scaled Jacobian
det[e1 e2 e3] / (|e1| |e2| |e3|) lies in [-1, 1], 1 for a rectangular box. An element
is inverted if any corner Jacobian is <= 0; we call it degenerate if its scaled
Jacobian is below ``min_scaled_jacobian`` (default 0.05) or an edge has zero length.
The aspect ratio of an element is its longest over its shortest edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Reference coordinates of the VTK hexahedron's corners.
_VTK_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                         [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])


_VTK_EDGES = np.array([[0, 1], [1, 2], [3, 2], [0, 3], [4, 5], [5, 6], [7, 6], [4, 7],
                       [0, 4], [1, 5], [2, 6], [3, 7]])


# skfem's MeshHex1 numbers corners differently; column k of t[_SKFEM_TO_VTK] is VTK corner k.
_SKFEM_TO_VTK = [0, 3, 6, 2, 1, 5, 7, 4]


def _neighbours() -> tuple[np.ndarray, np.ndarray]:
    """For each corner, its neighbour along each reference axis and the axis's sign."""
    index = {tuple(c): i for i, c in enumerate(_VTK_CORNERS)}
    neighbour = np.zeros((8, 3), dtype=int)
    sign = np.zeros((8, 3))
    for i, corner in enumerate(_VTK_CORNERS):
        for axis in range(3):
            other = corner.copy()
            other[axis] = 1 - other[axis]
            neighbour[i, axis] = index[tuple(other)]
            sign[i, axis] = 1.0 if corner[axis] == 0 else -1.0
    return neighbour, sign


_NEIGHBOUR, _SIGN = _neighbours()


def vtk_cells(mesh) -> np.ndarray:
    """Element connectivity of a ``MeshHex1`` in VTK corner order, shape (n_cells, 8)."""
    return mesh.t[_SKFEM_TO_VTK].T


def _det3(a: np.ndarray) -> np.ndarray:
    """Determinants of (..., 3, 3) arrays by cofactors along the first row: 3.4x faster
    than ``np.linalg.det`` (an LU per 3 x 3 matrix), which took 1.1 s of the study
    preset's mesh check."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = np.moveaxis(a.reshape(a.shape[:-2] + (9,)), -1, 0)
    return a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)


def corner_jacobians(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Corner Jacobians and scaled Jacobians, both (n_cells, 8).

    ``points`` (n_points, 3) in m; ``cells`` (n_cells, 8) in VTK order.
    """
    corners = points[cells]                                   # (n, 8, 3)
    edges = (corners[:, _NEIGHBOUR, :] - corners[:, :, None, :]) * _SIGN[None, :, :, None]
    det = _det3(edges)                                        # rows are e1, e2, e3
    lengths = np.linalg.norm(edges, axis=3).prod(axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        scaled = np.where(lengths > 0.0, det / lengths, -np.inf)
    return det, scaled


@dataclass(frozen=True, kw_only=True)
class MeshQualityResult:
    """Quality figures of one hexahedral mesh (lengths in m, volume in m^3)."""

    name: str
    n_cells: int
    n_nodes: int
    min_scaled_jacobian: float
    max_scaled_jacobian: float
    max_aspect_ratio: float
    min_edge_m: float
    max_edge_m: float
    volume_m3: float
    boundary_facets: dict

    def format(self) -> str:
        """A few human-readable lines."""
        groups = ", ".join(f"{name} {count}" for name, count in sorted(self.boundary_facets.items()))
        return (f"{self.name}: {self.n_cells} hexahedra, {self.n_nodes} nodes, volume {self.volume_m3:.6e} m^3\n"
                f"  scaled Jacobian min {self.min_scaled_jacobian:.4f} max {self.max_scaled_jacobian:.4f},"
                f" aspect ratio max {self.max_aspect_ratio:.2f},"
                f" edges {self.min_edge_m:.3e}-{self.max_edge_m:.3e} m\n"
                f"  boundary facets: {groups}")


def _volumes(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Element volumes by 2x2x2 Gauss quadrature (exact for trilinear hexahedra)."""
    corners = points[cells]
    gauss = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)
    total = np.zeros(len(cells))
    ref = _VTK_CORNERS.astype(float)
    for xi in gauss:
        for eta in gauss:
            for zeta in gauss:
                q = np.array([xi, eta, zeta])
                weights = np.where(ref == 1.0, q, 1.0 - q)                  # (8, 3) factors
                grads = np.empty((8, 3))
                for axis in range(3):
                    others = np.delete(weights, axis, axis=1).prod(axis=1)
                    grads[:, axis] = np.where(ref[:, axis] == 1.0, 1.0, -1.0) * others
                jacobian = np.einsum("nci,ca->nia", corners, grads)
                total += _det3(jacobian) / 8.0
    return total


def compute_mesh_quality(mesh, name: str = "mesh") -> MeshQualityResult:
    """Quality figures of a ``skfem.MeshHex1`` (see the module docstring)."""
    points, cells = mesh.p.T, vtk_cells(mesh)
    _, scaled = corner_jacobians(points, cells)
    element_scaled = scaled.min(axis=1)
    edge = np.linalg.norm(points[cells[:, _VTK_EDGES[:, 1]]] - points[cells[:, _VTK_EDGES[:, 0]]], axis=2)
    with np.errstate(divide="ignore"):
        aspect = edge.max(axis=1) / edge.min(axis=1)
    return MeshQualityResult(
        name=name, n_cells=cells.shape[0], n_nodes=points.shape[0],
        min_scaled_jacobian=float(element_scaled.min()), max_scaled_jacobian=float(element_scaled.max()),
        max_aspect_ratio=float(aspect.max()), min_edge_m=float(edge.min()), max_edge_m=float(edge.max()),
        volume_m3=float(_volumes(points, cells).sum()),
        boundary_facets={key: int(len(value)) for key, value in (mesh.boundaries or {}).items()})


def check_mesh_quality(mesh, name: str = "mesh", *, min_scaled_jacobian: float = 0.05) -> MeshQualityResult:
    """:func:`compute_mesh_quality`, refusing inverted or degenerate elements.

    Raises
    ------
    ValueError
        Some element has a corner Jacobian <= 0 (inverted), a scaled Jacobian below
        ``min_scaled_jacobian`` or a zero-length edge (degenerate); the message names
        the first such element.
    """
    points, cells = mesh.p.T, vtk_cells(mesh)
    det, scaled = corner_jacobians(points, cells)
    inverted = np.flatnonzero((det <= 0.0).any(axis=1))
    if inverted.size:
        raise ValueError(f"{name}: {inverted.size} inverted element(s) (corner Jacobian <= 0), "
                         f"first element {inverted[0]}")
    degenerate = np.flatnonzero(scaled.min(axis=1) < min_scaled_jacobian)
    if degenerate.size:
        raise ValueError(f"{name}: {degenerate.size} degenerate element(s) (scaled Jacobian "
                         f"< {min_scaled_jacobian}), first element {degenerate[0]} "
                         f"with {scaled[degenerate[0]].min():.3g}")
    return compute_mesh_quality(mesh, name)
