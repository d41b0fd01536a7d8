"""A placement run: differential evolution over base poses, each batch solved in parallel.

Every base the optimiser asks for is answered, in this order, by the folder's records
(:class:`~armtable.experiments.placement.records.EvalLog`), by the planner-side checks that prove
it infeasible without solving (:mod:`armtable.planners.placement.base`), or by a run of the
method: the moved instance is written to a temporary folder and solved as a
:class:`~armtable.experiments.plan.RunSpec` through an experiments backend (this process, local
workers or Ray), which also verifies the plan. The instance's own base is the first point asked
when it lies in the region, so the best base is never worse than it.

Files in the output folder (all written atomically, the CSV appended row by row):
``placement.json`` (the settings), ``evaluations.csv``, ``best_instance.json`` and
``best_solution.json`` (rewritten whenever the best improves), ``summary.json`` and
``heatmap.png`` (at the end, also after Ctrl-C or the time limit). Nothing is written until the
first feasible base is found; if the first batch has none, :class:`NoReachableBaseError` is raised.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armtable.experiments.placement.records import (
    PLACEMENT_FORMAT,
    EvalLog,
    EvalRecord,
    base_key,
    check_settings,
    record_dict,
    write_settings,
)
from armtable.experiments.plan import RunSpec
from armtable.experiments.suite import InstanceRef
from armtable.experiments.worker import RunResult, execute_run
from armtable.planners.fileio import InputError, write_atomic, write_json
from armtable.planners.placement import (
    BasePose,
    PlacementError,
    StopSearch,
    base_in_table,
    base_pose,
    infeasible_objective,
    move_base,
    search_box,
    unreachable_goals,
)
from armtable.planners.problem.instance import Instance, load_instance

__all__ = ["NoReachableBaseError", "PlacementResult", "PlacementRun", "PlacementSettings"]


class NoReachableBaseError(InputError):
    """The first batch of bases was infeasible throughout (nothing has been written)."""


@dataclass(frozen=True)
class PlacementSettings:
    """What defines a placement search (stored in ``placement.json``).

    ``x``, ``y``: ranges (m) of the base origin; ``yaw``: range (rad) or None (the instance's
    yaw, fixed); ``options``: the method's option fields other than their defaults (and the
    seed); ``popsize``: differential evolution's population per dimension; ``home``: how the
    home follows the base (:data:`~armtable.planners.placement.base.HOME_MODES`).
    """

    instance: Instance
    x: tuple[float, float]
    y: tuple[float, float]
    yaw: tuple[float, float] | None
    method: str
    options: dict[str, Any]
    seed: int
    popsize: int
    home: str = "joints"

    def instance_sha256(self) -> str:
        return hashlib.sha256(json.dumps(self.instance.to_dict(), sort_keys=True).encode()).hexdigest()

    def to_json(self) -> dict[str, Any]:
        return {
            "format": PLACEMENT_FORMAT, "instance": self.instance.name, "instance_sha256": self.instance_sha256(),
            "x": list(self.x), "y": list(self.y), "yaw": None if self.yaw is None else list(self.yaw),
            "method": self.method, "options": dict(sorted(self.options.items())), "seed": self.seed,
            "popsize": self.popsize, "home": self.home,
        }  # fmt: skip

    @property
    def bounds(self) -> list[tuple[float, float]]:
        return [self.x, self.y] + ([self.yaw] if self.yaw is not None else [])

    def pose(self, point: np.ndarray) -> BasePose:
        """The base of an optimiser point ``(D,)``, rounded to the record key."""
        yaw = point[2] if self.yaw is not None else base_pose(self.instance.cell).yaw
        return BasePose(*base_key(point[0], point[1], yaw))

    def start_point(self) -> list[float] | None:
        """The instance's own base as an optimiser point, or None if it lies outside the region."""
        start = base_pose(self.instance.cell)
        point = [start.x, start.y] + ([start.yaw] if self.yaw is not None else [])
        inside = all(lo <= v <= hi for v, (lo, hi) in zip(point, self.bounds, strict=True))
        return point if inside else None


@dataclass
class PlacementResult:
    """The outcome: the best record (None if no feasible base), the start base's record (None if
    outside the region), points asked, evaluated in this run, why the search stopped."""

    best: EvalRecord | None
    start: EvalRecord | None
    asked: int
    evaluated: int
    stop: str
    files: list[Path] = field(default_factory=list)


