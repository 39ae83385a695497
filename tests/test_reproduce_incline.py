"""Figure 12's inclined rail read both ways: the verdict of check_incline_axis, the extra
case of reproduce, and the FE along-inclined rail (or its clear refusal)."""

import dataclasses

import pytest

from shoefem.cli import main
from shoefem.reproduce.pipeline import ReproducePlan, add_along_incline
from shoefem.reproduce.checks import CurvePoint, check_incline_axis
from shoefem.study.cases import build_fe_study


def _point(k):
    return CurvePoint(deflection_m=50.0 / k, secant_stiffness_n_per_m=k, max_slope_n_per_m=k, power_exponent=1.2,
                      deformation_m=1e-3)


def test_verdict_names_the_reading_that_fits():
    (only_along,) = check_incline_axis(_point(1e5), _point(0.8e5), _point(0.99e5))
    assert only_along.reproduced is True
    assert "inclined across: 20.00% from flat, inclined along: 1.00% from flat" in only_along.evidence
    assert only_along.evidence.endswith("the statement fits the rail inclined along only")
    (both,) = check_incline_axis(_point(1e5), _point(1.02e5), _point(0.99e5))
    assert both.reproduced is True and both.evidence.endswith("fits both readings")
    (neither,) = check_incline_axis(_point(1e5), _point(1.2e5), _point(0.9e5))
    assert neither.reproduced is False and neither.evidence.endswith("fits neither reading")
    (missing,) = check_incline_axis(_point(1e5), _point(1e5), None)
    assert missing.reproduced is None and "inclined along" in missing.evidence


def test_reproduce_adds_the_along_case():
    plan = ReproducePlan.preset(True)
    cases, paths = build_fe_study(plan.base, plan.axes, sweeps=True)
    more, more_paths = add_along_incline(cases, paths)
    assert more[:len(cases)] == cases and len(more) == len(cases) + 1
    (inclined,) = [c for c in cases if c.rail.shape == "inclined"]
    assert more[-1] == dataclasses.replace(inclined, rail=dataclasses.replace(inclined.rail, incline_axis="along"))
    assert more_paths == {**paths, "incline_axis": "rail.incline_axis"}


SOLVE = ["solve", "--set", "sector_deg=24", "--set", "rail.length_m=0.024", "--rigid-rail", "--approach-m", "2e-4",
         "--steps", "2", *[item for key, value in dict(lining_width_elements=4, lining_radial_elements=3,
                                                         lining_contact_element_m=1e-3,
                                                         lining_growth_ratio=1.5).items()
                           for item in ("--set", f"{key}={value}")]]


@pytest.mark.slow
def test_along_inclined_rail_barely_changes_the_stiffness(tmp_path):
    import json

    forces = {}
    for name, extra in (("flat", []), ("along", ["--rail-shape", "inclined", "--set", "incline_axis=along"])):
        assert main([*SOLVE, *extra, "--out", str(tmp_path / name)]) == 0
        forces[name] = json.loads((tmp_path / name / "summary.json").read_text())["force_n"]
    # the tread is a cylinder about x: the along-inclined face touches it as the flat one does, turned
    # by 1 deg; pushed along z the rail approaches the face normal by d cos(1 deg)
    assert forces["along"] == pytest.approx(forces["flat"], rel=0.02)


