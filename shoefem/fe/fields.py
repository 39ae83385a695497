"""Stress fields of a converged step and their export to VTU/XDMF (meshio) for ParaView.

Cauchy stress per element (average over its Gauss points), sigma = J^-1 P F^T; for the
mixed formulation the element pressure p = K (theta - 1) replaces the pointwise one.
Von Mises stress sqrt(3/2 s:s), s = dev sigma. Linear-elastic bodies: sigma = C : eps.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shoefem.atomic import write_atomically
from shoefem.fe.kernels import cauchy_stress, deformation_gradient, von_mises
from shoefem.fe.materials import LinearElastic
from shoefem.fe.solver import StepResult
from shoefem.fe.system import MechanicalSystem


@dataclass(frozen=True, kw_only=True)
class StressField:
    """Element stresses of one body.

    Attributes
    ----------
    cauchy_pa : ndarray (E, 3, 3)
        Cauchy stress, Pa.
    von_mises_pa : ndarray (E,)
        Von Mises equivalent stress, Pa.
    """

    cauchy_pa: np.ndarray
    von_mises_pa: np.ndarray


def compute_stress(system: MechanicalSystem, step: StepResult) -> dict[str, StressField]:
    """Stress of every body at a converged step, keyed by body name."""
    fields = {}
    for body in system.bodies:
        u_nodes = step.displacement_m[system.body_dofs(body.name)].reshape(-1, 3)
        geometry, material = system.geometry[body.name], body.material
        if isinstance(material, LinearElastic):
            grad = deformation_gradient(geometry, u_nodes) - np.eye(3)
            eps = 0.5 * (grad + np.swapaxes(grad, -1, -2))
            tr = np.trace(eps, axis1=-2, axis2=-1)[..., None, None]
            sigma_q = material.lame_lambda_pa * tr * np.eye(3) + 2.0 * material.shear_modulus_pa * eps
            w = geometry.weight
            sigma = np.einsum("eq,eqij->eij", w, sigma_q) / w.sum(axis=1)[:, None, None]
        else:
            sigma = cauchy_stress(geometry, u_nodes, material=material, formulation=body.formulation)
        fields[body.name] = StressField(cauchy_pa=sigma, von_mises_pa=von_mises(sigma))
    return fields


def export_step(system: MechanicalSystem, step: StepResult, path: str | os.PathLike) -> list[Path]:
    """Write one VTU (or XDMF, by the suffix of ``path``) per body; returns the paths.

    ``path`` like ``out/step_010.vtu`` gives ``out/step_010_<body>.vtu``. Point data:
    ``displacement_m``; cell data: ``cauchy_stress_pa`` (9 components), ``von_mises_pa``.
    Files are written under a temporary name and renamed when complete.
    """
    import meshio
    from skfem.io.meshio import to_meshio

    path = Path(path)
    if path.suffix not in (".vtu", ".xdmf"):
        raise ValueError(f"export path must end in .vtu or .xdmf, got {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    stresses = compute_stress(system, step)
    written = []
    for body in system.bodies:
        u_nodes = step.displacement_m[system.body_dofs(body.name)].reshape(-1, 3)
        stress = stresses[body.name]
        mesh = to_meshio(body.mesh, point_data={"displacement_m": u_nodes})
        mesh.cell_data = {"cauchy_stress_pa": [stress.cauchy_pa.reshape(-1, 9)],
                          "von_mises_pa": [stress.von_mises_pa]}
        target = path.with_name(f"{path.stem}_{body.name}{path.suffix}")
        # XDMF with the data inline as XML: one self-contained file (no side .h5 to rename)
        options = {"file_format": "xdmf", "data_format": "XML"} if path.suffix == ".xdmf" else {"file_format": "vtu"}
        written.append(write_atomically(target, lambda name: meshio.write(name, mesh, **options)))
    return written