class PlacementRun:
    """One placement search into ``out`` with ``backend`` (an experiments backend).

    ``budget``: most bases asked (recorded ones count); ``time_limit``: seconds for the whole
    search (checked between evaluations); ``progress``: a printer of one-line messages.
    """

    def __init__(self, settings: PlacementSettings, out: str | Path, backend: Any, *, budget: int,
                 time_limit: float, progress: Callable[[str], None] | None = None) -> None:  # fmt: skip
        self.settings, self.out, self.backend = settings, Path(out), backend
        self.budget, self.time_limit = budget, time_limit
        self.say = progress or (lambda message: None)
        self.log = EvalLog(self.out)
        self.resumed = check_settings(self.out, settings.to_json())
        self._pending: list[EvalRecord] = []  # rows held until the first feasible base
        self._best: tuple[float, int, EvalRecord] | None = None
        self._best_files: tuple[dict, dict] | None = None
        self._start_record: EvalRecord | None = None
        self._asked = self._evaluated = self._batches = self._answered = 0
        self._clock = time.monotonic()
        start = settings.start_point()
        self._start_key = None if start is None else settings.pose(np.asarray(start)).as_tuple()
        if self.resumed:
            self.log.open()

    # ------------------------------------------------------------------ records
    def _record(self, record: EvalRecord, seq: int, files: tuple[dict, dict] | None = None) -> None:
        """Keep ``record`` (asked as number ``seq``): best files first, then the CSV row."""
        if record.key == self._start_key:
            self._start_record = record
        if record.feasible and (self._best is None or (record.objective, seq) < self._best[:2]):
            self._best = (record.objective, seq, record)
            if files is not None:
                self._best_files = files
                if self.log.is_open:
                    self._write_best(*files)
        if self.log.is_open:
            self.log.append(record)
        else:
            self._pending.append(record)
            if record.feasible:
                self._commit()

    def _commit(self) -> None:
        """The first feasible base: create the folder's files and write what was held back."""
        write_settings(self.out, self.settings.to_json())
        self.log.open()
        if self._best_files is not None:
            self._write_best(*self._best_files)
        for record in self._pending:
            self.log.append(record)
        self._pending.clear()

    def _write_best(self, instance: dict, solution: dict) -> None:
        write_json(self.out / "best_instance.json", instance)
        write_json(self.out / "best_solution.json", solution)

    # ------------------------------------------------------------------ one batch
    def _precheck(self, pose: BasePose) -> tuple[Instance | None, EvalRecord | None]:
        """The moved instance, or a final record where the base is infeasible without solving."""
        start = time.perf_counter()
        n = self.settings.instance.n_goals
        try:
            moved = move_base(self.settings.instance, pose, self.settings.home)
        except PlacementError as e:
            return None, self._plain(pose, "no_home", infeasible_objective(n, blocked=True), 0, start, str(e))
        if base_in_table(moved.cell):
            return None, self._plain(pose, "in_table", infeasible_objective(n, blocked=True), 0, start,
                                     "the base stands in the table")  # fmt: skip
        missing = unreachable_goals(moved)
        if missing.any():
            first = moved.goals[int(np.argmax(missing))].id
            reason = f"{int(missing.sum())} goal(s) without a valid configuration, e.g. {first}"
            return None, self._plain(pose, "unreachable", infeasible_objective(n, int(missing.sum())),
                                     int(missing.sum()), start, reason)  # fmt: skip
        return moved, None

    @staticmethod
    def _plain(pose: BasePose, status: str, objective: float, unreachable: int, start: float,
               reason: str) -> EvalRecord:  # fmt: skip
        return EvalRecord(pose.x, pose.y, pose.yaw, objective, math.nan, False, unreachable, status,
                          time.perf_counter() - start, reason)  # fmt: skip

    def _spec(self, moved: Instance, pose: BasePose, folder: Path) -> RunSpec:
        data = json.dumps(moved.to_dict(), indent=1)
        digest = hashlib.sha256(data.encode()).hexdigest()
        path = write_atomic(folder / f"{digest[:16]}.json", data)
        ref = InstanceRef("file", moved.name, moved.n_goals, path=str(path), sha256=digest)
        settings = {"method": self.settings.method, **self.settings.options}
        run_id = f"{moved.name}-base-{digest[:12]}"
        return RunSpec(run_id, ref, self.settings.method, settings, self.settings.seed)

    def _from_result(self, pose: BasePose, result: RunResult) -> EvalRecord:
        r, n = result.record, self.settings.instance.n_goals
        ok = r.status == "ok" and r.valid
        t = float(r.working_time_s) if ok else math.nan
        calc = float(r.calc_time_s) if r.calc_time_s is not None else math.nan
        objective = t if ok else infeasible_objective(n)
        reason = "" if ok else str(r.error or r.status)
        return EvalRecord(pose.x, pose.y, pose.yaw, objective, t, ok, 0, r.status, calc, reason[:200])

    def _say(self, record: EvalRecord, cached: bool = False) -> None:
        self._answered += 1
        best = f"{self._best[0]:.4f} s" if self._best else "none"
        what = f"T = {record.working_time_s:.4f} s" if record.feasible else f"{record.status} ({record.reason})"
        self.say(f"[{time.monotonic() - self._clock:7.1f} s] base {self._answered}/{self.budget} "
                 f"({record.x_m:.4f}, {record.y_m:.4f}) m, yaw {record.yaw_rad:.4f}: {what}"
                 f"{' (recorded)' if cached else ''}; best {best}")  # fmt: skip

    def _check_time(self) -> None:
        if time.monotonic() - self._clock > self.time_limit:
            raise StopSearch("time limit")

    def evaluate(self, points: np.ndarray) -> np.ndarray:
        """Objectives ``(S,)`` (s) of the optimiser's points ``(S, D)``, solving only unrecorded bases."""
        self._check_time()
        poses = [self.settings.pose(p) for p in np.atleast_2d(points)]
        first = self._batches == 0
        self._batches += 1
        answers: dict[tuple[float, float, float], EvalRecord] = {}
        seqs = {}
        jobs: dict[str, tuple[BasePose, int, Instance, RunSpec]] = {}
        with tempfile.TemporaryDirectory(prefix="armtable-placement-") as tmp:
            for pose in poses:
                key, seq = pose.as_tuple(), self._asked
                self._asked += 1
                if key in answers or key in seqs:
                    continue
                seqs[key] = seq
                if key in self.log.records:
                    answers[key] = record = self.log.records[key]
                    self._record_cached(record, seq)
                    continue
                moved, record = self._precheck(pose)
                if record is not None:
                    answers[key] = record
                    self._evaluated += 1
                    self._record(record, seq)
                    self._say(record)
                    continue
                spec = self._spec(moved, pose, Path(tmp))
                jobs[spec.run_id] = (pose, seq, moved, spec)
            with contextlib.closing(self.backend.run([job[3] for job in jobs.values()])) as results:
                for result in results:
                    pose, seq, moved, _ = jobs[result.record.run_id]
                    record = self._from_result(pose, result)
                    answers[pose.as_tuple()] = record
                    self._evaluated += 1
                    files = (moved.to_dict(), result.solution) if record.feasible else None
                    self._record(record, seq, files)
                    self._say(record)
                    self._check_time()
        if first:
            if not any(r.feasible for r in answers.values()) and not self.log.is_open:
                raise NoReachableBaseError("<command line>", "--x/--y", _no_base_reason(list(answers.values())))
        return np.array([answers[p.as_tuple()].objective for p in poses])

    def _record_cached(self, record: EvalRecord, seq: int) -> None:
        if record.key == self._start_key:
            self._start_record = record
        if record.feasible and (self._best is None or (record.objective, seq) < self._best[:2]):
            self._best = (record.objective, seq, record)
            self._best_files = None
        self._say(record, cached=True)

    # ------------------------------------------------------------------ the search
    def run(self) -> PlacementResult:
        """Search until the budget, convergence, the time limit or Ctrl-C; write the final files.

        Raises :class:`NoReachableBaseError` (nothing written) if the first batch has no feasible base.
        After Ctrl-C the files of the best so far are written and ``stop`` is ``"interrupted"``.
        """
        s = self.settings
        try:
            outcome = search_box(s.bounds, self.evaluate, budget=self.budget, seed=s.seed, popsize=s.popsize,
                                 x0=s.start_point())  # fmt: skip
            stop = outcome.stop
        except KeyboardInterrupt:
            stop = "interrupted"
        finally:
            self.log.close()
        result = PlacementResult(self._best[2] if self._best else None, self._start_record, self._asked,
                                 self._evaluated, stop)  # fmt: skip
        if self._best is not None and (self.log.path.exists() or self.resumed):
            result.files = self._finish(result)
        return result

    def _finish(self, result: PlacementResult) -> list[Path]:
        """The best files (solved again if the records' best is not the one on disk), summary, heat map."""
        from armtable.experiments.placement.heatmap import write_heatmap
        from armtable.planners.cell.model import default_cell

        best = result.best
        assert best is not None
        on_disk = self.out / "best_instance.json"
        pose = BasePose(*best.key)
        if not on_disk.exists() or base_key(*base_pose(load_instance(on_disk).cell).as_tuple()) != best.key:
            moved = move_base(self.settings.instance, pose, self.settings.home)
            with tempfile.TemporaryDirectory(prefix="armtable-placement-") as tmp:
                again = execute_run(self._spec(moved, pose, Path(tmp)))
            if again.solution is None:
                raise RuntimeError(f"the best base {best.key} gave no solution when solved again")
            self._write_best(moved.to_dict(), again.solution)
        start = result.start
        gain = None if start is None or not start.feasible else start.working_time_s - best.working_time_s
        summary = {
            **self.settings.to_json(), "format": "armtable-placement-summary/1",
            "best": record_dict(best), "start": None if start is None else record_dict(start),
            "improvement_s": gain,
            "bases_asked": result.asked, "evaluated_this_run": result.evaluated, "stop": result.stop,
            "budget": self.budget,
        }  # fmt: skip
        write_json(self.out / "summary.json", summary)
        paper = default_cell().arm.base_position
        records = list(EvalLog(self.out).records.values())
        write_heatmap(self.out / "heatmap.png", records, self.settings, start=base_pose(self.settings.instance.cell),
                      paper=(paper[0], paper[1]), best=best)  # fmt: skip
        names = ("placement.json", "evaluations.csv", "best_instance.json", "best_solution.json", "summary.json",
                 "heatmap.png")  # fmt: skip
        return [self.out / n for n in names]


def _no_base_reason(records: list[EvalRecord]) -> str:
    counts: dict[str, int] = {}
    for r in records:
        counts[r.status] = counts.get(r.status, 0) + 1
    listing = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in sorted(counts.items()))
    return f"no reachable base found: the first {len(records)} bases of the search are all infeasible ({listing})"
