"""The study's conclusion from the optimiser: k_g and c_g of the reference car.

    python benchmarks/optimize_reference_car.py OUT_DIR

Only k_g and c_g are free (the lining, its C10 and the preload stay at the reference
design); the lining curve is the FE curve of the small 24-degree sector mesh of
tests/test_contact_roller.py on a rigid rail (fast; the default problem uses the coarse
preset). Writes the optimiser's output into OUT_DIR and prints reference and optimum.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from shoefem.study.optimize import OptimizeParams, OptimizeSettings, build_problem, solve_optimum  # noqa: E402
from shoefem.study.optimize_output import export_optimum  # noqa: E402
from test_optimize_scaling import LINING, RAIL, SMALL  # noqa: E402

if __name__ == "__main__":
    out = Path(sys.argv[1])
    params = OptimizeParams(thickness_samples_m=(0.010,), c10_pa_bounds=(), preload_n_bounds=())
    settings = OptimizeSettings(executor="serial", fe_steps=6)
    problem = build_problem(params, settings, store=out / "store", lining=LINING, rail=RAIL, mesh=SMALL)
    result = solve_optimum(problem)
    export_optimum(result, problem, out)
    for label, evaluation in (("reference", result.reference), ("optimum", result.optimum)):
        design = evaluation.design
        print(f"{label}: k_g {design.shoe_spring_stiffness_n_per_m:.5g} N/m, c_g "
              f"{design.shoe_spring_damping_n_s_per_m:.5g} N s/m, A95 {evaluation.objective_m_s2:.4g} m/s^2, "
              + ", ".join(f"{name} {item['value']:.4g} (limit {item['limit']:.4g})"
                          for name, item in evaluation.constraints.items()))
    print(f"{len(result.evaluations)} designs, {result.seconds:.0f} s: {result.message}")
