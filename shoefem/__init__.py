"""shoefem: rubber-lined rolling guide shoes of high-speed elevators.

The FE half (``shoefem.fe``: geometry, materials, kernels, contact, solver, post) turns
a lining design into a force-deflection curve (``shoefem.curve``); the dynamics half
(``shoefem.dynamics``: car, newmark, excitation, ride) turns a curve into the car's
transverse vibration and ride quality. ``shoefem.study`` and ``shoefem.reproduce`` run
both; docs/index.md, "Package layout", says what each folder may import.
"""

__version__ = "0.1.0"

import os as _os

# Conditional numerical reproducibility of MKL (PARDISO): without it two identical solves
# in one process differed by ~1e-12 relative (threaded factorisation); with it they give
# the same bits for the same thread count (docs/cli.md, "Determinism"). It must be set
# before MKL loads; a value the user set wins.
_os.environ.setdefault("MKL_CBWR", "AUTO,STRICT")
