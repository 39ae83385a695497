"""The contact's slaves: the nodes of the lining's tread, each with its tributary area
``A_k = int_tread N_k dA`` of the reference tread and its element size
``h_k = sqrt(mean area of the tread facets at k)`` (the penalty and the elastic slip
scale with it; docs/contact.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ContactSlaves(NamedTuple):
    """Slave nodes of the tread, in reference configuration."""

    nodes: np.ndarray      #: (n,) node numbers in the lining mesh
    coords_m: np.ndarray   #: (n, 3) reference coordinates, m
    dofs: np.ndarray       #: (n, 3) global DOF of the x, y, z displacement
    area_m2: np.ndarray    #: (n,) tributary area on the tread, m^2
    size_m: np.ndarray     #: (n,) element size h at the node, m


def build_slaves(mesh, *, boundary: str = "tread", dof_offset: int = 0) -> ContactSlaves:
    """The nodes of ``mesh.boundaries[boundary]`` (skfem MeshHex1) as contact slaves.

    Areas are ``int N_k dA`` over the boundary's quads (2x2 Gauss); DOFs follow the
    numbering of ``ElementVector(ElementHex1())`` on ``mesh`` shifted by ``dof_offset``
    (skfem's ``Dofs``: the numbering alone; a whole ``Basis`` for it took 6 s at the study
    preset).
    """
    from skfem import ElementHex1, ElementVector, FacetBasis, LinearForm, asm
    from skfem.assembly import Dofs

    if mesh.boundaries is None or boundary not in mesh.boundaries:
        raise ValueError(f"the lining mesh has no boundary named {boundary!r}")
    facets = mesh.boundaries[boundary]
    if len(facets) == 0:
        raise ValueError(f"boundary {boundary!r} of the lining mesh is empty")
    facet_basis = FacetBasis(mesh, ElementHex1(), facets=facets, intorder=2)
    area = asm(LinearForm(lambda v, w: v), facet_basis)
    facet_nodes = mesh.facets[:, facets]
    nodes = np.unique(facet_nodes)
    area_sum = np.zeros(mesh.nvertices)
    count = np.zeros(mesh.nvertices)
    np.add.at(area_sum, facet_nodes, np.broadcast_to(facet_basis.dx.sum(axis=1), facet_nodes.shape))
    np.add.at(count, facet_nodes, 1.0)
    nodal_dofs = Dofs(mesh, ElementVector(ElementHex1())).nodal_dofs
    return ContactSlaves(nodes=nodes, coords_m=mesh.p[:, nodes].T.copy(),
                         dofs=nodal_dofs[:, nodes].T + dof_offset, area_m2=area[nodes],
                         size_m=np.sqrt(area_sum[nodes] / count[nodes]))
