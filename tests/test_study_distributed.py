"""A real Dask cluster on loopback: `dask scheduler` and two `dask worker` processes;
`shoefem study --scheduler ADDRESS` with one worker killed while it computes a case,
then `--scheduler-file`; every case computed and stored once, with the serial numbers."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from shoefem.study.store import ResultStore, read_table_csv

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
       "OPENBLAS_NUM_THREADS": "1"}
STUDY = ["study", "--set", "sector_deg=24", "--set", "rail.length_m=0.024", "--rigid-rail", "--steps", "2",
         "--thickness-m", "0.008", "0.010", "0.012"]
TIMEOUT_S = 900.0


def _start(argv, log):
    return subprocess.Popen(argv, env=ENV, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _wait_for(condition, what, timeout_s=120.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.2)


def _records(store: Path) -> dict:
    records = ResultStore(store)
    return {key: records.load(key) for key in records.keys()}


def _curves(out: Path) -> dict:
    rows = list(csv.DictReader((out / "cases.csv").open()))
    assert [row["status"] for row in rows] == ["done"] * 3
    return {row["thickness_m"]: read_table_csv(out / "curves" / f"{row['case']}.csv") for row in rows}


@pytest.mark.slow
def test_study_on_a_real_cluster_survives_a_lost_worker(tmp_path):
    from distributed import Client

    processes = []
    log = (tmp_path / "cluster.log").open("w")
    scheduler_file = tmp_path / "scheduler.json"
    try:
        processes.append(_start([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                 "--no-dashboard", "--scheduler-file", str(scheduler_file)], log))
        _wait_for(lambda: scheduler_file.is_file() and scheduler_file.stat().st_size > 0, "the scheduler file")
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = {}
        for name in ("w1", "w2"):
            workers[name] = _start([str(BIN / "dask"), "worker", "--scheduler-file", str(scheduler_file),
                                    "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                    "--name", name], log)
            processes.append(workers[name])
        client = Client(address, timeout=60)
        _wait_for(lambda: len(client.scheduler_info()["workers"]) == 2, "two workers")
        serial = tmp_path / "serial"
        done = subprocess.run([sys.executable, "-m", "shoefem.cli", *STUDY, "--serial", "--out", str(serial)],
                              env=ENV, cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT_S)
        assert done.returncode == 0, done.stderr

        # --scheduler ADDRESS; kill the worker that computes a case while it computes it
        first = tmp_path / "address"
        study = subprocess.Popen([sys.executable, "-m", "shoefem.cli", *STUDY, "--scheduler", address,
                                  "--out", str(first)], env=ENV, cwd=ROOT, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, start_new_session=True)
        processes.append(study)

        def busy_worker():
            names = {addr: info["name"] for addr, info in client.scheduler_info()["workers"].items()}
            for addr, keys in client.processing().items():
                if any(str(key).startswith("shoefem-case-") for key in keys):
                    return names.get(addr)
            return None

        _wait_for(lambda: busy_worker() is not None, "a case on a worker", TIMEOUT_S)
        victim = busy_worker()
        time.sleep(1.0)  # well inside the case (seconds long)
        assert len(_records(first / "store")) < 3
        workers[victim].kill()
        workers[victim].wait(timeout=60)
        out, err = study.communicate(timeout=TIMEOUT_S)
        assert study.returncode == 0, err
        assert "(3 computed, 0 reused, 0 failed)" in out
        assert len(client.scheduler_info()["workers"]) == 1

        # --scheduler-file, on the surviving worker
        second = tmp_path / "file"
        done = subprocess.run([sys.executable, "-m", "shoefem.cli", *STUDY, "--scheduler-file", str(scheduler_file),
                               "--out", str(second)], env=ENV, cwd=ROOT, capture_output=True, text=True,
                              timeout=TIMEOUT_S)
        assert done.returncode == 0 and "(3 computed, 0 reused, 0 failed)" in done.stdout, done.stderr
        client.close()

        for folder in (first, second):
            records = _records(folder / "store")
            assert len(records) == 3 and all(r.status == "done" for r in records.values())
            assert not [p.name for p in (folder / "store").iterdir() if p.name.startswith(".")]
            assert set(records) == set(_records(serial / "store"))   # the same keys: code and cases
            for thickness, table in _curves(folder).items():
                reference = _curves(serial)[thickness]
                # one thread everywhere: the same sums in the same order
                for name in ("deflection_m", "force_n", "tangent_stiffness_n_per_m"):
                    np.testing.assert_array_equal(table[name], reference[name])
    finally:
        for process in reversed(processes):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=60)
        log.close()
