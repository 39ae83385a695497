"""Active guides against the passive shoe on the reference car at 6 m/s, at a 10 N force limit.

The figures are kept in tests/data/control_reduction.json (parameters and source there);
this test recomputes them and checks both the reduction and the stored numbers.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from shoefem.dynamics.control import ControlParams
from shoefem.dynamics.ride_run import run_ride

DATA = json.loads((Path(__file__).parent / "data" / "control_reduction.json").read_text())


@pytest.fixture(scope="module")
def passive():
    return run_ride().metrics


def _name(case):
    return f"{case['control']['controller']}-{case['control']['lqr_state']}"


@pytest.mark.parametrize("case", DATA["cases"], ids=_name)
def test_active_guides_cut_pp_and_a95(case, passive):
    control = ControlParams(**case["control"])
    ride = run_ride(control=control)
    pp, a95 = ride.metrics.pp_max_m_s2, ride.metrics.a95_m_s2
    assert passive.pp_max_m_s2 == pytest.approx(DATA["passive"]["pp_max_m_s2"], rel=1e-9)
    # at least a halving of both ride figures, with the force within its limit
    assert pp < 0.5 * passive.pp_max_m_s2 and a95 < 0.5 * passive.a95_m_s2
    assert np.abs(ride.actuator_force_n).max() <= control.actuator_force_limit_n * (1 + 1e-12)
    assert 1 - pp / passive.pp_max_m_s2 == pytest.approx(case["pp_reduction"], rel=1e-6)
    assert 1 - a95 / passive.a95_m_s2 == pytest.approx(case["a95_reduction"], rel=1e-6)
    assert ride.actuator_summary()["actuator_force_rms_n"] == pytest.approx(case["actuator_force_rms_n"], rel=1e-6)
