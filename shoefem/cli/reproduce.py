"""``shoefem reproduce``: the whole study on built-in defaults, into DIR/report.html."""

from __future__ import annotations

import argparse

from shoefem.cli._common import add_output_arguments, check_resumable_output
from shoefem.cli.study import add_cluster_arguments, cluster_from_args

NAME = "reproduce"
HELP = "reproduce the guide-shoe study end to end (FE studies, lookup, car sweeps) into DIR/report.html"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true",
                        help="coarse rigid-rail FE, fewer values and seeds (a few minutes on 2 cores)")
    parser.add_argument("--material", nargs="+", metavar="NAME|FILE.toml",
                        help="lining materials of the material study instead of the study's four "
                             "(library names, see shoefem materials, or [material] TOML files)")
    add_cluster_arguments(parser)
    add_output_arguments(parser, resume=True)


def run(args: argparse.Namespace) -> int:
    import time

    from shoefem.reproduce.pipeline import run_reproduction

    if args.store:
        raise ValueError("reproduce keeps its store in OUT/store; --store is not used")
    check_resumable_output(args.out, ("store", "report.html"), "reproduce")
    clock = time.perf_counter()
    report = run_reproduction(args.out, quick=args.quick, cluster=cluster_from_args(args), force=args.force,
                              materials=args.material)
    print(f"report: {report} ({time.perf_counter() - clock:.0f} s)")
    return 0
