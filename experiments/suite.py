"""Experiment suites: which instances, which methods with which settings, which seeds.

A suite is a small YAML file (copy one of ``experiments/suites/*.yaml`` to start)::

    name: my-suite                 # optional; default: the file name
    description: free text         # optional
    time_limit: 60                 # optional; s per run, default for every method (default 1200)
    seeds: [0, 1, 2]               # optional; solver seeds (LKH), default [0]
    instances:                     # required, non-empty
      - obj1                       # a paper object obj1..obj6, or a path to an instance JSON file
      - file: my/instance.json     # an instance file (relative paths: from the YAML's folder)
      - random: {goals: [25, 50], seeds: [1, 2, 3], random_spin: false}
      - random: {goals: [40], seeds: [1], random_spin: true, face_weights: "top=1,-x=3,-y=2"}
    methods:                       # required, non-empty
      - gm                         # a method of Table II with the suite's settings
      - method: rs_dm1             # a method with its own SolverOptions fields (s, rad)
        label: rs_dm1_fast         # optional; default: the method name; unique in the suite
        time_limit: 30             # any field of armtable.planners.methods.paper.SolverOptions but method, seed
        one_branch: true
        max_orders: 10
      - method: joint              # joint (armtable.planners.methods.joint.JointOptions fields), robotsp (seed,
        max_kicks: 50              #   tsp) or gtsp (armtable.planners.methods.gtsp.GtspOptions)
        tsp: ortools               # every method: lkh (default) or ortools, the LKH-free mode
      - agent: agents/checkpoints/pointer_attention.pt  # an agent checkpoint or run folder of
        label: pointer             #   `armtable train` (read weights-only: a .zip needs its .policy.pt
                                   #   beside it; suites cannot unpickle), or a baseline order: nearest_neighbour,
        placement: dm              #   clustered_lkh, matrix_lkh, greedy_move; optional: placement (a
        decode: sample             #   method of Table II; default gm, "agent" (its own path) for a
        samples: 16                #   TableAngle agent and greedy_move), decode (greedy or sample),
        improve: 2opt              #   samples (default 16), improve (2opt: 2-opt on the cheapest-move
        select: rs_dm1             #   matrix before placement; not with placement "agent"), select
                                   #   (the pointer's choice among samples: matrix or a Table II method's T),
                                   #   tsp (lkh or ortools: the TSP solver of clustered_lkh and matrix_lkh)

A run's settings (results.csv, run id) are the method, its time limit, and each other
option field whose value differs from its default (:func:`armtable.planners.methods.registry.method_fields`).

``random`` makes one instance per (goals, seed) pair with
:func:`armtable.planners.problem.generator.random_instance`, named ``random_n<N>_s<seed>``. Every problem is a
one-line :class:`armtable.planners.fileio.InputError` naming the file, the field and the reason.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from armtable.experiments.fields import Fields
from armtable.planners.fileio import InputError
from armtable.planners.problem.generator import MAX_GOALS, MAX_SEED

__all__ = ["BUILTIN_SUITES", "InstanceRef", "MethodSpec", "Suite", "load_suite", "parse_suite"]

#: Folder of the suites shipped with the package.
BUILTIN_SUITES = Path(__file__).with_name("suites")
_DEFAULT_TIME_LIMIT = 1200.0
_TOP = ("name", "description", "time_limit", "seeds", "instances", "methods")
_MINIMUM = {"max_orders": 1}
_AGENT = ("agent", "label", "placement", "decode", "samples", "improve", "select", "tsp")
_RANDOM = ("goals", "seeds", "random_spin", "face_weights")


@dataclass(frozen=True)
class InstanceRef:
    """Where a run's instance comes from; small and picklable, built in the worker.

    kind : ``"paper"`` (``name`` is obj1..obj6), ``"file"`` (``path``, its ``sha256``) or
        ``"random"`` (``seed``, ``random_spin``, ``face_weights``: ``"FACE=W,..."`` as in
        ``armtable generate random --face-weights``, or None for even faces).
    n_goals : N, known before the instance is built (the generator's input for ``"random"``).
    """

    kind: str
    name: str
    n_goals: int
    path: str | None = None
    sha256: str | None = None
    seed: int | None = None
    random_spin: bool = False
    face_weights: str | None = None

    def key(self) -> dict[str, Any]:
        """What identifies the instance in a run id (a file by its contents, not its place)."""
        if self.kind == "paper":
            return {"paper": self.name}
        if self.kind == "file":
            return {"file": self.name, "sha256": self.sha256}
        key = {"goals": self.n_goals, "seed": self.seed, "random_spin": self.random_spin}
        if self.face_weights is not None:  # absent for even faces: the run ids of earlier suites stay
            key["face_weights"] = self.face_weights
        return {"random": key}

    def build(self):  # -> armtable.planners.problem.instance.Instance
        """The instance itself (generated or loaded)."""
        import numpy as np

        from armtable.planners.problem.generator import paper_instance, parse_face_weights, random_instance
        from armtable.planners.problem.instance import load_instance

        if self.kind == "paper":
            return paper_instance(self.name)
        if self.kind == "file":
            return load_instance(self.path)
        rng = np.random.default_rng(self.seed)
        weights = None if self.face_weights is None else parse_face_weights(self.face_weights)
        return random_instance(self.n_goals, rng, name=self.name, random_spin=self.random_spin, face_weights=weights)


@dataclass(frozen=True)
class MethodSpec:
    """One method entry: a planner method with its SolverOptions fields, or an agent checkpoint.

    ``options`` holds ``time_limit`` and the other SolverOptions fields set to a value other than
    their default (the seed comes from the suite's seeds).
    """

    label: str
    method: str | None = None
    options: dict[str, Any] = field(default_factory=dict)
    agent: str | None = None
    agent_sha256: str | None = None

    def settings(self) -> dict[str, Any]:
        """The run settings written to results.csv: ``{"method": ..., <options>}`` or ``{"agent": ..., <options>}``."""
        if self.agent is not None:
            return {"agent": self.agent, **self.options}
        return {"method": self.method, **self.options}

    def key(self) -> dict[str, Any]:
        """What identifies the entry in a run id: its settings and, for a checkpoint, the weights' digest.

        A checkpoint retrained in place gets new run ids, so a resumed suite folder reruns its
        runs instead of keeping those of the old weights.
        """
        if self.agent_sha256 is None:
            return self.settings()
        return {**self.settings(), "agent_sha256": self.agent_sha256}


@dataclass(frozen=True)
class Suite:
    """A parsed suite; ``source`` is the YAML file it came from."""

    name: str
    source: str
    instances: tuple[InstanceRef, ...]
    methods: tuple[MethodSpec, ...]
    seeds: tuple[int, ...] = (0,)
    description: str = ""

    def with_overrides(self, *, time_limit: float | None = None, seeds: int | None = None) -> Suite:
        """The suite with every method's time limit set to ``time_limit`` and seeds ``0..seeds-1``."""
        if time_limit is not None and not time_limit > 0:
            raise InputError("<command line>", "--time-limit", f"must be > 0 s, got {time_limit}")
        if seeds is not None and seeds < 1:
            raise InputError("<command line>", "--seeds", f"must be >= 1, got {seeds}")
        methods = self.methods
        if time_limit is not None:
            methods = tuple(
                m if m.agent else dataclasses.replace(m, options={**m.options, "time_limit": float(time_limit)})
                for m in methods
            )
        return dataclasses.replace(self, methods=methods, seeds=self.seeds if seeds is None else tuple(range(seeds)))


def load_suite(arg: str) -> Suite:
    """A built-in suite by name (``paper``, ``learning``) or a suite YAML file by path."""
    builtin = BUILTIN_SUITES / f"{arg}.yaml"
    path = builtin if ("/" not in arg and not arg.endswith((".yaml", ".yml")) and builtin.exists()) else Path(arg)
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in BUILTIN_SUITES.glob("*.yaml")))
        raise InputError(arg, "SUITE", f"no such file, and not a built-in suite ({known})")
    try:
        import yaml
    except ImportError:  # a declared dependency of the experiments extra
        raise InputError(path, "", "reading suites needs PyYAML: pip install 'armtable[experiments]'") from None
    try:
        data = yaml.safe_load(path.read_text())
    except UnicodeDecodeError as e:
        raise InputError(path, "", f"not UTF-8 text ({e.reason})") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1} column {mark.column + 1}" if mark else ""
        raise InputError(path, where, f"invalid YAML: {getattr(e, 'problem', None) or e}") from None
    return parse_suite(data, str(path), default_name=path.stem)


