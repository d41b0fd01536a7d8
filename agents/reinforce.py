"""REINFORCE for :class:`armtable.agents.attention.AttentionModel` (Kool et al.), with two baselines.

Training instances are a pool of random objects (:class:`armtable.envs.generator.RandomInstanceGenerator`
with ``pool_seed``), validation instances a second pool (``pool_seed + 1``); neither uses the
seeds of the held-out evaluation objects. Each batch samples ``samples`` orders per instance
from the policy; the cost of an order is its tour length on the move-time matrix
(:mod:`armtable.agents.features`), and its advantage that cost minus a baseline:

- ``"rollout"`` (Kool et al. 2019): the cost of a frozen baseline policy's greedy order. After
  every epoch the baseline becomes the policy if the policy's greedy tours on the validation
  pool are shorter by a one-sided paired t-test at ``alpha``.
- ``"samples"`` (the default; Kool et al.'s "Buy 4 REINFORCE samples, get a baseline for free",
  2019): the mean cost of the instance's other samples. Our policy starts at a
  nearest-neighbour prior (see :mod:`armtable.agents.attention`) whose greedy order beats its samples;
  against a greedy-rollout baseline nearly every advantage is then positive and the first
  updates only flatten the policy (measured: greedy validation tours 1.14 s -> 1.25 s after 60
  updates), while the leave-one-out mean is centred from the first update.

A run directory holds ``config.json``, ``checkpoints/step_<k>.pt`` (full state, resumable),
``best.pt`` (the policy with the shortest validation tours: what evaluation loads), ``final.pt``,
``learning_curve.json`` (the validation cost after every epoch, ``armtable experiments curve``)
and TensorBoard logs under ``tb/``. ``timesteps`` counts decoded goals: the sum of N over the
training instances seen. Ctrl-C stops after saving ``interrupted.pt``; ``best.pt`` is kept.

Checkpoints (format :data:`CHECKPOINT_FORMAT`) hold only tensors and plain data (dicts, lists,
str, int, float, bool, None: the numpy random state as its plain dict of ints, torch's as a
tensor) and are read with ``torch.load(..., weights_only=True)``: loading one never runs code
from the file. Files of an older format (:data:`OLD_FORMATS`) or holding other objects load
only with ``trust_checkpoint=True`` (``--trust-checkpoint``), which unpickles them;
:func:`convert_checkpoint` (``armtable convert-checkpoint``) rewrites one in the current format.
"""

from __future__ import annotations

import copy
import io
import math
import pickle
import sys
import time
from collections import OrderedDict
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from armtable.agents.attention import AttentionConfig, AttentionModel
from armtable.agents.baselines import expert_order
from armtable.agents.batch import collate
from armtable.agents.features import InstanceTensors, instance_tensors
from armtable.envs.generator import RandomInstanceGenerator
from armtable.planners.bound import tour_length
from armtable.planners.fileio import InputError, check_zip_sizes, exception_reason, write_atomic, write_json
from armtable.planners.ordering import DEFAULT_TSP, TSP_BACKENDS

__all__ = [
    "CHECKPOINT_FORMAT",
    "COSTS",
    "OLD_FORMATS",
    "TRUST_HINT",
    "ReinforceConfig",
    "ReinforceTrainer",
    "convert_checkpoint",
    "load_attention",
    "save_checkpoint",
    "train_reinforce",
    "weights_only_reason",
]

#: The format of the checkpoints this module writes: tensors and plain data only, read weights-only.
CHECKPOINT_FORMAT = "armtable-attention/2"
#: Formats of before (pickles that may hold any object): read only with ``trust_checkpoint=True``.
OLD_FORMATS = ("armtable-attention/1",)
#: How a refused checkpoint can still be read, at the user's own risk.
TRUST_HINT = "give --trust-checkpoint to unpickle it (runs code from the file: only for your own files)"

#: What REINFORCE can minimise (:class:`ReinforceConfig` ``cost``).
COSTS = ("matrix", "gm")


