"""The FE half: a lining design in, its force-deflection curve out (docs/fe.md).

Pipeline order: geometry and meshes, materials, kernels, contact, the one Newton
engine and its linear solvers, the roller model, post-processing; the closed forms
and the block that check it. Imports nothing of the dynamics, study or reproduce
packages (tests/test_layout.py).
"""
