"""The result store: keys, atomic records, read-back, code version."""

import dataclasses
import json

import numpy as np
import pytest

from shoefem.study.store import DONE, FAILED, ResultStore, case_key, code_version, read_table_csv, write_table_csv
from shoefem.study.cases import FECase, RideCase, run_fe_case, run_ride_case


def test_key_depends_on_every_parameter_function_and_code_version():
    base = FECase()
    thicker = dataclasses.replace(base, lining=dataclasses.replace(base.lining, thickness_m=0.012))
    rubbing = dataclasses.replace(base, contact=dataclasses.replace(base.contact, friction_coefficient=0.4))
    keys = {case_key(base, run_fe_case), case_key(thicker, run_fe_case), case_key(rubbing, run_fe_case),
            case_key(base, run_ride_case), case_key(base, run_fe_case, version="0.0.0+other")}
    assert len(keys) == 5
    assert case_key(FECase(), run_fe_case) == case_key(base, run_fe_case)  # equal parameters, equal key
    assert code_version().startswith(__import__("shoefem").__version__ + "+")


def test_record_round_trips_at_full_precision(tmp_path):
    store = ResultStore(tmp_path / "store")
    table = {"approach_m": np.array([0.0, 1 / 3, 2 / 3]), "force_n": np.array([0.0, np.pi, np.e])}
    store.save("abc", {"case": {"x": 1}}, summary={"k_n_per_m": 1 / 7}, table=table, seconds=0.5)
    record = store.load("abc")
    assert record.status == DONE and record.summary == {"k_n_per_m": 1 / 7} and record.seconds == 0.5
    for name, column in table.items():
        assert np.array_equal(record.table[name], column)
    assert store.keys() == ["abc"] and store.keys(FAILED) == []


def test_failed_record_keeps_message_and_traceback(tmp_path):
    store = ResultStore(tmp_path)
    store.save("bad", {"case": {}}, error="ValueError: width_m too small", traceback="Traceback ...")
    record = store.load("bad")
    assert record.status == FAILED and "width_m" in record.error and record.traceback.startswith("Traceback")
    assert not (tmp_path / "bad" / "result.json").exists()


def test_overwrite_replaces_the_record_and_leaves_no_temporaries(tmp_path):
    store = ResultStore(tmp_path)
    store.save("k", {}, summary={"v": 1.0})
    store.save("k", {}, summary={"v": 2.0})
    assert store.load("k").summary == {"v": 2.0}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k"]


def test_unfinished_temporaries_are_not_records(tmp_path):
    store = ResultStore(tmp_path)
    partial = tmp_path / ".k.1234.partial"
    partial.mkdir()
    (partial / "params.json").write_text(json.dumps({}))
    (tmp_path / "nostatus").mkdir()  # a directory without status.json is not finished
    assert store.keys() == [] and store.load("nostatus") is None and store.status("k") is None


def test_table_csv_with_header_lines(tmp_path):
    path = tmp_path / "t.csv"
    write_table_csv(path, {"a_m": [1.0, 2.5]}, ["case x {}"])
    assert path.read_text().startswith("# case x {}\na_m\n")
    assert np.array_equal(read_table_csv(path)["a_m"], [1.0, 2.5])
    with pytest.raises(ValueError, match="differ in length"):
        write_table_csv(path, {"a": [1.0], "b": [1.0, 2.0]})


def test_ride_case_params_are_json(tmp_path):
    assert case_key(RideCase(), run_ride_case) != case_key(RideCase(preload_n=40.0), run_ride_case)
