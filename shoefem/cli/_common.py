"""Argument groups shared by several subcommands, and the output policy (docs/cli.md).

Two policies, one per kind of command:

- ``new``: ``solve``, ``mesh``, ``ride``, ``ride-study``, ``export-lookup``. ``--out``
  must be new or empty (a file: absent); ``--overwrite`` replaces it, whole and only
  once the new results are complete. (``mesh --reference`` regenerates its named files
  in place instead: the repository's ``meshes/`` holds them beside a README.)
- ``resume``: ``study``, ``reproduce``. ``--out`` may hold an earlier run of the same
  command (its ``store/`` is reused, so only missing cases are computed; ``--force``
  recomputes them); any other non-empty folder is refused.
"""

from __future__ import annotations

import argparse
from typing import Sequence

from typing import Any, Mapping

from shoefem.config import build_groups, load_toml


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """``--config FILE.toml`` and repeatable ``--set FIELD=VALUE`` (``shoefem config --show``
    prints the full file a command reads)."""
    command = parser.prog.removeprefix("shoefem ")
    parser.add_argument("--config", metavar="FILE.toml",
                        help=f"TOML file with one table per parameter group (`shoefem config --show {command}` "
                             "prints them all with their defaults)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="FIELD=VALUE",
                        help="override one parameter, FIELD or SECTION.FIELD (SI units); wins over --config "
                             "and the dedicated flags; repeatable")


def params_from_args(args: argparse.Namespace, groups: Sequence[Any],
                     flags: Mapping[str, Mapping[str, Any]] | None = None) -> list:
    """The parameter ``groups`` (classes, or instances to start from) built from the
    command's defaults, its dedicated ``flags`` (``{SECTION: {FIELD: value}}``, only those
    given), ``--config`` and ``--set``, in the given order (:func:`shoefem.config.build_groups`)."""
    return build_groups(groups, load_toml(args.config), args.overrides, flags)


OVERWRITE_HELP = "replace an existing --out (whole, once the new results are complete)"


def add_output_arguments(parser: argparse.ArgumentParser, *, what: str = "DIR", resume: bool = False) -> None:
    """``--out`` with the help text of its policy, and ``--overwrite`` for the ``new`` policy."""
    if resume:
        parser.add_argument("--out", required=True, metavar="DIR",
                            help="output folder: new, empty, or an earlier run of this command, which is "
                                 "resumed (finished cases in DIR/store are reused)")
        return
    parser.add_argument("--out", required=True, metavar=what,
                        help="output folder: new or empty, unless --overwrite" if what == "DIR"
                        else f"output {what}: must not exist, unless --overwrite")
    parser.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)


def check_new_output(out, overwrite: bool) -> None:
    """Refuse an existing non-empty ``--out`` folder unless ``overwrite`` (policy ``new``)."""
    from pathlib import Path

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file, not a folder")
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise ValueError(f"--out {str(out)!r} is not empty; choose a new folder or pass --overwrite")


def check_resumable_output(out, markers: Sequence[str], command: str) -> None:
    """Refuse a non-empty ``--out`` that holds none of ``markers`` (policy ``resume``)."""
    from pathlib import Path

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file, not a folder")
    if out.exists() and any(out.iterdir()) and not any((out / name).exists() for name in markers):
        raise ValueError(f"--out {str(out)!r} is not empty and holds no earlier `shoefem {command}` run "
                         f"(no {' or '.join(markers)}); choose a new folder")
