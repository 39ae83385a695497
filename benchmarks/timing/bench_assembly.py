"""The roller's tangent assembly at each mesh preset: time per tangent (assembly,
``constrain`` and PARDISO's data gather, as the Newton engine runs them before a
factorisation), per residual (a line-search trial), and the peak resident memory of the
model plus its tangents.

Each preset runs in its own process (its peak memory is its own): reference roller, rigid
flat rail, study rubber, mixed formulation. The state is the unloaded lining with the rail
pushed ``--approach-m`` into it (the contact term is active on the penetrated tread
nodes): the element kernels cost the same at every state. No factorisation is made
(PARDISO's analysis and factor are its own memory, not the assembly's): the gather is
``_Pardiso.factorize`` with MKL's phases left out. As in the engine, the last tangent
and its constrained copy are still held while the next one is assembled.

    python -m benchmarks.timing.bench_assembly [--presets coarse fine] [--study] [--repeat 5]
        [--out benchmarks/out/assembly]

Prints, per preset: DOFs, stored entries of the tangent, model build time, the median
and best time of ``repeat`` tangents, residuals and three-field pressure steps
(``MechanicalSystem.pressure_step``), and the peak RSS after the build and at the end.

``--peer DIR`` runs the same in a checkout of another revision beside this one (``git
worktree add DIR REV``), the two alternating ``--rounds`` times per preset, and prints
the ratio peer / this of the best times (> 1: this revision is faster)::

    python -m benchmarks.timing.bench_assembly --presets coarse fine --peer /tmp/peer --rounds 3
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.common import machine_record

ROOT = Path(__file__).resolve().parents[2]


def _peak_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 ** 2


def run_one(preset: str, repeat: int, approach_m: float) -> dict:
    """Build the preset's roller and time its tangents and residuals in this process."""
    import numpy as np

    from shoefem.fe.contact.params import ContactParams
    from shoefem.fe.geometry.params import LiningParams, RailParams
    from shoefem.fe.mesh.density import MeshSettings
    from shoefem.fe.mesh.builders import build_lining_mesh
    from shoefem.fe.solve.pardiso import _Pardiso
    from shoefem.fe.solve.pattern import constrain
    from shoefem.fe.materials.library import get_material
    from shoefem.fe.models.roller import build_roller_model
    from shoefem.threads import kernel_threads, serial_openblas

    start = time.perf_counter()
    lining = LiningParams()
    mesh = build_lining_mesh(lining, MeshSettings.preset(preset))
    model = build_roller_model(mesh, None, lining=lining, rail=RailParams(), material=get_material("study-rubber"),
                               contact=ContactParams())
    system = model.system
    built_s, built_gb = time.perf_counter() - start, _peak_gb()
    u = np.zeros(system.n_dofs)
    gather = _Pardiso(symmetric=True)
    gather._call = lambda phase, rhs: None      # the data path of factorize(), without MKL's phases
    tangent_s, residual_s = [], []
    with serial_openblas():                     # as in the engine's solves
        previous = None                         # the engine holds the last K and its constrained copy
        for _ in range(repeat):
            begin = time.perf_counter()
            R, K = system.residual_and_tangent(u, approach_m)
            constrained = constrain(K, system.fixed)
            gather.factorize(constrained)
            tangent_s.append(time.perf_counter() - begin)
            previous = (K, constrained)
        entries = previous[0].nnz
        del previous, K, constrained
        for _ in range(repeat):
            begin = time.perf_counter()
            system.residual(u, approach_m, with_scale=True)
            residual_s.append(time.perf_counter() - begin)
        du = 1e-6 * np.random.default_rng(0).standard_normal(system.n_dofs)
        pressure_s = []
        for _ in range(repeat):
            begin = time.perf_counter()
            system.pressure_step(u, du, 1.0, None)
            pressure_s.append(time.perf_counter() - begin)
    active = int(np.count_nonzero(model.contact.compute_result(u, approach_m).pressure_pa > 0.0))
    return {
        "preset": preset, "lining_hexahedra": int(mesh.nelements), "dofs": int(system.n_dofs),
        "tangent_entries": int(entries), "contact_nodes_pressed": active,
        "kernel_threads": kernel_threads(), "build_s": round(built_s, 2),
        "tangent_median_s": round(float(np.median(tangent_s)), 4), "tangent_best_s": round(min(tangent_s), 4),
        "residual_median_s": round(float(np.median(residual_s)), 4), "residual_best_s": round(min(residual_s), 4),
        "pressure_step_median_s": round(float(np.median(pressure_s)), 4),
        "pressure_step_best_s": round(min(pressure_s), 4),
        "peak_rss_after_build_gb": round(built_gb, 3), "peak_rss_gb": round(_peak_gb(), 3),
        "repeat": repeat, "load_average": os.getloadavg(), "machine": machine_record(),
    }