def parse_suite(data: Any, source: str, *, default_name: str = "suite") -> Suite:
    """Validate a suite mapping read from ``source`` (see the module docstring)."""
    f = Fields(data, source, "", _TOP)
    time_limit = f.number("time_limit", _DEFAULT_TIME_LIMIT)
    base = Path(source).parent
    instances: list[InstanceRef] = []
    for where, item in f.items("instances"):
        instances.extend(_parse_instance(item, source, where, base))
    _check_unique([i.name for i in instances], source, "instances", "instance name")
    methods = [_parse_method(item, source, where, time_limit) for where, item in f.items("methods")]
    _check_unique([m.label for m in methods], source, "methods", "label")
    settings = [repr(sorted(m.settings().items())) for m in methods]
    for i, s in enumerate(settings):
        if s in settings[:i]:
            raise InputError(source, f"methods[{i}]", f"same method and settings as methods[{settings.index(s)}]")
    return Suite(
        name=f.string("name", default_name),
        source=source,
        instances=tuple(instances),
        methods=tuple(methods),
        seeds=f.integers("seeds", [0], maximum=MAX_SEED),
        description=str(f.get("description", "") or "").strip(),
    )


def _check_unique(names: list[str], source: str, key: str, what: str) -> None:
    seen: set[str] = set()
    for i, n in enumerate(names):
        if n in seen:
            raise InputError(source, f"{key}[{i}]", f"duplicate {what} {n!r}")
        seen.add(n)


