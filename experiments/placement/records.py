"""The records of a placement run in its folder: ``evaluations.csv`` and ``placement.json``.

``evaluations.csv`` gets one row per evaluated base as soon as it finishes (flushed and synced),
so a killed run loses only the evaluations in flight; a rerun reads the rows back and answers
the bases already recorded from them. Coordinates are rounded to :data:`KEY_DIGITS` decimals
before a base is evaluated and written with ``repr``, so a base read back is the same float key.
A row cut short by a kill (no final newline) is dropped when the file is opened again.

``placement.json`` holds the arguments that define the search (instance digest, region, method
and options, seed, population, home mode); a rerun in the same folder with other ones is refused.
The budget, time limit, workers and backend only say how far and how fast it goes, so a rerun may
change them (a larger budget goes on from the records).
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from armtable.planners.fileio import InputError, read_json, write_json

__all__ = ["CSV_COLUMNS", "CSV_NAME", "KEY_DIGITS", "PLACEMENT_FORMAT", "SETTINGS_NAME", "EvalLog", "EvalRecord",
           "base_key", "check_settings", "record_dict", "write_settings"]  # fmt: skip

PLACEMENT_FORMAT = "armtable-placement/1"
CSV_NAME = "evaluations.csv"
SETTINGS_NAME = "placement.json"
#: Decimals a base coordinate is rounded to before it is evaluated (1 micrometre, 1 microradian).
KEY_DIGITS = 6
#: Statuses of an evaluation; all but ``error`` are final (kept by a rerun).
STATUSES = ("ok", "invalid", "infeasible", "unreachable", "in_table", "no_home", "error")


def base_key(x: float, y: float, yaw: float) -> tuple[float, float, float]:
    """The base ``(x, y, yaw)`` (m, m, rad) rounded to :data:`KEY_DIGITS`: what is evaluated and recorded."""
    return (round(float(x), KEY_DIGITS), round(float(y), KEY_DIGITS), round(float(yaw), KEY_DIGITS))


@dataclass(frozen=True)
class EvalRecord:
    """One evaluated base: pose (m, m, rad), objective (s), T (s, NaN if none), verdicts, times (s).

    ``status``: ``ok`` (a plan, verified), ``invalid`` (the verifier rejected the plan),
    ``infeasible`` (no collision-free plan), ``unreachable`` (goals without a valid candidate),
    ``in_table`` (the base stands in the table), ``no_home`` (the home pose collides or is
    unreachable), ``error`` (the run raised; evaluated again by a rerun).
    """

    x_m: float
    y_m: float
    yaw_rad: float
    objective: float
    working_time_s: float
    feasible: bool
    unreachable_goals: int
    status: str
    calc_time_s: float
    reason: str = ""

    @property
    def key(self) -> tuple[float, float, float]:
        return (self.x_m, self.y_m, self.yaw_rad)

    def row(self) -> list[str]:
        out = []
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool):
                out.append("true" if v else "false")
            else:
                out.append(repr(v) if isinstance(v, float) else str(v))
        return out

    @staticmethod
    def from_row(row: dict[str, str], source: str, line: int) -> EvalRecord:
        """Parse a row of ``evaluations.csv``; InputError naming the line and column if it is damaged."""
        values: dict[str, Any] = {}
        for f in fields(EvalRecord):
            text = row.get(f.name)
            if text is None:
                raise InputError(source, f"line {line}: {f.name}", "missing")
            try:
                if f.type == "bool":
                    if text not in ("true", "false"):
                        raise ValueError(f"expected true or false, got {text[:20]!r}")
                    values[f.name] = text == "true"
                elif f.type == "int":
                    values[f.name] = int(text)
                elif f.type == "float":
                    values[f.name] = float(text)
                    if f.name != "working_time_s" and not math.isfinite(values[f.name]):
                        raise ValueError("not a finite number")
                else:
                    values[f.name] = text
            except ValueError as e:
                raise InputError(source, f"line {line}: {f.name}", str(e)) from None
        if values["status"] not in STATUSES:
            raise InputError(source, f"line {line}: status", f"unknown status {values['status'][:20]!r}")
        record = EvalRecord(**values)
        if record.key != base_key(*record.key):
            raise InputError(source, f"line {line}: x_m", "base not rounded as this version writes it")
        return record


CSV_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(EvalRecord))


class EvalLog:
    """``evaluations.csv`` of a folder: the records read back, and appends as evaluations finish.

    Nothing is written before :meth:`open` (a run that fails its first batch writes nothing).
    """

    def __init__(self, folder: Path) -> None:
        self.path = Path(folder) / CSV_NAME
        self.records: dict[tuple[float, float, float], EvalRecord] = {}
        self._file: io.TextIOWrapper | None = None
        if self.path.exists():
            self._read()

    def _read(self) -> None:
        text = self.path.read_text()
        if text and not text.endswith("\n"):  # a row cut short by a kill
            text = text[: text.rfind("\n") + 1]
        reader = csv.DictReader(io.StringIO(text))
        if text and tuple(reader.fieldnames or ()) != CSV_COLUMNS:
            raise InputError(self.path, "header", f"expected columns {','.join(CSV_COLUMNS)}")
        for i, row in enumerate(reader, start=2):
            record = EvalRecord.from_row(row, str(self.path), i)
            if record.status != "error":
                self.records[record.key] = record
        self._text = text

    @property
    def is_open(self) -> bool:
        return self._file is not None

    def open(self) -> None:
        """Start appending (cutting a damaged last row; writing the header to a new file)."""
        if self._file is not None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            with open(self.path, "r+") as f:
                f.truncate(len(self._text.encode()))
            self._file = open(self.path, "a", newline="")
        else:
            self._file = open(self.path, "w", newline="")
            csv.writer(self._file, lineterminator="\n").writerow(CSV_COLUMNS)
            self._sync()

    def _sync(self) -> None:
        assert self._file is not None
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, record: EvalRecord) -> None:
        """Record ``record`` (an ``error`` one is written but not kept as an answer)."""
        if self._file is None:
            raise RuntimeError("EvalLog.append before open")
        csv.writer(self._file, lineterminator="\n").writerow(record.row())
        self._sync()
        if record.status != "error":
            self.records[record.key] = record

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def check_settings(folder: Path, settings: dict[str, Any]) -> bool:
    """True if ``folder`` already holds a run of ``settings`` (False: a new folder, or an empty one).

    InputError if it holds a run of other settings, or files that are not a placement run's.
    """
    path = Path(folder) / SETTINGS_NAME
    if path.exists():
        stored = read_json(path)
        if not isinstance(stored, dict):
            raise InputError(path, "", "expected a JSON object")
        for key in sorted(set(stored) | set(settings)):
            if stored.get(key) != settings.get(key):
                raise InputError(path, key, f"this folder holds a run with {key} = {_short(stored.get(key))}, "
                                 f"not {_short(settings.get(key))}: give another --out")  # fmt: skip
        return True
    if Path(folder).is_dir() and any(Path(folder).iterdir()):
        raise InputError(folder, "--out", f"folder is not empty and holds no {SETTINGS_NAME}: give another --out")
    return False


def write_settings(folder: Path, settings: dict[str, Any]) -> None:
    """Write ``placement.json`` (atomically)."""
    write_json(Path(folder) / SETTINGS_NAME, settings)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def record_dict(record: EvalRecord) -> dict[str, Any]:
    """``record`` as a JSON-ready dict (NaN T as None)."""
    out = asdict(record)
    if not math.isfinite(out["working_time_s"]):
        out["working_time_s"] = None
    return out
