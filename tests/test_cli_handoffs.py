"""The designer's loop as a user runs it, in-process: solve -> ride --lining-table
curve.csv, solve -> export-lookup -> ride, study -> export-lookup -> ride --case; and the
same inputs giving the same bytes (curve.csv, lookup.csv, cases.csv, metrics.json)."""

import csv
import json
from pathlib import Path

import pytest

from shoefem.cli import main

# a small lining sector over a short rail on a mesh coarser than the coarse preset
SMALL = ["--set", "sector_deg=24", "--set", "rail.length_m=0.024"]
TINY_MESH = [item for key, value in dict(
    lining_width_elements=4, lining_radial_elements=3, lining_contact_element_m=1e-3, lining_growth_ratio=1.5,
    rail_width_elements=4, rail_side_elements=1, rail_depth_elements=1, rail_contact_element_m=1e-3,
    rail_growth_ratio=1.6).items() for item in ("--set", f"{key}={value}")]
SOLVE = ["solve", *SMALL, *TINY_MESH, "--rigid-rail", "--approach-m", "2e-4", "--steps", "2"]
# the tiny sector carries ~15 N at 0.2 mm: a small preload keeps the ride inside the table
RIDE = ["ride", "--preload-n", "3", "--duration-s", "2.5", "--seed", "4"]


def _bytes(path):
    return path.read_bytes()