def _parse_instance(item: Any, source: str, where: str, base: Path) -> list[InstanceRef]:
    from armtable.planners.problem.generator import PAPER_OBJECTS

    if isinstance(item, str):
        if item in PAPER_OBJECTS:
            return [InstanceRef("paper", item, PAPER_OBJECTS[item][0])]
        return [_file_instance(item, source, where, base)]
    if isinstance(item, dict) and len(item) == 1 and "file" in item:
        return [_file_instance(Fields(item, source, where, ("file",)).string("file"), source, where, base)]
    if isinstance(item, dict) and len(item) == 1 and "random" in item:
        r = Fields(item["random"], source, f"{where}.random", _RANDOM)
        spin = r.boolean("random_spin", False)
        weights = r.get("face_weights")
        if weights is not None:
            from armtable.planners.problem.generator import parse_face_weights

            if not isinstance(weights, str):
                raise InputError(source, f"{where}.random.face_weights", f"expected 'FACE=W,...', got {weights!r}")
            try:
                parse_face_weights(weights)
            except ValueError as exc:
                raise InputError(source, f"{where}.random.face_weights", str(exc)) from None
        refs = []
        for n in r.integers("goals", minimum=1, maximum=MAX_GOALS):
            for seed in r.integers("seeds", minimum=0, maximum=MAX_SEED):
                name = f"random_n{n}_s{seed}" + ("_uneven" if weights else "") + ("_spin" if spin else "")
                refs.append(InstanceRef("random", name, n, seed=seed, random_spin=spin, face_weights=weights))
        return refs
    raise InputError(source, where, "expected a paper object name, a file path, {file: PATH} or {random: {...}}")


def _file_instance(text: str, source: str, where: str, base: Path) -> InstanceRef:
    from armtable.planners.problem.instance import load_instance

    path = Path(text).expanduser()
    path = path if path.is_absolute() else base / path
    if not path.is_file():
        raise InputError(source, where, f"{text!r} is neither a paper object (obj1..obj6) nor an existing file")
    instance = load_instance(path)  # its own InputError names the instance file and field
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    return InstanceRef("file", instance.name, instance.n_goals, path=str(path.resolve()), sha256=digest)


