"""Ctrl-C of ``study`` and ``reproduce``: SIGINT to the process group of a subprocess
ends it with one line and exit status 130, leaves only whole records in the store, and
the rerun recomputes no finished case."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from shoefem.study.store import DONE, ResultStore

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--set", "sector_deg=24", "--set", "rail.length_m=0.024"]


def _finished(store: Path) -> dict[str, bytes]:
    """status.json bytes of every finished record (its finish time: rewritten if recomputed)."""
    if not store.is_dir():
        return {}
    return {p.parent.name: p.read_bytes() for p in store.glob("*/status.json") if not p.parent.name.startswith(".")}


def _interrupt_after(argv, store: Path, records: int, timeout_s: float = 900.0):
    """Start ``shoefem ARGV`` in its own process group, SIGINT the group once ``store``
    holds ``records`` finished records; (exit status, stderr)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen([sys.executable, "-m", "shoefem.cli", *argv], env=env, cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + timeout_s
        while len(_finished(store)) < records:
            assert process.poll() is None, f"ended before the interrupt: {process.communicate()}"
            assert time.monotonic() < deadline, "no record in time"
            time.sleep(0.2)
        os.killpg(process.pid, signal.SIGINT)
        _, err = process.communicate(timeout=120)
        return process.returncode, err
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def _whole_records(store: Path) -> None:
    assert not [p.name for p in store.iterdir() if p.name.startswith(".")]  # no partial record
    records = ResultStore(store)
    for key in records.keys():
        assert records.load(key).status == DONE and records.load(key).table


def _message(err: str) -> str:
    """The interruption's one line: the last of stderr, every line before it a warning the
    Newton engine logged while the cases ran (they start with the load factor)."""
    lines = err.strip().splitlines()
    assert all(line.startswith("load factor ") for line in lines[:-1]), lines
    return lines[-1]


@pytest.mark.slow
def test_study_interrupted_then_resumed(tmp_path):
    out = tmp_path / "study"
    argv = ["study", "--serial", *SMALL, "--rigid-rail", "--steps", "2", "--thickness-m", "0.008", "0.010", "0.012",
            "--out", str(out)]
    status, err = _interrupt_after(argv, out / "store", 1)
    assert status == 130, err
    assert _message(err) == (
        "shoefem study: interrupted; the finished cases are kept in the store; run the same command again to resume")
    _whole_records(out / "store")
    first = _finished(out / "store")
    assert 1 <= len(first) < 3
    done = subprocess.run([sys.executable, "-m", "shoefem.cli", *argv], env={**os.environ, "PYTHONPATH": str(ROOT)},
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    assert f"({3 - len(first)} computed, {len(first)} reused, 0 failed)" in done.stdout
    after = _finished(out / "store")
    assert len(after) == 3 and all(after[key] == value for key, value in first.items())


@pytest.mark.slow
def test_reproduce_interrupted_twice_keeps_its_finished_cases(tmp_path):
    out = tmp_path / "reproduce"
    argv = ["reproduce", "--quick", "--serial", "--out", str(out)]
    status, err = _interrupt_after(argv, out / "store", 1)
    assert status == 130 and _message(err) == (
        "shoefem reproduce: interrupted; the finished cases are kept in the store; run the same command again to "
        "resume"), err
    _whole_records(out / "store")
    first = _finished(out / "store")
    # the rerun goes on from there: interrupted again once one more case is finished
    status, err = _interrupt_after(argv, out / "store", len(first) + 1)
    assert status == 130, err
    _whole_records(out / "store")
    after = _finished(out / "store")
    assert len(after) > len(first) and all(after[key] == value for key, value in first.items())
    assert not (out / "report.html").exists()
