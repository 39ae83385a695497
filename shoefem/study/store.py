"""A resumable on-disk store of finished study cases.

Every case is kept in a directory named by its key, a hash of everything that decides
its result: the case's parameters (a dataclass, as JSON), the name of the case function
and the code version (``shoefem.__version__`` plus a hash of the package's computing
sources, :func:`code_version`). Editing the solver therefore starts a fresh set of keys
instead of silently reusing stale numbers.

Layout of ``ROOT/<key>/``::

    params.json    key, function, code version, the case's parameters
    result.json    the result's summary (scalars) and wall time, s
    table.csv      the result's table (e.g. the force-deflection curve), full precision
    status.json    {"status": "done" | "failed", "error", "traceback", "finished_utc"}

A record is written into a hidden temporary directory beside it and moved into place
with one ``os.replace``, so a crash leaves either the old record, the new one or a
hidden temporary directory that is ignored (and swept on the next write of that key):
never a half-written record that looks finished.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import functools
import hashlib
import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any, Mapping, NamedTuple

import numpy as np

import shoefem

KEY_LENGTH = 16
PRESENTATION_MODULES = frozenset({"study/store.py", "study/runner.py", "study/output.py", "report.py", "reproduce/pipeline.py",
                                  "reproduce/checks.py", "reproduce/figures.py", "study/optimize.py",
                                  "study/optimize_output.py"})
DONE, FAILED = "done", "failed"


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``__version__`` plus the first 12 hex digits of a hash of the package sources.

    Left out are the modules that only orchestrate or present results and so cannot
    change a case's numbers (:data:`PRESENTATION_MODULES`, the command line).
    """
    package = Path(shoefem.__file__).parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        relative = path.relative_to(package).as_posix()
        if relative.startswith("cli/") or relative in PRESENTATION_MODULES:
            continue
        digest.update(relative.encode() + b"\0" + path.read_bytes() + b"\0")
    return f"{shoefem.__version__}+{digest.hexdigest()[:12]}"


def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {field.name: _jsonable(getattr(value, field.name)) for field in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(key): _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def case_params(case: Any) -> dict[str, Any]:
    """The case's parameters as a JSON-ready dict (nested dataclasses become tables)."""
    return {"type": type(case).__name__, **_jsonable(case)}


def function_name(function) -> str:
    return f"{function.__module__}.{function.__qualname__}"


def case_key(case: Any, function, version: str | None = None) -> str:
    """The store key of ``case`` computed by ``function`` under the code ``version``."""
    text = json.dumps({"case": case_params(case), "function": function_name(function),
                       "code": version or code_version()}, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:KEY_LENGTH]


class StoredCase(NamedTuple):
    """A record read back from the store; ``table`` maps column names to arrays."""

    key: str
    status: str
    params: dict
    summary: dict
    table: dict[str, np.ndarray]
    seconds: float
    error: str
    traceback: str


def write_table_csv(path: Path, table: Mapping[str, np.ndarray], header_lines=()) -> None:
    """Columns of equal length as CSV at full double precision (``#`` header lines first)."""
    names = list(table)
    columns = [np.asarray(table[name]).ravel() for name in names]
    if len({column.size for column in columns}) > 1:
        raise ValueError(f"table columns differ in length: {[c.size for c in columns]}")
    with path.open("w", newline="") as stream:
        for line in header_lines:
            stream.write(f"# {line}\n")
        writer = csv.writer(stream)
        writer.writerow(names)
        for row in zip(*columns):
            writer.writerow([repr(float(x)) if isinstance(x, (float, np.floating)) else x for x in row])


def read_table_csv(path: Path) -> dict[str, np.ndarray]:
    """The inverse of :func:`write_table_csv` for numeric tables."""
    with path.open(newline="") as stream:
        rows = list(csv.reader(line for line in stream if not line.startswith("#")))
    if not rows:
        return {}
    names, data = rows[0], rows[1:]
    return {name: np.array([float(row[i]) for row in data]) for i, name in enumerate(names)}


class ResultStore:
    """Finished cases under ``root``, one directory per key (see the module docstring)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def path(self, key: str) -> Path:
        return self.root / key

    def status(self, key: str) -> str | None:
        """``"done"``, ``"failed"`` or ``None`` (not stored)."""
        try:
            return json.loads((self.path(key) / "status.json").read_text())["status"]
        except (FileNotFoundError, json.JSONDecodeError, KeyError):
            return None

    def keys(self, status: str | None = None) -> list[str]:
        """Stored keys (hidden temporaries excluded), optionally of one status."""
        found = sorted(p.name for p in self.root.iterdir() if p.is_dir() and not p.name.startswith("."))
        return [key for key in found if self.status(key) is not None
                and (status is None or self.status(key) == status)]

    def load(self, key: str) -> StoredCase | None:
        """The record of ``key``, or ``None`` if there is none."""
        status_file = self.path(key) / "status.json"
        if not status_file.is_file():
            return None
        folder = self.path(key)
        status = json.loads(status_file.read_text())
        result = json.loads((folder / "result.json").read_text()) if (folder / "result.json").is_file() else {}
        table = read_table_csv(folder / "table.csv") if (folder / "table.csv").is_file() else {}
        return StoredCase(key=key, status=status["status"], params=json.loads((folder / "params.json").read_text()),
                          summary=result.get("summary", {}), table=table, seconds=float(result.get("seconds", 0.0)),
                          error=status.get("error", ""), traceback=status.get("traceback", ""))

    def save(self, key: str, params: Mapping, *, summary: Mapping | None = None,
             table: Mapping[str, np.ndarray] | None = None, seconds: float = 0.0,
             error: str = "", traceback: str = "") -> Path:
        """Write one record atomically; ``error`` non-empty marks it failed."""
        temporary = self.root / f".{key}.{uuid.uuid4().hex}.partial"
        temporary.mkdir()
        try:
            status = {"status": FAILED if error else DONE, "error": error, "traceback": traceback,
                      "finished_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
            (temporary / "params.json").write_text(json.dumps(_jsonable(params), indent=2) + "\n")
            if not error:
                (temporary / "result.json").write_text(
                    json.dumps({"summary": _jsonable(summary or {}), "seconds": seconds}, indent=2) + "\n")
                write_table_csv(temporary / "table.csv", table or {})
            (temporary / "status.json").write_text(json.dumps(status, indent=2) + "\n")
            self._replace(temporary, self.path(key))
        finally:
            shutil.rmtree(temporary, ignore_errors=True)
        return self.path(key)

    def _replace(self, temporary: Path, target: Path) -> None:
        # os.replace cannot move a directory over a non-empty one: move the old aside first.
        if target.exists():
            old = self.root / f".{target.name}.{uuid.uuid4().hex}.old"
            os.replace(target, old)
            os.replace(temporary, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(temporary, target)

    def remove(self, key: str) -> None:
        shutil.rmtree(self.path(key), ignore_errors=True)