@dataclass(frozen=True)
class ReinforceConfig:
    """Settings of :func:`train_reinforce`.

    n_goals : inclusive range of N of the training and validation objects.
    pool_size / val_size : instances in the training / validation pool.
    timesteps : training budget in decoded goals.
    batch_size : instances per batch; each is decoded ``samples`` times.
    epoch_batches : batches between validation, baseline tests and checkpoints.
    baseline : ``"samples"`` or ``"rollout"`` (see the module docstring).
    keep_checkpoints : how many of the newest full checkpoints to keep.
    imitation_batches : batches of phase 1 (0: REINFORCE from the start), of
        ``batch_size * samples`` instances each.
    cost : what REINFORCE minimises and validation measures: ``"matrix"`` (the tour length on
        the cheapest-move matrix) or ``"gm"`` (the working time T of GM's placement of each
        sampled order: the env's true cost, collisions and table included; slower).
    init : a pointer checkpoint whose weights start the run ("": fresh weights), e.g. to
        fine-tune a matrix-trained model on ``cost="gm"`` with ``imitation_batches=0``.
    tsp : the TSP backend of the imitation targets and the validation's expert tours (LKH's
        tours on the cheapest-move matrix): ``"lkh"`` or ``"ortools"`` (LKH-free).
    """

    timesteps: int = 200_000
    seed: int = 0
    n_goals: tuple[int, int] = (10, 50)
    pool_size: int = 1024
    val_size: int = 48
    pool_seed: int = 7000
    batch_size: int = 8
    samples: int = 8
    baseline: str = "samples"
    lr: float = 1e-4
    imitation_batches: int = 1200
    imitation_lr: float = 5e-4
    max_grad_norm: float = 1.0
    epoch_batches: int = 25
    alpha: float = 0.05
    keep_checkpoints: int = 3
    cost: str = "matrix"
    init: str = ""
    model: AttentionConfig = field(default_factory=AttentionConfig)
    tsp: str = DEFAULT_TSP

    def __post_init__(self) -> None:
        if self.tsp not in TSP_BACKENDS:  # "<field> ...": the CLI names the field from the message
            raise ValueError(f"tsp must be one of {list(TSP_BACKENDS)}, got {self.tsp!r}")
        if self.cost not in COSTS:
            raise ValueError(f"cost must be one of {list(COSTS)}, got {self.cost!r}")
        if self.baseline not in ("samples", "rollout"):
            raise ValueError(f"baseline must be 'samples' or 'rollout', got {self.baseline!r}")
        if self.samples < (2 if self.baseline == "samples" else 1):
            raise ValueError(f"samples must be >= 2 with the samples baseline, got {self.samples}")
        if self.keep_checkpoints < 1:
            raise ValueError(f"keep_checkpoints must be >= 1, got {self.keep_checkpoints}")
        if not 1 <= self.n_goals[0] <= self.n_goals[1]:
            raise ValueError(f"n_goals must be a range (low, high) with 1 <= low <= high, got {self.n_goals}")
        for name in ("timesteps", "pool_size", "val_size", "batch_size", "epoch_batches"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.imitation_batches < 0:
            raise ValueError(f"imitation_batches must be >= 0, got {self.imitation_batches}")
        for name in ("lr", "imitation_lr", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.alpha < 1:
            raise ValueError(f"alpha must be in (0, 1), got {self.alpha}")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["n_goals"] = list(self.n_goals)
        return out

    @staticmethod
    def from_dict(data: dict[str, Any]) -> ReinforceConfig:
        data = dict(data)
        data["n_goals"] = tuple(data["n_goals"])
        data["model"] = AttentionConfig(**data["model"])
        return ReinforceConfig(**data)


def _pool(generator: RandomInstanceGenerator, label: str, say: bool) -> list[InstanceTensors]:
    out = []
    for i in range(generator.pool_size or 0):
        out.append(instance_tensors(generator.pool_instance(i)))
        if say and (i + 1) % 16 == 0:
            print(f"{label}: {i + 1}/{generator.pool_size} instances", file=sys.stderr, flush=True)
    return out


@torch.no_grad()
def _greedy_costs(model: AttentionModel, items: list[InstanceTensors], batch_size: int) -> np.ndarray:
    model.eval()
    chunks = [items[i : i + batch_size] for i in range(0, len(items), batch_size)]
    costs = [model.decode(collate(chunk), greedy=True).cost for chunk in chunks]
    model.train()
    return torch.cat(costs).numpy().astype(float)


def _better(candidate: np.ndarray, baseline: np.ndarray, alpha: float) -> bool:
    """One-sided paired t-test: is ``candidate`` shorter on average (normal approximation)?"""
    diff = candidate - baseline
    if diff.mean() >= 0:
        return False
    sd = diff.std(ddof=1)
    if sd == 0:
        return True
    t = diff.mean() / (sd / math.sqrt(len(diff)))
    p = 0.5 * math.erfc(-t / math.sqrt(2.0))  # P(T <= t) under H0
    return p < alpha


def _check_plain(value: Any, where: str = "state") -> None:
    """``TypeError`` (a bug) unless ``value`` is tensors and plain data only: what ``weights_only`` loading reads."""
    if value is None or isinstance(value, bool | int | float | str | torch.Tensor):
        return
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str | int):
                raise TypeError(f"{where}: key {key!r} is not a str or int")
            _check_plain(item, f"{where}.{key}")
    elif isinstance(value, list | tuple):
        for k, item in enumerate(value):
            _check_plain(item, f"{where}[{k}]")
    else:
        raise TypeError(f"{where}: {type(value).__name__} is not a tensor or plain data")


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """``torch.save`` ``state`` (tensors and plain data only, else ``TypeError``) to ``path`` atomically."""
    _check_plain(state)
    buf = io.BytesIO()
    torch.save(state, buf)
    write_atomic(path, buf.getvalue())


def weights_only_reason(exc: BaseException, limit: int = 160) -> str:
    """Why ``torch.load(..., weights_only=True)`` refused a file, on one line (torch's message runs on with advice)."""
    text = str(exc)
    if "Weights only load failed" not in text:
        return exception_reason(exc, limit)
    _, found, rest = text.partition("WeightsUnpickler error: ")
    if not found:  # torch's other layout: the reason is the paragraph after the advice
        parts = [p.strip() for p in text.split("\n\n") if p.strip()]
        parts = [p for p in parts[1:] if not p.startswith("Check the documentation")]
        rest = parts[0] if parts else "an object other than tensors and plain data"
    reason = " ".join(rest.split())
    head, dot, _ = reason.partition(". ")
    reason = head if dot else reason.rstrip(".")
    return reason if len(reason) <= limit else reason[: limit - 3] + "..."


def _read_state(path: str | Path, *, trust_checkpoint: bool = False) -> dict[str, Any]:
    """A checkpoint's dict; an :class:`InputError` naming the file if it is not a complete one of this module's.

    Read weights-only; an old format or other objects only with ``trust_checkpoint`` (unpickled).
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(path, "checkpoint", "is a directory, expected a .pt of `armtable train --algo reinforce`")
    check_zip_sizes(path)  # torch.save writes a zip: refuse damaged sizes before torch allocates them
    try:
        # mmap: tensor storages map the file instead of being allocated from sizes it declares
        state = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except pickle.UnpicklingError as exc:  # objects beyond tensors and plain data, or a damaged pickle
        if not trust_checkpoint:
            raise InputError(path, "checkpoint", f"not loadable as weights only ({weights_only_reason(exc)}); "
                                                 f"{TRUST_HINT}") from None  # fmt: skip
        state = _unpickle(path)
    except Exception as exc:  # reading a damaged file can fail in any way
        raise InputError(path, "checkpoint", f"not a readable checkpoint: truncated, or not a PyTorch file "
                                             f"({exception_reason(exc)})") from None  # fmt: skip
    fmt = state.get("format") if isinstance(state, dict) else None
    if fmt in OLD_FORMATS and not trust_checkpoint:
        reason = f"{fmt!r} is an old checkpoint format, read only with trust: convert it once with "
        raise InputError(path, "format", f"{reason}`armtable convert-checkpoint {path}`, or {TRUST_HINT}")
    if fmt != CHECKPOINT_FORMAT and fmt not in OLD_FORMATS:
        raise InputError(path, "format", f"expected {CHECKPOINT_FORMAT!r} (a .pt of `armtable train --algo reinforce`)")
    for key in ("config", "model", "steps", "imitation_batches", "epoch", "best_val", "wall_s"):
        if key not in state:
            raise InputError(path, key, "missing from the checkpoint")
    return state


def _unpickle(path: Path) -> Any:
    """``torch.load`` with full unpickling: trusted files only (it runs whatever code the file names)."""
    try:
        return torch.load(path, map_location="cpu", weights_only=False, mmap=True)
    except Exception as exc:  # reading a damaged file can fail in any way
        raise InputError(path, "checkpoint", f"not a readable checkpoint: truncated, or not a PyTorch file "
                                             f"({exception_reason(exc)})") from None  # fmt: skip


def convert_checkpoint(path: str | Path, out: str | Path | None = None) -> Path:
    """Rewrite the checkpoint ``path`` (any format, unpickled: trusted input) in :data:`CHECKPOINT_FORMAT`.

    Writes ``out`` (default: ``path`` itself) atomically and returns it. The weights, counters and
    random states are unchanged; a file holding anything but tensors and plain data, or whose
    model does not load, is an :class:`InputError` and nothing is written.
    """
    path = Path(path)
    state = dict(_read_state(path, trust_checkpoint=True))
    state["format"] = CHECKPOINT_FORMAT
    try:
        _check_plain(state)
    except TypeError as exc:
        raise InputError(path, "checkpoint", f"cannot be converted: {exc}") from None
    buf = io.BytesIO()
    torch.save(state, buf)
    buf.seek(0)
    torch.load(buf, map_location="cpu", weights_only=True)  # what a reader will do: it must load
    _model_of(path, state)
    return write_atomic(path if out is None else Path(out), buf.getvalue())


def _load_into(module: Any, state: dict[str, Any], key: str, path: Path, hint: str = "") -> None:
    """``module.load_state_dict(state[key])``; a missing or mismatched entry is an :class:`InputError`."""
    try:
        module.load_state_dict(state[key])
    except (KeyError, RuntimeError, TypeError, ValueError, AttributeError) as exc:
        raise InputError(path, key, f"does not fit the model{hint} ({exception_reason(exc)})") from None


def load_attention(path: str | Path, *, trust_checkpoint: bool = False) -> tuple[AttentionModel, dict[str, Any]]:
    """The policy stored in ``path`` (a ``.pt`` of this module) and the checkpoint's metadata.

    A file that is not a complete checkpoint of this module is an :class:`InputError` naming it.
    Read weights-only; ``trust_checkpoint`` also unpickles old formats (see the module docstring).
    """
    path = Path(path)
    state = _read_state(path, trust_checkpoint=trust_checkpoint)
    model = _model_of(path, state)
    meta = {k: v for k, v in state.items() if k not in ("model", "baseline", "optimizer", "rng")}
    return model, meta


def _model_of(path: Path, state: dict[str, Any]) -> AttentionModel:
    """The attention model of a checkpoint's settings and weights, in eval mode."""
    try:
        config = AttentionConfig(**state["config"]["model"])
    except (KeyError, TypeError, ValueError) as exc:
        reason = f"not the settings of an attention model ({exception_reason(exc)})"
        raise InputError(path, "config.model", reason) from None
    model = AttentionModel(config)
    _load_into(model, state, "model", path)
    model.eval()
    return model


def _padded_orders(orders: list[np.ndarray]) -> torch.Tensor:
    out = torch.full((len(orders), max(len(o) for o in orders)), -1, dtype=torch.int64)
    for k, o in enumerate(orders):
        out[k, : len(o)] = torch.as_tensor(o)
    return out


class _PlacedCosts:
    """GM's working time T (s) of orders on pool objects, one cached search graph per object.

    ``pools`` are the training and validation generators; an order GM cannot place costs
    :func:`armtable.envs.reward.failure_penalty` of its object (``(N + 1) * t_max``), as a
    failed episode of the env does.
    """

    #: Search graphs kept (least recently used out): each holds its object's candidates and verdicts.
    capacity = 160

    def __init__(self, pools: list[RandomInstanceGenerator]) -> None:
        self.pools = pools
        self.solvers: OrderedDict[tuple[int, int], Any] = OrderedDict()

    def of(self, pool: int, indices: list[int], orders: torch.Tensor) -> torch.Tensor:
        """``(B,)`` float32: T of ``orders[b]`` (padded with -1) on object ``indices[b]`` of pool ``pool``."""
        from armtable.envs.reward import failure_penalty
        from armtable.planners.methods.paper import Solver, SolverOptions

        out = []
        for index, row in zip(indices, orders.tolist(), strict=True):
            key = (pool, int(index))
            if key not in self.solvers:
                self.solvers[key] = Solver(self.pools[pool].pool_instance(int(index)), SolverOptions(method="gm"))
                while len(self.solvers) > self.capacity:
                    self.solvers.popitem(last=False)
            self.solvers.move_to_end(key)
            solver = self.solvers[key]
            result = solver.solve_order([g for g in row if g >= 0])
            out.append(result.working_time if result.path is not None else failure_penalty(solver.instance))
        return torch.tensor(out, dtype=torch.float32)


class ReinforceTrainer:
    """One training run of the pointer model in a run directory, split as SB3 splits ``learn``.

    :meth:`learn` runs phase 1 (:meth:`imitation_epoch`: teacher forcing of LKH's tours on the
    matrix) and then phase 2 (:meth:`reinforce_epoch`: REINFORCE on the matrix tour length);
    :meth:`end_epoch` validates, updates the rollout baseline, logs and checkpoints. The state
    that a checkpoint holds lives on the trainer (``steps``, ``imitated``, ``epoch``,
    ``best_val``, ``wall``), so a resumed run continues exactly where the checkpoint left off.
    """

    def __init__(
        self,
        config: ReinforceConfig,
        out: str | Path,
        *,
        resume: str | Path | None = None,
        progress: bool = True,
        trust_checkpoint: bool = False,
    ) -> None:
        self.config, self.out, self.progress = config, Path(out), progress
        self.trust_checkpoint = trust_checkpoint
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.model = AttentionModel(config.model)
        if config.init:
            start, _ = load_attention(config.init)
            if start.config != config.model:
                raise InputError(config.init, "config.model", f"is {start.config}, the run's model is {config.model}")
            self.model.load_state_dict(start.state_dict())
        self.baseline = copy.deepcopy(self.model)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=config.imitation_lr)
        self.steps, self.imitated, self.epoch, self.best_val, self.wall = 0, 0, 0, math.inf, 0.0
        if resume is not None:
            self._restore(resume)  # a bad checkpoint is refused before anything is written
        (self.out / "checkpoints").mkdir(parents=True, exist_ok=True)
        write_json(self.out / "config.json", {"algo": "reinforce", **config.to_dict()})
        self.baseline.eval()
        low, high = config.n_goals
        pools = [RandomInstanceGenerator((low, high), pool_size=size, pool_seed=config.pool_seed + k)
                 for k, size in enumerate((config.pool_size, config.val_size))]  # fmt: skip
        self.train = _pool(pools[0], "training pool", progress)
        self.val = _pool(pools[1], "validation pool", progress)
        self.costs = _PlacedCosts(pools) if config.cost == "gm" else None
        seed, tsp = config.seed, config.tsp
        self.experts = [expert_order(it, seed, tsp) for it in self.train] if config.imitation_batches else []
        self.val_expert = float(np.mean([tour_length(it.distance, np.r_[0, expert_order(it, seed, tsp) + 1])
                                         for it in self.val]))  # fmt: skip
        self.base_val = self.validation_costs(self.baseline)
        self.curve = self._read_curve() if resume is not None else []
        if resume is None:
            self.curve.append({"steps": 0, "validation_cost_s": float(self.base_val.mean()), "cost": config.cost})
        if resume is None:
            self.best_val = float(self.base_val.mean())
        self.writer = _writer(self.out)
        self.writer.add_scalar("val/lkh_matrix_cost", self.val_expert, 0)
        self.started = time.perf_counter() - self.wall
        self.bar: Any = None

    def _restore(self, resume: str | Path) -> None:
        path = Path(resume)
        state = _read_state(path, trust_checkpoint=self.trust_checkpoint)
        if "optimizer" not in state:
            raise InputError(path, "optimizer", "missing: a policy-only checkpoint; resume from one under checkpoints/")
        hint = " of these settings; resume with the run's own (--config RUN/config.json)"
        _load_into(self.model, state, "model", path, hint)
        _load_into(self.baseline, state, "baseline", path, hint)
        _load_into(self.optimizer, state, "optimizer", path, hint)
        self.steps, self.imitated, self.epoch = state["steps"], state["imitation_batches"], state["epoch"]
        self.best_val, self.wall = state["best_val"], state["wall_s"]
        try:
            self.rng.bit_generator.state = state["rng"]["numpy"]
            torch.set_rng_state(state["rng"]["torch"])
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise InputError(path, "rng", f"not the random state of a run ({exception_reason(exc)})") from None

    def state(self, kind: str) -> dict[str, Any]:
        """A checkpoint: ``"policy"`` (the model and counters) or ``"full"`` (resumable)."""
        s: dict[str, Any] = {"format": CHECKPOINT_FORMAT, "kind": kind, "config": self.config.to_dict(),
                             "steps": self.steps, "imitation_batches": self.imitated, "epoch": self.epoch,
                             "best_val": self.best_val, "wall_s": self.wall, "val_lkh_matrix_cost": self.val_expert,
                             "model": self.model.state_dict()}  # fmt: skip
        if kind != "policy":
            s.update(baseline=self.baseline.state_dict(), optimizer=self.optimizer.state_dict(),
                     rng={"numpy": self.rng.bit_generator.state, "torch": torch.get_rng_state()})  # fmt: skip
        return s

    def _read_curve(self) -> list[dict[str, Any]]:
        """The run's learning curve up to the resumed checkpoint (empty if none or unreadable)."""
        import json

        try:
            points = json.loads((self.out / "learning_curve.json").read_text())
        except (OSError, ValueError):
            return []
        done = self.imitated + self.steps
        return [p for p in points if isinstance(p, dict) and isinstance(p.get("steps"), int) and p["steps"] <= done]

    def validation_costs(self, model: AttentionModel) -> np.ndarray:
        """``(val_size,)``: the cost (``config.cost``) of ``model``'s greedy order of each validation object (s)."""
        if self.costs is None:
            return _greedy_costs(model, self.val, 32)
        model.eval()
        with torch.no_grad():
            orders = torch.cat([model.decode(collate(self.val[i : i + 32]), greedy=True).orders
                                for i in range(0, len(self.val), 32)])  # fmt: skip
        model.train()
        return self.costs.of(1, list(range(len(self.val))), orders).numpy().astype(float)

    def update(self, loss: torch.Tensor) -> None:
        """One optimiser step on ``loss``, gradients clipped to ``max_grad_norm``."""
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.config.max_grad_norm)
        self.optimizer.step()

    def imitation_epoch(self) -> None:
        """Up to ``epoch_batches`` teacher-forced batches of LKH's tours (phase 1)."""
        cfg = self.config
        for _ in range(cfg.epoch_batches):
            idx = self.rng.integers(len(self.train), size=cfg.batch_size * cfg.samples)
            batch = collate([self.train[i] for i in idx])
            forced = self.model.decode(batch, forced=_padded_orders([self.experts[i] for i in idx]))
            loss = -(forced.log_prob / batch.n_goals).mean()
            self.update(loss)
            self.imitated += 1
            self.bar.update(1)
            self.writer.add_scalar("imitation/nll_per_goal", float(loss.detach()), self.imitated)
            if self.imitated >= cfg.imitation_batches:
                break

    def reinforce_epoch(self) -> None:
        """Up to ``epoch_batches`` REINFORCE batches of ``samples`` sampled tours per object (phase 2)."""
        cfg, k = self.config, self.config.samples
        for _ in range(cfg.epoch_batches):
            idx = [int(i) for i in self.rng.integers(len(self.train), size=cfg.batch_size) for _ in range(k)]
            items = [self.train[i] for i in idx]
            batch = collate(items)
            sampled = self.model.decode(batch, greedy=False)
            cost = sampled.cost.detach() if self.costs is None else self.costs.of(0, idx, sampled.orders)
            if cfg.baseline == "samples":
                grouped = cost.view(-1, k)
                base = ((grouped.sum(1, keepdim=True) - grouped) / (k - 1)).view(-1)
            else:
                with torch.no_grad():
                    greedy = self.baseline.decode(batch, greedy=True)
                base = greedy.cost if self.costs is None else self.costs.of(0, idx, greedy.orders)
            self.update(((cost - base) * sampled.log_prob).mean())
            n = int(batch.n_goals.sum())
            self.steps += n
            self.bar.update(n)
            self.writer.add_scalar("train/cost", float(cost.mean()), self.steps)
            if self.steps >= cfg.timesteps:
                break

    def end_epoch(self) -> None:
        """Validate greedily, update the rollout baseline, log, keep the best and the newest checkpoints."""
        cfg = self.config
        self.epoch += 1
        cand_val = self.validation_costs(self.model)
        if cfg.baseline == "rollout" and _better(cand_val, self.base_val, cfg.alpha):
            self.baseline.load_state_dict(self.model.state_dict())
            self.base_val = cand_val
        self.wall = time.perf_counter() - self.started
        x = self.imitated + self.steps
        self.writer.add_scalar("val/greedy_cost", float(cand_val.mean()), x)
        self.writer.add_scalar("val/baseline_cost", float(self.base_val.mean()), x)
        self.writer.add_scalar("train/distance_weight", float(self.model.distance_weight.detach()), x)
        self.curve.append({"steps": x, "validation_cost_s": float(cand_val.mean()), "cost": cfg.cost})
        write_json(self.out / "learning_curve.json", self.curve)
        if cand_val.mean() < self.best_val:
            self.best_val = float(cand_val.mean())
            save_checkpoint(self.out / "best.pt", self.state("policy"))
        name = f"imitation_{self.imitated}_steps_{self.steps}.pt"
        save_checkpoint(self.out / "checkpoints" / name, self.state("full"))
        saved = sorted((self.out / "checkpoints").glob("*.pt"), key=lambda p: p.stat().st_mtime)
        for old in saved[: -cfg.keep_checkpoints]:
            old.unlink()
        self.bar.set_postfix(val=f"{cand_val.mean():.4f}", best=f"{self.best_val:.4f}", lkh=f"{self.val_expert:.4f}")

    def learn(self) -> dict[str, Any]:
        """Both phases to their budgets (Ctrl-C: save ``interrupted.pt``, keep ``best.pt``); the summary."""
        cfg = self.config
        self.bar = _bar(cfg.imitation_batches, self.imitated, self.progress and self.imitated < cfg.imitation_batches,
                        "batch", "imitation")  # fmt: skip
        interrupted = False
        try:
            while self.imitated < cfg.imitation_batches:
                self.imitation_epoch()
                self.end_epoch()
            self.bar.close()
            self.bar = _bar(cfg.timesteps, self.steps, self.progress, "goal", "reinforce")
            if self.steps == 0:
                for group in self.optimizer.param_groups:
                    group["lr"] = cfg.lr
            while self.steps < cfg.timesteps:
                self.reinforce_epoch()
                self.end_epoch()
        except KeyboardInterrupt:
            interrupted = True
            print("interrupted: saving interrupted.pt; best.pt keeps the best policy", file=sys.stderr)
        self.wall = time.perf_counter() - self.started
        self.bar.close()
        self.writer.close()
        save_checkpoint(self.out / ("interrupted.pt" if interrupted else "final.pt"), self.state("full"))
        if not (self.out / "best.pt").exists():
            save_checkpoint(self.out / "best.pt", self.state("policy"))
        summary = {"algo": "reinforce", "imitation_batches": self.imitated, "timesteps": self.steps,
                   "epochs": self.epoch, "wall_s": self.wall, "best_val_cost_s": self.best_val,
                   "val_lkh_matrix_cost_s": self.val_expert, "interrupted": interrupted,
                   "policy": str(self.out / "best.pt")}  # fmt: skip
        write_json(self.out / "summary.json", summary)
        return summary


def train_reinforce(
    config: ReinforceConfig,
    out: str | Path,
    *,
    resume: str | Path | None = None,
    progress: bool = True,
    trust_checkpoint: bool = False,
) -> dict[str, Any]:
    """Train (or resume) a run in ``out`` (see the module docstring); returns the run summary.

    ``trust_checkpoint``: the ``resume`` file may be an old format or a pickle of any objects (unpickled).
    """
    return ReinforceTrainer(config, out, resume=resume, progress=progress, trust_checkpoint=trust_checkpoint).learn()


class _NullWriter:
    def add_scalar(self, *args: object) -> None:
        pass

    def close(self) -> None:
        pass


def _writer(out: Path) -> Any:
    """A TensorBoard ``SummaryWriter`` in ``out/tb`` (a no-op one if tensorboard is not installed)."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        print("tensorboard is not installed: no TensorBoard logs", file=sys.stderr)
        return _NullWriter()
    return SummaryWriter(str(out / "tb"))


def _bar(total: int, initial: int, enabled: bool, unit: str, desc: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, disable=not enabled, unit=unit, desc=desc, file=sys.stderr)
