"""Where a ``shoefem`` command's solve spends its time: the engine's parts timed inside the
process (tangent assembly, residuals, the three-field pressure steps, ``constrain``,
PARDISO's factorisations and substitutions), and every linear solve listed with whether it
factorised, its Krylov iterations on a kept factor and the contact state it was passed.

The command runs in this process (``shoefem.cli.main``), its files written as usual; the
wrapped methods only add a clock. The table goes to stderr at the end, the list of solves
with ``--solves``::

    python -m benchmarks.diagnostics.solve_parts [--solves] -- solve --rigid-rail --force-n 50 \\
        --resolution fine --set symmetry=none --out /tmp/fine_whole
"""

from __future__ import annotations

import collections
import sys
import time


def _wrap(owner, name: str, label: str, seconds: dict, calls: dict) -> None:
    function = getattr(owner, name)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            seconds[label] += time.perf_counter() - start
            calls[label] += 1

    setattr(owner, name, timed)


def _state(discrete_state) -> str:
    from shoefem.fe.solve.linear import StartState

    if discrete_state is None:
        return "none"
    if isinstance(discrete_state, StartState):
        return f"start {hash(discrete_state.state) % 10_000:04d}"
    return f"{hash(discrete_state) % 10_000:04d}"


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    solves = "--solves" in argv
    argv = [a for a in argv if a != "--solves"]
    if argv[:1] == ["--"]:
        argv = argv[1:]
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    import shoefem.fe.solve.pardiso as pardiso
    import shoefem.fe.solve.pattern as pattern
    import shoefem.fe.solve.system as system
    from shoefem.cli import main as shoefem_main

    seconds, calls = collections.defaultdict(float), collections.Counter()
    for owner, name, label in ((system.MechanicalSystem, "residual_and_tangent", "tangent assembly"),
                               (system.MechanicalSystem, "residual", "residual"),
                               (system.MechanicalSystem, "pressure_step", "three-field pressure step"),
                               (pattern.Constrainer, "__call__", "constrain"),
                               (pardiso._Pardiso, "factorize", "PARDISO factorisation"),
                               (pardiso._Pardiso, "solve", "PARDISO substitution")):
        _wrap(owner, name, label, seconds, calls)
    listed = []
    solve = pardiso.PardisoSolver.solve

    def listed_solve(self, matrix, rhs, rtol=None, discrete_state=None):
        factorizations, iterations = self.factorizations, self.krylov_iterations
        start = time.perf_counter()
        x = solve(self, matrix, rhs, rtol, discrete_state)
        listed.append((self.factorizations > factorizations, self.krylov_iterations - iterations,
                       time.perf_counter() - start, _state(discrete_state), rtol))
        return x

    pardiso.PardisoSolver.solve = listed_solve
    try:
        return shoefem_main(argv)
    finally:
        if solves:
            for index, (factorised, iterations, spent, state, rtol) in enumerate(listed):
                print(f"solve {index:3d}: {'factorised' if factorised else 'kept factor':11s} CG {iterations:2d} "
                      f"{spent:7.3f} s  state {state:10s} rtol {rtol if rtol is not None else '-'}", file=sys.stderr)
        print(f"{'part':28s} {'seconds':>9s} {'calls':>6s} {'ms per call':>12s}", file=sys.stderr)
        for label in sorted(seconds, key=seconds.get, reverse=True):
            print(f"{label:28s} {seconds[label]:9.2f} {calls[label]:6d} {1e3 * seconds[label] / calls[label]:12.1f}",
                  file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
