"""``shoefem verify block``: the compressed rubber block (cross-check with CalculiX/felupe)."""

from __future__ import annotations

import argparse
import json

from shoefem.fe.kernels import FORMULATIONS
from shoefem.fe.linsolve import LINEAR_SOLVERS
from shoefem.fe.materials import RUBBER_MODELS

NAME = "verify"
HELP = "verification cases of the FE solver (block: compressed rubber block)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    cases = parser.add_subparsers(dest="case", metavar="CASE", required=True)
    block = cases.add_parser("block", help="rubber block compressed between bonded plates",
                             description="Rubber block on [0,LX]x[0,LY]x[0,LZ], bottom fixed, top fixed in x, y "
                                         "and moved by -D in z in N equal steps; prints the top-face force per step.")
    block.add_argument("--formulation", choices=FORMULATIONS, default="mixed")
    block.add_argument("--model", choices=tuple(RUBBER_MODELS), default="neo-hookean",
                       help="rubber model (docs/materials.md); its constants below, the others stay 0")
    block.add_argument("--c10-pa", type=float, default=0.5e6, metavar="X")
    block.add_argument("--c01-pa", type=float, default=0.0, metavar="X", help="Mooney-Rivlin C01, Pa")
    block.add_argument("--c20-pa", type=float, default=0.0, metavar="X", help="Yeoh C20, Pa")
    block.add_argument("--c30-pa", type=float, default=0.0, metavar="X", help="Yeoh C30, Pa")
    block.add_argument("--d1-per-pa", type=float, default=4.0e-8, metavar="X")
    block.add_argument("--size-m", type=float, nargs=3, default=(0.020, 0.020, 0.010), metavar=("LX", "LY", "LZ"))
    block.add_argument("--divisions", type=int, nargs=3, default=(16, 16, 8), metavar=("NX", "NY", "NZ"))
    block.add_argument("--compression-m", type=float, default=0.002, metavar="D")
    block.add_argument("--steps", type=int, default=10, metavar="N")
    block.add_argument("--linear-solver", default="auto", choices=LINEAR_SOLVERS)
    block.add_argument("--json", action="store_true", help='print {"force_n": [...], "displacement_m": [...]}')


def run(args: argparse.Namespace) -> int:
    from shoefem.fe.solver import LoadSteps, SolverSettings
    from shoefem.fe.verification import BlockParams, run_block

    params = BlockParams(size_m=tuple(args.size_m), divisions=tuple(args.divisions), model=args.model,
                         c10_pa=args.c10_pa, c01_pa=args.c01_pa, c20_pa=args.c20_pa, c30_pa=args.c30_pa,
                         d1_per_pa=args.d1_per_pa, compression_m=args.compression_m, formulation=args.formulation)
    settings = SolverSettings(linear_solver=args.linear_solver)
    result = run_block(params, settings, LoadSteps(steps=args.steps, first_step=1.0))
    if args.json:
        print(json.dumps({"force_n": result.force_n, "displacement_m": result.displacement_m}))
        return 0
    print(f"{'step':>4} {'displacement_m':>14} {'force_n':>14}")
    for k, (d, f) in enumerate(zip(result.displacement_m, result.force_n), start=1):
        print(f"{k:4d} {d:14.6e} {f:14.6f}")
    solve = result.solve
    print(f"# {args.formulation}: {solve.newton_iterations} Newton iterations, {solve.cutbacks} cutbacks, "
          f"{solve.linear_solver} solver, {solve.seconds:.2f} s (assembly {solve.stats['assembly_s']:.2f} s, "
          f"linear solves {solve.stats['linear_s']:.2f} s)")
    return 0