def _measure(tree: Path, preset: str, args) -> dict:
    """One preset's record from a ``--one`` process in ``tree`` (this checkout or the peer)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run([sys.executable, "-m", "benchmarks.timing.bench_assembly", "--one", preset,
                           "--repeat", str(args.repeat), "--approach-m", repr(args.approach_m)],
                          capture_output=True, text=True, cwd=tree, env=env)
    if done.returncode != 0:
        raise RuntimeError(f"bench_assembly --one {preset} failed in {tree}:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _line(name: str, record: dict) -> str:
    pressure = record.get("pressure_step_median_s")
    pressure = "" if pressure is None else f" {pressure:7.3f}s ({record['pressure_step_best_s']:.3f})"
    return (f"{name:14s} {record['dofs']:9,d} {record['tangent_entries']:11,d} {record['build_s']:6.1f}s "
            f"{record['tangent_median_s']:7.3f}s ({record['tangent_best_s']:.3f}) "
            f"{record['residual_median_s']:7.3f}s ({record['residual_best_s']:.3f}){pressure} "
            f"{record['peak_rss_gb']:7.2f}GB")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=["coarse", "fine"])
    parser.add_argument("--study", action="store_true", help="also the study preset (524,799 DOFs, ~4 GB)")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--approach-m", type=float, default=3e-4)
    parser.add_argument("--peer", type=Path, help="a checkout of another revision, timed beside this one")
    parser.add_argument("--rounds", type=int, default=2, help="with --peer: alternations per preset")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "out" / "assembly")
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(run_one(args.one, args.repeat, args.approach_m)))
        return 0
    if args.peer is not None and not (args.peer / "benchmarks" / "timing" / "bench_assembly.py").is_file():
        parser.error(f"--peer {args.peer}: not a checkout of this project (no benchmarks/timing/bench_assembly.py)")
    presets = list(args.presets) + (["study"] if args.study and "study" not in args.presets else [])
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"{'run':14s} {'DOFs':>9s} {'entries':>11s} {'build':>7s} {'tangent':>16s} {'residual':>16s} "
          f"{'pressure step':>16s} {'peak RSS':>9s}")
    trees = {"this": ROOT} if args.peer is None else {"this": ROOT, "peer": args.peer.resolve()}
    for preset in presets:
        records = {name: [] for name in trees}
        try:
            for _ in range(args.rounds if args.peer is not None else 1):
                for name, tree in trees.items():
                    records[name].append(_measure(tree, preset, args))
                    print(_line(f"{preset} {name}", records[name][-1]), flush=True)
        except RuntimeError as error:
            print(error, file=sys.stderr)
            return 1
        out = {"preset": preset, "this": records["this"], "machine": machine_record()}
        if args.peer is not None:
            out["peer"], out["peer_tree"] = records["peer"], str(trees["peer"])
            ratios = {}
            for key in ("tangent_best_s", "residual_best_s", "pressure_step_best_s"):
                if all(key in r for r in records["this"] + records["peer"]):
                    ratios[key] = round(min(r[key] for r in records["peer"]) / min(r[key] for r in records["this"]), 3)
            out["ratio_peer_over_this"] = ratios
            print(f"{preset}: peer / this (best) " + ", ".join(f"{k.replace('_best_s', '')} {v:.2f}"
                                                            for k, v in ratios.items()), flush=True)
        (args.out / f"{preset}.json").write_text(json.dumps(out, indent=1))
    print(f"(median and best of {args.repeat}; tangent = residual_and_tangent + constrain + PARDISO's data gather; "
          f"load average {os.getloadavg()[0]:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
