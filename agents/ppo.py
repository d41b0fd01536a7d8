"""MaskablePPO (sb3-contrib) on the armtable v1 envs, with the masks of their ``action_masks()``.

Training objects come from a pool (:class:`armtable.envs.generator.RandomInstanceGenerator` with
``pool_seed``; ``distribution="mixed"``: a :class:`~armtable.envs.generator.MixtureGenerator` of
the paper-like objects and of objects with uneven face counts and random tool spin, see
:func:`training_generator`), validation episodes from a second pool (``pool_seed + 1``);
neither uses the seeds of the held-out test objects. Model selection looks at the validation
pool only. ``max_goals`` fixes the padded observation size.

``policy="attention"`` (GoalOrdering only, the default there) is
:class:`armtable.agents.goal_attention.GoalAttentionPolicy`: one shared head scores every goal,
so one policy serves any N up to ``max_goals``. It starts from behaviour cloning of the
``greedy_move`` teacher (:mod:`armtable.agents.imitation`: ``imitation_episodes`` teacher
episodes, ``imitation_epochs`` epochs) and ``dagger_rounds`` of DAgger, evaluated on the
validation pool before PPO begins: ``best_model.zip`` is the best of the cloned policy and every
PPO evaluation. It plays GoalOrdering-v1 with ``check_quickest`` (:func:`env_kwargs`).
``policy="slots"`` (TableAngle only, the default there) is
:class:`armtable.agents.slot_scoring.SlotScoringPolicy`: one shared head scores every (table
angle, branch) slot; its teacher is DM's placement of the episode's order
(:func:`armtable.envs.table_angle.dm_action`). ``policy="mlp"`` is SB3's ``MultiInputPolicy``
over the padded observation.

A run directory holds ``config.json``, ``checkpoints/ppo_<steps>_steps.zip`` (every
``checkpoint_freq`` steps), ``best_model.zip`` (the best mean validation return: what
evaluation loads), ``final.zip``, ``summary.json`` (with the validation pool's T of the teacher
and of the cloned policy), ``learning_curve.json`` (the validation pool's mean return and T
against steps: the learning curve), the persisted collision verdicts of the pool objects under ``verdicts/``
(unless ``verdict_cache`` names another folder) and TensorBoard logs under ``tb/``. ``resume``
continues from any of these zips, counting its steps. Ctrl-C stops after saving
``interrupted.zip``. Every zip is written atomically (:func:`save_model`), so a kill at any
moment leaves only complete checkpoints; :func:`load_model` refuses a damaged or foreign file
with an :class:`~armtable.planners.fileio.InputError` naming it.

Beside every zip, :func:`save_model` writes its weights-only policy file (``X.zip`` ->
``X.policy.pt``, :mod:`armtable.agents.policy_file`): what evaluation reads. The zip itself is
a pickle (``MaskablePPO.load`` runs code the file names): :func:`load_model`, and so
``--resume``, is for trusted files only, e.g. the user's own run.
"""

from __future__ import annotations

import io
import json
import sys
import time
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armtable.planners.fileio import InputError, check_zip_sizes, exception_reason, write_atomic, write_json

__all__ = ["DISTRIBUTIONS", "ENV_NAMES", "PPOConfig", "env_kwargs", "load_model", "make_env", "save_model",
           "train_ppo", "training_generator"]  # fmt: skip

#: ``--env`` names of ``armtable train`` and their Gymnasium ids.
ENV_NAMES: dict[str, str] = {"goal_ordering": "armtable/GoalOrdering-v1", "table_angle": "armtable/TableAngle-v1"}

#: ``policy`` values of :class:`PPOConfig`: ``"attention"``
#: (:class:`~armtable.agents.goal_attention.GoalAttentionPolicy`, GoalOrdering), ``"slots"``
#: (:class:`~armtable.agents.slot_scoring.SlotScoringPolicy`, TableAngle), ``"mlp"`` (SB3's
#: ``MultiInputPolicy``), ``"auto"`` (the first two, by env).
POLICIES = ("auto", "attention", "slots", "mlp")

#: Training distributions (:func:`training_generator`).
DISTRIBUTIONS = ("paper", "mixed")