def _parse_agent(a: Fields) -> MethodSpec:
    """An ``agent:`` entry; the checkpoint is loaded here, so a bad one fails before any run."""
    from armtable.agents.evaluate import AGENT_PLACEMENT, IMPROVEMENTS, resolve_placement
    from armtable.agents.policies import DECODES, resolve_planner

    spec = a.string("agent")
    options: dict[str, Any] = {}
    select = None
    if "select" in a.data:
        from armtable.agents.policies import SELECTIONS

        select = options["select"] = a.string("select")
        if select not in SELECTIONS:
            raise a.error("select", f"must be one of {', '.join(SELECTIONS)}, got {select!r}")
    tsp = None
    if "tsp" in a.data:
        from armtable.planners.ordering import check_tsp

        try:
            tsp = options["tsp"] = check_tsp(a.string("tsp"))
        except ValueError as exc:
            raise a.error("tsp", str(exc)) from None
    try:
        planner = resolve_planner(spec, select=select, tsp=tsp)
    except ValueError as exc:
        bad = "select" if "select is for" in str(exc) else "tsp" if "tsp is for" in str(exc) else "agent"
        raise a.error(bad, str(exc)) from None
    placement = resolve_placement(planner, None)
    if "placement" in a.data:
        options["placement"] = a.string("placement")
        try:
            placement = resolve_placement(planner, options["placement"])
        except ValueError as exc:
            raise a.error("placement", str(exc)) from None
    if "decode" in a.data:
        options["decode"] = a.string("decode")
        if options["decode"] not in DECODES:
            raise a.error("decode", f"must be {' or '.join(DECODES)}, got {options['decode']!r}")
    if "samples" in a.data:
        options["samples"] = a.integer("samples", None, minimum=1, maximum=10_000)
    if "improve" in a.data:
        options["improve"] = a.string("improve")
        if options["improve"] not in IMPROVEMENTS:
            raise a.error("improve", f"must be {' or '.join(IMPROVEMENTS)}, got {options['improve']!r}")
        if placement == AGENT_PLACEMENT:
            raise a.error("improve", f"{planner.name} places the goals itself: its order cannot be improved")
    return MethodSpec(label=a.string("label", Path(spec).stem), agent=spec, options=options,
                      agent_sha256=_weights_digest(planner))  # fmt: skip


def _weights_digest(planner: Any) -> str | None:
    """The SHA-256 (16 hex digits) of the file an agent's weights were read from; None for a baseline."""
    path = getattr(planner, "path", None)
    if path is None:
        return None
    from armtable.agents.policy_file import policy_path

    path = Path(path)
    read = policy_path(path) if path.suffix == ".zip" and policy_path(path).is_file() else path
    return hashlib.sha256(read.read_bytes()).hexdigest()[:16]


def _parse_method(item: Any, source: str, where: str, time_limit: float) -> MethodSpec:
    from armtable.planners.methods.registry import ALL_METHODS, make_options, method_fields

    if isinstance(item, str):
        item = {"method": item}
    if isinstance(item, dict) and "agent" in item:
        return _parse_agent(Fields(item, source, where, _AGENT))
    method = item.get("method") if isinstance(item, dict) else None
    fields = method_fields(method if method in ALL_METHODS else "gm")  # an unknown method: reported below
    m = Fields(item, source, where, ("method", "label", *fields))
    method = m.string("method")
    if method not in ALL_METHODS:
        raise m.error("method", f"unknown method {method!r}; known: {', '.join(ALL_METHODS)} (or an agent entry)")
    options: dict[str, Any] = {}
    if "time_limit" in fields:  # robotsp has none: one LKH tour and one DM
        options["time_limit"] = m.number("time_limit", time_limit)
    for name, f in fields.items():
        if name == "time_limit" or name not in m.data:
            continue
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        if kind == "bool":
            value = m.boolean(name, f.default)
        elif kind.startswith("int"):
            value = m.integer(name, None, minimum=_MINIMUM.get(name, 0))
        elif kind.startswith("float"):
            value = m.real(name)
        elif kind == "str":
            value = m.string(name)
        else:
            raise m.error(name, f"options of type {kind} cannot be set from a suite")
        if value != f.default:
            options[name] = value
    try:
        make_options(method, **options)
    except ValueError as e:  # the options' own checks
        raise InputError(source, where, str(e)) from None
    return MethodSpec(label=m.string("label", method), method=method, options=options)