@pytest.mark.slow
def test_solve_to_ride_directly_and_through_the_lookup(tmp_path):
    for name in ("a", "b"):
        assert main([*SOLVE, "--out", str(tmp_path / name)]) == 0
    assert _bytes(tmp_path / "a" / "curve.csv") == _bytes(tmp_path / "b" / "curve.csv")
    header = (tmp_path / "a" / "curve.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["step", "deflection_m", "force_n", "tangent_stiffness_n_per_m"]

    # solve -> ride: curve.csv as it is
    assert main([*RIDE, "--lining-table", str(tmp_path / "a" / "curve.csv"), "--out", str(tmp_path / "r1")]) == 0
    assert main([*RIDE, "--lining-table", str(tmp_path / "a" / "curve.csv"), "--out", str(tmp_path / "r2")]) == 0
    assert _bytes(tmp_path / "r1" / "metrics.json") == _bytes(tmp_path / "r2" / "metrics.json")

    # solve -> lookup (the export-lookup format) -> ride: the same curve, the same ride
    for name in ("a", "b"):
        assert main(["export-lookup", str(tmp_path / name), "--out", str(tmp_path / f"lookup_{name}")]) == 0
    for suffix in (".csv", ".json"):
        assert _bytes(tmp_path / f"lookup_a{suffix}") == _bytes(tmp_path / f"lookup_b{suffix}")
    for suffix in (".csv", ".json"):
        assert main([*RIDE, "--lining-table", str(tmp_path / f"lookup_a{suffix}"),
                     "--out", str(tmp_path / f"r{suffix}")]) == 0
        assert _bytes(tmp_path / f"r{suffix}" / "metrics.json") == _bytes(tmp_path / "r1" / "metrics.json")
    # ... and the solve folder itself
    assert main([*RIDE, "--lining-table", str(tmp_path / "a"), "--out", str(tmp_path / "r_dir")]) == 0
    assert _bytes(tmp_path / "r_dir" / "metrics.json") == _bytes(tmp_path / "r1" / "metrics.json")
    entry = json.loads((tmp_path / "lookup_a.json").read_text())["cases"][0]
    rows = (tmp_path / "a" / "curve.csv").read_text().splitlines()[1:]
    assert entry["params"]["case"]["rigid_rail"] is True and len(entry["deflection_m"]) == len(rows)
    assert entry["deflection_m"] == [float(row.split(",")[1]) for row in rows]
    # an existing lookup is not replaced without --overwrite
    assert main(["export-lookup", str(tmp_path / "a"), "--out", str(tmp_path / "lookup_a")]) == 2
    assert main(["export-lookup", str(tmp_path / "a"), "--out", str(tmp_path / "lookup_a"), "--overwrite"]) == 0


@pytest.mark.slow
def test_study_to_lookup_to_ride_case_and_same_bytes(tmp_path, capsys):
    study = ["study", "--serial", *SMALL, "--rigid-rail", "--steps", "2", "--set", "approach_m=2e-4",
             "--set", "control=displacement", "--thickness-m", "0.008", "0.010"]
    for name in ("s1", "s2"):  # separate stores: both compute
        assert main([*study, "--out", str(tmp_path / name)]) == 0
    assert _bytes(tmp_path / "s1" / "cases.csv") == _bytes(tmp_path / "s2" / "cases.csv")
    # the rerun into s1 resumes: nothing recomputed, the same table
    before = _bytes(tmp_path / "s1" / "cases.csv")
    capsys.readouterr()
    assert main([*study, "--out", str(tmp_path / "s1")]) == 0
    assert "(0 computed, 2 reused, 0 failed)" in capsys.readouterr().out
    assert _bytes(tmp_path / "s1" / "cases.csv") == before
    for name in ("s1", "s2"):
        assert main(["export-lookup", str(tmp_path / name), "--out", str(tmp_path / f"lookup_{name}")]) == 0
    assert _bytes(tmp_path / "lookup_s1.csv") == _bytes(tmp_path / "lookup_s2.csv")
    rows = list(csv.DictReader((tmp_path / "s1" / "cases.csv").open()))
    assert [row["thickness_m"] for row in rows] == ["0.008", "0.01"] and "wall_time_s" not in rows[0]
    # study -> ride --case: each case's own lining
    metrics = {}
    for row in rows:
        out = tmp_path / f"ride_{row['thickness_m']}"
        assert main([*RIDE, "--lining-table", str(tmp_path / "lookup_s1.csv"), "--case", row["case"],
                     "--out", str(out)]) == 0
        metrics[row["thickness_m"]] = json.loads((out / "metrics.json").read_text())
        # the study folder itself is a lining table too
        assert main([*RIDE, "--lining-table", str(tmp_path / "s1"), "--case", row["case"],
                     "--out", str(out) + "_dir"]) == 0
        assert _bytes(Path(str(out) + "_dir") / "metrics.json") == _bytes(out / "metrics.json")
    assert metrics["0.008"]["pp_max_m_s2"] != metrics["0.01"]["pp_max_m_s2"]
    # a study does not write into a folder of something else
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main([*study, "--out", str(other)]) == 2
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


def test_a_solve_folder_is_a_lookup_table(tmp_path):
    import hashlib

    import numpy as np

    from shoefem.study.lookup import load_lookup, solve_lookup_entries

    folder = tmp_path / "solve"
    folder.mkdir()
    (folder / "case.toml").write_text('[case]\nmaterial = "study-rubber"\nrigid_rail = true\n')
    (folder / "curve.csv").write_text("step,deflection_m,force_n,tangent_stiffness_n_per_m,newton_iterations\n"
                                      "0,0.0,0.0,1000.0,0\n1,0.001,2.0,3000.0,4\n2,0.002,6.0,5000.0,3\n")
    (entry,) = solve_lookup_entries(folder)
    assert entry.case == hashlib.sha256((folder / "case.toml").read_bytes()).hexdigest()[:16]
    assert entry.params == {"case": {"material": "study-rubber", "rigid_rail": True}}
    np.testing.assert_array_equal(entry.tangent_stiffness_n_per_m, [1000.0, 3000.0, 5000.0])
    for source in (folder, folder / "curve.csv"):
        curve = load_lookup(source)
        np.testing.assert_array_equal(curve.deflection_m, [0.0, 0.001, 0.002])
        np.testing.assert_array_equal(curve.force_n, [0.0, 2.0, 6.0])
    assert main(["export-lookup", str(folder), "--out", str(tmp_path / "lookup")]) == 0
    assert f"{entry.case},0.002,6.0,5000.0" in (tmp_path / "lookup.csv").read_text()
    np.testing.assert_array_equal(load_lookup(tmp_path / "lookup.json", case=entry.case).force_n, [0.0, 2.0, 6.0])
    (folder / "curve.csv").unlink()
    assert main(["export-lookup", str(folder), "--out", str(tmp_path / "other")]) == 2