#: Face weights of the uneven components of ``distribution="mixed"`` (the held-out "uneven"
#: objects of the learning suite use other weights).
UNEVEN_FACE_WEIGHTS: tuple[dict[str, float], ...] = (
    {"top": 4.0, "+x": 1.0, "-x": 1.0, "+y": 1.0, "-y": 1.0},
    {"top": 1.0, "+x": 3.0, "-x": 0.5, "+y": 2.0, "-y": 0.5},
)


@dataclass(frozen=True)
class PPOConfig:
    """Settings of :func:`train_ppo` (PPO's own are SB3's names).

    policy : one of :data:`POLICIES`: ``"attention"`` (GoalOrdering), ``"slots"`` (TableAngle) or ``"mlp"``;
        ``"auto"``: attention for GoalOrdering, slots for TableAngle.
    distribution : ``"paper"`` (even faces, fixed tool spin) or ``"mixed"`` (see :func:`training_generator`).
    imitation_episodes / imitation_epochs / imitation_lr / imitation_batch_size : behaviour cloning of a teacher before
        PPO (attention and slots policies; 0 episodes: none): ``greedy_move`` in GoalOrdering,
        DM's placement in TableAngle (:func:`armtable.envs.table_angle.dm_action`).
    dagger_rounds : DAgger rounds after the cloning: ``imitation_episodes // 2`` episodes of
        the student's own play, labelled by the teacher, added to the data, then
        ``imitation_epochs // 2`` epochs on all of it.
    n_envs : episodes stepped side by side (SB3 ``DummyVecEnv``; one process).
    verdict_cache : folder of the persisted collision verdicts ("": the run's ``verdicts/``).
    check_quickest : GoalOrdering's ``check_quickest`` (the observation has the exact time of
        every goal that could be the quickest; see :class:`armtable.envs.goal_ordering.GoalOrderingEnv`).
    instances : instance JSON files or folders of them (``armtable generate``) to train on
        instead of a random pool ("": the pool); validation then plays these same objects, and
        ``pool_size``, ``eval_pool_size``, ``pool_seed``, ``distribution`` and ``n_goals`` are not used.
    """

    env: str = "goal_ordering"
    timesteps: int = 20_000
    seed: int = 0
    n_goals: tuple[int, int] = (10, 75)
    max_goals: int = 75
    policy: str = "auto"
    distribution: str = "mixed"
    pool_size: int = 96
    eval_pool_size: int = 16
    pool_seed: int = 7100
    n_envs: int = 4
    n_steps: int = 256
    batch_size: int = 128
    n_epochs: int = 4
    learning_rate: float = 1e-4
    clip_range: float = 0.1
    ent_coef: float = 0.0
    target_kl: float = 0.03
    gamma: float = 1.0
    gae_lambda: float = 0.95
    imitation_episodes: int = 256
    imitation_epochs: int = 8
    imitation_lr: float = 1e-3
    imitation_batch_size: int = 256
    dagger_rounds: int = 2
    check_quickest: bool = True
    embed_dim: int = 64
    eval_freq: int = 4_096
    checkpoint_freq: int = 8_192
    verdict_cache: str = ""
    instances: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.env not in ENV_NAMES:
            raise ValueError(f"env must be one of {list(ENV_NAMES)}, got {self.env!r}")
        if self.policy not in POLICIES:
            raise ValueError(f"policy must be one of {list(POLICIES)}, got {self.policy!r}")
        if self.policy == "attention" and self.env != "goal_ordering":
            raise ValueError("policy 'attention' is for env goal_ordering; table_angle trains 'slots' or 'mlp'")
        if self.policy == "slots" and self.env != "table_angle":
            raise ValueError("policy 'slots' is for env table_angle; goal_ordering trains 'attention' or 'mlp'")
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"distribution must be one of {list(DISTRIBUTIONS)}, got {self.distribution!r}")
        if not 1 <= self.n_goals[0] <= self.n_goals[1] <= self.max_goals:
            raise ValueError(f"n_goals must be a range (low, high), 1 <= low <= high <= max_goals, got {self.n_goals}")
        counts = ("timesteps", "max_goals", "pool_size", "eval_pool_size", "n_envs", "n_steps", "batch_size",
                  "n_epochs", "eval_freq", "checkpoint_freq", "imitation_epochs", "imitation_batch_size",
                  "embed_dim")  # fmt: skip
        for name in counts:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("imitation_episodes", "dagger_rounds"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("learning_rate", "imitation_lr", "clip_range", "target_kl"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.ent_coef >= 0:
            raise ValueError(f"ent_coef must be >= 0, got {self.ent_coef}")
        for name in ("gamma", "gae_lambda"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")

    @property
    def policy_kind(self) -> str:
        """``"attention"``, ``"slots"`` or ``"mlp"``: what ``"auto"`` means for this env."""
        if self.policy != "auto":
            return self.policy
        return "attention" if self.env == "goal_ordering" else "slots"

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["n_goals"] = list(self.n_goals)
        out["instances"] = list(self.instances)
        return out


def training_generator(config: PPOConfig, pool_seed: int, pool_size: int) -> Any:
    """The pool of ``pool_size`` objects (seed ``pool_seed``) that ``config`` trains or validates on.

    ``"paper"``: :class:`~armtable.envs.generator.RandomInstanceGenerator` (even faces, fixed tool
    spin). ``"mixed"``: half of those, a quarter each of the two :data:`UNEVEN_FACE_WEIGHTS`
    with random tool spin; one pool per component (seeds ``pool_seed``, ``pool_seed + 100``,
    ``pool_seed + 200``), sizes in that proportion.
    """
    from armtable.envs.generator import FixedInstanceGenerator, MixtureGenerator, RandomInstanceGenerator

    if config.instances:
        from armtable.planners.problem.generator import resolve_instances

        return FixedInstanceGenerator(resolve_instances(config.instances))
    if config.distribution == "paper":
        return RandomInstanceGenerator(config.n_goals, pool_size=pool_size, pool_seed=pool_seed)
    quarter = max(1, pool_size // 4)
    parts = [RandomInstanceGenerator(config.n_goals, pool_size=max(1, pool_size - 2 * quarter), pool_seed=pool_seed)]
    for k, weights in enumerate(UNEVEN_FACE_WEIGHTS):
        parts.append(RandomInstanceGenerator(config.n_goals, face_weights=weights, random_spin=True,
                                             pool_size=quarter, pool_seed=pool_seed + 100 * (k + 1)))  # fmt: skip
    return MixtureGenerator(parts, weights=[2.0, 1.0, 1.0])


def env_kwargs(config: PPOConfig) -> dict[str, Any]:
    """The env settings beyond the id that ``config`` trains with (and its policy must be run with)."""
    if config.env == "table_angle" and config.policy_kind == "slots":
        # v0's exact masks: in v1 a blocked slot costs a step, and most of TableAngle's allowed
        # slots are blocked (a lazy student tries them one by one, up to the step limit).
        return {"checks": "eager"}
    return {"check_quickest": True} if config.env == "goal_ordering" and config.check_quickest else {}


def make_env(config: PPOConfig, generator: Any, *, oracles: Any | None = None) -> Any:
    """One env of ``config.env`` over ``generator``'s objects (:func:`training_generator`), in a ``Monitor``.

    Envs of one run share the generator (its pool is drawn once) and ``oracles`` (an
    :class:`~armtable.envs.oracle.OraclePool`: each object's candidates and verdicts once).
    """
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    import armtable.envs  # noqa: F401  (registers the ids)

    env = gym.make(ENV_NAMES[config.env], generator=generator, max_goals=config.max_goals, oracles=oracles,
                   **env_kwargs(config))  # fmt: skip
    return Monitor(env)


def train_ppo(config: PPOConfig, out: str | Path, *, resume: str | Path | None = None, progress: bool = True) -> dict:
    """Train (or resume) MaskablePPO in ``out`` (see the module docstring); returns the run summary.

    A ``resume`` file that is not a checkpoint of this env is an :class:`InputError`, raised
    before anything is written to ``out``.
    """
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from armtable.envs.oracle import OraclePool

    out = Path(out)
    cache = Path(config.verdict_cache) if config.verdict_cache else out / "verdicts"
    oracles = OraclePool(max(64, config.pool_size + config.eval_pool_size), verdict_cache=cache)
    train_generator = training_generator(config, config.pool_seed, config.pool_size)
    train_env = DummyVecEnv([lambda: make_env(config, train_generator, oracles=oracles)
                             for _ in range(config.n_envs)])  # fmt: skip
    train_env.seed(config.seed)
    val_generator = training_generator(config, config.pool_seed + 1, config.eval_pool_size)
    validation = _Validation(make_env(config, val_generator, oracles=oracles), pool_instances(val_generator))
    tb = _tensorboard(out)
    if resume is not None:
        model = load_model(resume, env=train_env, tensorboard_log=tb)
    else:
        policy, policy_kwargs = _policy(config, train_env.envs[0].unwrapped)
        torch.manual_seed(config.seed)
        model = MaskablePPO(
            policy, train_env, n_steps=config.n_steps,
            batch_size=config.batch_size, n_epochs=config.n_epochs, learning_rate=config.learning_rate,
            clip_range=config.clip_range, ent_coef=config.ent_coef, target_kl=config.target_kl, gamma=config.gamma,
            gae_lambda=config.gae_lambda, seed=config.seed, tensorboard_log=tb, device="cpu", verbose=0,
            policy_kwargs=policy_kwargs,
        )  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", {"algo": "ppo", **config.to_dict()})
    summary: dict[str, Any] = {"algo": "ppo", "env": config.env, "policy_class": type(model.policy).__name__}
    started = time.perf_counter()
    curve: list[dict[str, float]] = []
    if (out / "learning_curve.json").is_file() and resume is not None:
        curve = [p for p in json.loads((out / "learning_curve.json").read_text()) if p["steps"] <= model.num_timesteps]
    if resume is None:
        summary.update(_teacher_and_clone(config, model, out, validation, train_generator, progress))
        if "validation_return_cloned" in summary:
            curve.append({"steps": 0, "mean_return": summary["validation_return_cloned"],
                          **summary["validation_cloned"]})  # fmt: skip
            write_json(out / "learning_curve.json", curve)
        write_json(out / "summary.json", summary)  # the teacher's and the clone's figures, during training too
    callback = _callbacks(config, out, validation, curve)
    remaining = max(0, config.timesteps - model.num_timesteps)
    interrupted = False
    try:
        model.learn(remaining, callback=callback, progress_bar=progress, reset_num_timesteps=resume is None,
                    tb_log_name="ppo")  # fmt: skip
    except KeyboardInterrupt:
        interrupted = True
        print("interrupted: saving interrupted.zip; best_model.zip keeps the best policy", file=sys.stderr)
    wall = time.perf_counter() - started
    save_model(model, out / ("interrupted.zip" if interrupted else "final.zip"))
    if not (out / "best_model.zip").exists():
        save_model(model, out / "best_model.zip")
    oracles.save()
    best = max(curve, key=lambda p: p["mean_return"], default=None)
    summary.update(timesteps=int(model.num_timesteps), wall_s=wall, interrupted=interrupted,
                   policy=str(out / "best_model.zip"), best=best)  # fmt: skip
    write_json(out / "summary.json", summary)
    return summary


def _policy(config: PPOConfig, env: Any) -> tuple[Any, dict[str, Any] | None]:
    """The policy class (or SB3 name) and ``policy_kwargs`` of ``config``, for the unwrapped ``env``."""
    kind = config.policy_kind
    if kind == "attention":
        from armtable.agents.goal_attention import GoalAttentionPolicy

        return GoalAttentionPolicy, {"embed_dim": config.embed_dim, "env_kwargs": env_kwargs(config)}
    if kind == "slots":
        from armtable.agents.slot_scoring import SlotScoringPolicy

        angles = np.asarray(env.angles, dtype=float)
        step = float(angles[1] - angles[0]) if len(angles) > 1 else 1.0
        return SlotScoringPolicy, {"hidden": config.embed_dim, "max_branches": int(env.max_branches),
                                   "table_lower": float(angles[0]), "table_step": step,
                                   "env_kwargs": env_kwargs(config)}  # fmt: skip
    return "MultiInputPolicy", None


def _teacher_and_clone(config: PPOConfig, model: Any, out: Path, validation: _Validation, generator: Any,
                       progress: bool) -> dict[str, Any]:  # fmt: skip
    """The teacher's validation return, and (attention, slots) behaviour cloning of it, the clone saved as best.

    The demonstrations are played on ``generator``'s training objects.

    Returns the summary entries: ``validation_return_teacher`` (and ``validation_teacher``: mean
    T, finished share); with cloning also ``validation_return_cloned``, ``validation_cloned``,
    ``imitation`` (the last epoch's losses and accuracy) and ``imitation_steps``.
    """
    from armtable.agents.imitation import collect_demonstrations, merge, pretrain
    from armtable.envs.goal_ordering import greedy_move_action
    from armtable.envs.table_angle import dm_action

    teach = greedy_move_action if config.env == "goal_ordering" else dm_action
    teacher = validation.returns(lambda obs, env: teach(env)).mean()
    entries: dict[str, Any] = {"validation_return_teacher": float(teacher), "validation_teacher": validation.last}
    if progress:
        print(f"{teach.__name__} on the validation pool: mean return {teacher:.4f}", file=sys.stderr, flush=True)
    if config.policy_kind == "mlp" or config.imitation_episodes == 0:
        return entries
    train = make_env(config, generator, oracles=validation.env.unwrapped.oracles)
    demo = collect_demonstrations(train, teach, config.imitation_episodes, seed=config.seed * 100_003,
                                  progress=progress)  # fmt: skip
    stats = pretrain(model.policy, demo, epochs=config.imitation_epochs, lr=config.imitation_lr, seed=config.seed,
                     batch_size=config.imitation_batch_size, progress=progress)  # fmt: skip

    def student(obs: dict[str, np.ndarray], env: Any) -> int:
        return int(model.predict(obs, action_masks=env.unwrapped.action_masks(), deterministic=False)[0])

    for round_ in range(1, config.dagger_rounds + 1):  # the student's states, the teacher's labels
        more = collect_demonstrations(train, teach, max(1, config.imitation_episodes // 2),
                                      seed=config.seed * 100_003 + 10_000 * round_, actor=student)  # fmt: skip
        demo = merge(demo, more)
        stats = pretrain(model.policy, demo, epochs=max(1, config.imitation_epochs // 2), lr=config.imitation_lr,
                         seed=config.seed + round_, batch_size=config.imitation_batch_size,
                         progress=progress)  # fmt: skip
    cloned = validation.run(model)
    if progress:
        print(f"cloned policy on the validation pool: mean return {cloned:.4f}", file=sys.stderr, flush=True)
    save_model(model, out / "best_model.zip")
    entries.update(validation_return_cloned=cloned, validation_cloned=validation.last, imitation=stats,
                   imitation_steps=len(demo))  # fmt: skip
    return entries


def save_model(model: Any, path: str | Path) -> Path:
    """``model.save`` into memory, then :func:`~armtable.planners.fileio.write_atomic` to ``path``; returns ``path``.

    SB3's own ``save(path)`` writes the zip in place: a kill while it writes leaves a half zip
    under the final name. Here the file appears complete or not at all. Then the weights-only
    policy file beside it (``X.zip`` -> ``X.policy.pt``, recording the zip's SHA-256:
    :func:`armtable.agents.policy_file.save_policy_file`), also atomically; a kill between the
    two leaves a policy file that evaluation refuses as written for another zip.
    """
    from armtable.agents.policy_file import save_policy_file

    buffer = io.BytesIO()
    model.save(buffer)
    written = write_atomic(path, buffer.getvalue())
    save_policy_file(model, written)
    return written


def _callbacks(config: PPOConfig, out: Path, validation: Any, curve: list[dict[str, float]]) -> Any:
    """Checkpoints every ``checkpoint_freq`` steps and a validation every ``eval_freq``, all written atomically.

    The checkpoint names are SB3's ``CheckpointCallback``'s (``ppo_<steps>_steps.zip``). The
    validation plays every object of the validation pool once with the deterministic policy;
    a new best mean return saves ``best_model.zip``; each point is appended to ``curve`` and
    ``learning_curve.json`` and logged to TensorBoard (``validation/mean_return``).
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class Callback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.last_validation = self.last_checkpoint = 0

        def _on_step(self) -> bool:
            steps = self.num_timesteps
            if steps - self.last_checkpoint >= config.checkpoint_freq:
                self.last_checkpoint = steps
                save_model(self.model, out / "checkpoints" / f"ppo_{steps}_steps.zip")
            if steps - self.last_validation >= config.eval_freq:
                self.last_validation = steps
                mean = validation.run(self.model)
                best = max((p["mean_return"] for p in curve), default=-np.inf)
                curve.append({"steps": steps, "mean_return": mean, **validation.last})
                write_json(out / "learning_curve.json", curve)
                self.logger.record("validation/mean_return", mean)
                if mean > best:
                    save_model(self.model, out / "best_model.zip")
            return True

    return Callback()


class _Validation:
    """Plays every object of a validation pool once (reset with ``options={"instance": ...}``)."""

    def __init__(self, env: Any, instances: list[Any]) -> None:
        self.env, self.instances = env, instances
        self.last: dict[str, float] = {}

    def returns(self, act: Any) -> np.ndarray:
        """Returns of ``act(obs, env) -> action`` on each object; also sets :attr:`last` (mean T, finished share)."""
        out, times = [], []
        for instance in self.instances:
            obs, _ = self.env.reset(options={"instance": instance})
            done, total, info = False, 0.0, {}
            while not done:
                obs, reward, terminated, truncated, info = self.env.step(int(act(obs, self.env)))
                total += float(reward)
                done = terminated or truncated
            out.append(total)
            if "solution" in info:
                times.append(info["solution"]["working_time_s"])
        self.last = {"finished": len(times) / len(self.instances),
                     "mean_working_time_s": float(np.mean(times)) if times else float("nan")}  # fmt: skip
        return np.asarray(out)

    def run(self, model: Any) -> float:
        """The mean return of ``model``'s deterministic policy."""

        def act(obs: dict[str, np.ndarray], env: Any) -> int:
            return int(model.predict(obs, action_masks=env.unwrapped.action_masks(), deterministic=True)[0])

        return float(self.returns(act).mean())


def pool_instances(generator: Any) -> list[Any]:
    """Every object of a pooled generator (a mixture: of each component's pool, in order)."""
    if hasattr(generator, "generators"):
        return [inst for part in generator.generators for inst in pool_instances(part)]
    if hasattr(generator, "instances"):
        return list(generator.instances)
    return [generator.pool_instance(i) for i in range(generator.pool_size)]


def load_model(path: str | Path, *, env: Any | None = None, tensorboard_log: str | None = None) -> Any:
    """``MaskablePPO.load(path)`` on the CPU; a file that is not a complete MaskablePPO zip is an :class:`InputError`.

    Trusted files only: the zip's ``data`` entry is unpickled, which runs any code the file names
    (evaluation reads the weights-only policy file beside it instead). ``env`` (to resume
    training) must have the observation and action spaces the model was trained with; a mismatch
    is an :class:`InputError` too.
    """
    from sb3_contrib import MaskablePPO

    path = Path(path)
    if path.is_dir():
        raise InputError(path, "checkpoint", "is a directory, expected a .zip of `armtable train --algo ppo`")
    names = set(check_zip_sizes(path))  # before anything reads a member: no damaged size is allocated
    try:
        with zipfile.ZipFile(path) as archive:
            damaged = archive.testzip()
    except Exception as exc:  # reading a damaged file can fail in any way
        raise InputError(path, "checkpoint", f"not a zip archive: truncated, or not a MaskablePPO checkpoint "
                                             f"({exception_reason(exc)})") from None  # fmt: skip
    for entry in ("data", "policy.pth"):
        if entry not in names:
            raise InputError(path, entry, "missing from the zip: not a MaskablePPO checkpoint")
    if damaged is not None:
        raise InputError(path, damaged, "damaged zip entry (CRC check failed)")
    try:
        return MaskablePPO.load(path, env=env, device="cpu", tensorboard_log=tensorboard_log)
    except Exception as exc:  # reading a damaged file can fail in any way
        field = "observation_space" if "spaces do not match" in str(exc) else "data"
        raise InputError(path, field, f"not a MaskablePPO checkpoint of this env ({exception_reason(exc)})") from None


def _tensorboard(out: Path) -> str | None:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        print("tensorboard is not installed: no TensorBoard logs", file=sys.stderr)
        return None
    return str(out / "tb")
