"""The result of one run: the JSON record in ``runs/`` and its row in ``results.csv``.

``status`` is one of:

- ``ok``: a solution, checked by :func:`armtable.planners.verify.verify_solution` and valid;
- ``invalid``: a solution the verifier rejects (``error`` holds its reasons; a failed row);
- ``infeasible``: no goal order had a collision-free path;
- ``error``: the run raised (``error`` holds the exception); retried by the next run;
- ``unavailable``: the method cannot run here; never stored (kept for records of older versions).

``ok``, ``invalid`` and ``infeasible`` are final: a rerun of the suite keeps them. Only ``ok``
rows have ``valid`` true.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from armtable.planners.fileio import InputError, write_atomic

__all__ = ["CSV_COLUMNS", "FINAL_STATUSES", "OPTIONAL_COLUMNS", "RECORD_FORMAT", "RunRecord", "read_results",
           "write_results"]  # fmt: skip

RECORD_FORMAT = "armtable-run/1"
FINAL_STATUSES = frozenset({"ok", "invalid", "infeasible"})
_STATUSES = FINAL_STATUSES | {"error", "unavailable"}
#: Columns of results.csv: the issue's ten first, then bookkeeping.
CSV_COLUMNS = (
    "instance", "N", "method", "settings", "seed", "working_time_s", "calc_time_s", "orders_tried", "valid", "error",
    "status", "orders_infeasible", "time_limit_reached", "run_id", "solution", "distribution",
)  # fmt: skip
#: Columns that results.csv files written before them lack (read as empty).
OPTIONAL_COLUMNS = frozenset({"distribution"})


@dataclass(frozen=True)
class RunRecord:
    """One finished (or failed) run. Times in seconds; ``calc_time_s`` = setup + search.

    ``method`` is the method entry's label; ``settings`` the method and SolverOptions fields;
    ``solution`` the solution file relative to the output folder; ``extra`` free-form details
    (setup, search and verify times, collision checks, host, finish time); ``distribution`` the
    instance's record of what its goals were drawn from (None: the default or unknown).
    """

    run_id: str
    instance: str
    n_goals: int
    method: str
    settings: dict[str, Any]
    seed: int
    status: str
    valid: bool
    working_time_s: float | None = None
    calc_time_s: float | None = None
    orders_tried: int | None = None
    orders_infeasible: int | None = None
    time_limit_reached: bool | None = None
    error: str = ""
    solution: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    distribution: str | None = None

    def __post_init__(self) -> None:
        if self.status not in _STATUSES:
            raise ValueError(f"unknown status {self.status!r}")
        if self.valid != (self.status == "ok"):
            raise ValueError(f"valid={self.valid} contradicts status {self.status!r}")

    @property
    def final(self) -> bool:
        return self.status in FINAL_STATUSES

    def to_json(self) -> dict[str, Any]:
        return {"format": RECORD_FORMAT, **asdict(self)}

    @staticmethod
    def from_json(data: Any) -> RunRecord:
        """Read a record written by :meth:`to_json`; ``ValueError`` if it is not one."""
        if not isinstance(data, dict) or data.get("format") != RECORD_FORMAT:
            raise ValueError(f"not an {RECORD_FORMAT} record")
        names = {f.name for f in fields(RunRecord)}
        try:
            return RunRecord(**{k: v for k, v in data.items() if k in names})
        except TypeError as e:
            raise ValueError(str(e)) from None

    def to_row(self) -> dict[str, str]:
        """The results.csv row (strings; empty for missing values)."""
        from armtable.experiments.plan import settings_json

        values = {
            "instance": self.instance, "N": self.n_goals, "method": self.method,
            "settings": settings_json(self.settings), "seed": self.seed, "working_time_s": self.working_time_s,
            "calc_time_s": self.calc_time_s, "orders_tried": self.orders_tried, "valid": self.valid,
            "error": self.error, "status": self.status, "orders_infeasible": self.orders_infeasible,
            "time_limit_reached": self.time_limit_reached, "run_id": self.run_id, "solution": self.solution,
            "distribution": self.distribution,
        }  # fmt: skip
        return {k: _cell(v) for k, v in values.items()}

    @staticmethod
    def from_row(row: dict[str, str], source: str, line: int) -> RunRecord:
        """Parse a results.csv row; a bad cell is an :class:`InputError` naming line and column."""
        p = _RowParser(row, source, line)
        try:
            return RunRecord(
                run_id=p.text("run_id"), instance=p.text("instance"), n_goals=p.integer("N"),
                method=p.text("method"), settings=p.settings(), seed=p.integer("seed"), status=p.text("status"),
                valid=p.boolean("valid"), working_time_s=p.real("working_time_s"),
                calc_time_s=p.real("calc_time_s"), orders_tried=p.integer("orders_tried", True),
                orders_infeasible=p.integer("orders_infeasible", True),
                time_limit_reached=p.boolean("time_limit_reached", True), error=row.get("error") or "",
                solution=row.get("solution") or None, distribution=row.get("distribution") or None,
            )  # fmt: skip
        except ValueError as e:
            raise InputError(source, f"line {line}", str(e)) from None


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value).replace("\n", " ")


class _RowParser:
    def __init__(self, row: dict[str, str], source: str, line: int) -> None:
        self.row, self.source, self.line = row, source, line

    def _error(self, key: str, reason: str) -> InputError:
        return InputError(self.source, f"line {self.line} column {key}", reason)

    def text(self, key: str) -> str:
        value = self.row.get(key)
        if not value:
            raise self._error(key, "missing")
        return value

    def integer(self, key: str, optional: bool = False) -> int | None:
        value = self.row.get(key) or ""
        if not value and optional:
            return None
        try:
            return int(value)
        except ValueError:
            raise self._error(key, f"expected an integer, got {value!r}") from None

    def real(self, key: str) -> float | None:
        value = self.row.get(key) or ""
        if not value:
            return None
        try:
            x = float(value)
        except ValueError:
            raise self._error(key, f"expected a number, got {value!r}") from None
        if not math.isfinite(x):
            raise self._error(key, f"not finite ({value})")
        return x

    def boolean(self, key: str, optional: bool = False) -> bool | None:
        value = (self.row.get(key) or "").lower()
        if not value and optional:
            return None
        if value not in ("true", "false"):
            raise self._error(key, f"expected true or false, got {value!r}")
        return value == "true"

    def settings(self) -> dict[str, Any]:
        try:
            value = json.loads(self.row.get("settings") or "")
        except json.JSONDecodeError:
            raise self._error("settings", "expected compact JSON") from None
        if not isinstance(value, dict):
            raise self._error("settings", "expected a JSON object")
        return value


def write_results(path: str | os.PathLike[str], records: list[RunRecord]) -> Path:
    """Write results.csv atomically, one row per record, in the given order."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(r.to_row() for r in records)
    return write_atomic(path, buffer.getvalue())


def read_results(path: str | os.PathLike[str]) -> list[RunRecord]:
    """Read results.csv; a missing file or a bad row is an :class:`InputError`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "", "no such file (run `experiments run` first)")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or []) and c not in OPTIONAL_COLUMNS]
        if missing:
            raise InputError(path, "header", f"missing columns: {', '.join(missing)}")
        return [RunRecord.from_row(row, str(path), i) for i, row in enumerate(reader, start=2)]
