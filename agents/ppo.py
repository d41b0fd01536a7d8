"""MaskablePPO (sb3-contrib) on the armtable envs, with the masks of their ``action_masks()``.

Training objects come from a pool (:class:`armtable.envs.generator.RandomInstanceGenerator` with
``pool_seed``), evaluation episodes from a second pool (``pool_seed + 1``); neither uses the
seeds of the held-out test objects. ``max_goals`` fixes the padded observation size, so a
policy trained on small objects runs on objects up to that size (75: the paper's largest).

A run directory holds ``config.json``, ``checkpoints/ppo_<steps>_steps.zip`` (every
``checkpoint_freq`` steps), ``best_model.zip`` (sb3-contrib's ``MaskableEvalCallback``: the best
mean evaluation return; what evaluation loads), ``final.zip``, ``summary.json`` and TensorBoard
logs under ``tb/``. ``resume`` continues from any of these zips, counting its steps. Ctrl-C stops
after saving ``interrupted.zip``. Every zip is written atomically (:func:`save_model`), so a
kill at any moment leaves only complete checkpoints; :func:`load_model` refuses a damaged or
foreign file with an :class:`~armtable.planners.fileio.InputError` naming it.

Beside every zip, :func:`save_model` writes its weights-only policy file (``X.zip`` ->
``X.policy.pt``, :mod:`armtable.agents.policy_file`): what evaluation reads. The zip itself is
a pickle (``MaskablePPO.load`` runs code the file names): :func:`load_model`, and so
``--resume``, is for trusted files only, e.g. the user's own run.
"""

from __future__ import annotations

import io
import sys
import time
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from armtable.planners.fileio import InputError, check_zip_sizes, exception_reason, write_atomic, write_json

__all__ = ["ENV_NAMES", "PPOConfig", "load_model", "make_env", "save_model", "train_ppo"]

#: ``--env`` names of ``armtable train`` and their Gymnasium ids.
ENV_NAMES: dict[str, str] = {"goal_ordering": "armtable/GoalOrdering-v0", "table_angle": "armtable/TableAngle-v0"}


@dataclass(frozen=True)
class PPOConfig:
    """Settings of :func:`train_ppo` (PPO's own are SB3's names)."""

    env: str = "goal_ordering"
    timesteps: int = 20_000
    seed: int = 0
    n_goals: tuple[int, int] = (10, 25)
    max_goals: int = 75
    pool_size: int = 64
    eval_pool_size: int = 8
    pool_seed: int = 7100
    n_steps: int = 512
    batch_size: int = 64
    n_epochs: int = 5
    learning_rate: float = 3e-4
    gamma: float = 1.0
    eval_freq: int = 2_000
    checkpoint_freq: int = 5_000

    def __post_init__(self) -> None:
        if self.env not in ENV_NAMES:
            raise ValueError(f"env must be one of {list(ENV_NAMES)}, got {self.env!r}")
        if not 1 <= self.n_goals[0] <= self.n_goals[1] <= self.max_goals:
            raise ValueError(f"n_goals must be a range (low, high), 1 <= low <= high <= max_goals, got {self.n_goals}")
        counts = ("timesteps", "max_goals", "pool_size", "eval_pool_size", "n_steps", "batch_size", "n_epochs",
                  "eval_freq", "checkpoint_freq")  # fmt: skip
        for name in counts:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not self.learning_rate > 0:
            raise ValueError(f"learning_rate must be > 0, got {self.learning_rate}")
        if not 0 <= self.gamma <= 1:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["n_goals"] = list(self.n_goals)
        return out


def make_env(config: PPOConfig, pool_seed: int, pool_size: int) -> Any:
    """One env of ``config.env`` over a pool of random objects, in a ``Monitor`` (episode returns)."""
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    import armtable.envs  # noqa: F401  (registers the ids)
    from armtable.envs.generator import RandomInstanceGenerator

    generator = RandomInstanceGenerator(config.n_goals, pool_size=pool_size, pool_seed=pool_seed)
    env = gym.make(ENV_NAMES[config.env], generator=generator, max_goals=config.max_goals)
    return Monitor(env)


def train_ppo(config: PPOConfig, out: str | Path, *, resume: str | Path | None = None, progress: bool = True) -> dict:
    """Train (or resume) MaskablePPO in ``out`` (see the module docstring); returns the run summary.

    A ``resume`` file that is not a checkpoint of this env is an :class:`InputError`, raised
    before anything is written to ``out``.
    """
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    out = Path(out)
    train_env = DummyVecEnv([lambda: make_env(config, config.pool_seed, config.pool_size)])
    eval_env = DummyVecEnv([lambda: make_env(config, config.pool_seed + 1, config.eval_pool_size)])
    train_env.seed(config.seed)
    eval_env.seed(config.seed + 1)
    tb = _tensorboard(out)
    if resume is not None:
        model = load_model(resume, env=train_env, tensorboard_log=tb)
    else:
        model = MaskablePPO(
            "MultiInputPolicy", train_env, n_steps=config.n_steps, batch_size=config.batch_size,
            n_epochs=config.n_epochs, learning_rate=config.learning_rate, gamma=config.gamma, seed=config.seed,
            tensorboard_log=tb, device="cpu", verbose=0,
        )  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", {"algo": "ppo", **config.to_dict()})
    callbacks = _callbacks(config, out, eval_env)
    remaining = max(0, config.timesteps - model.num_timesteps)
    started = time.perf_counter()
    interrupted = False
    try:
        model.learn(remaining, callback=callbacks, progress_bar=progress, reset_num_timesteps=resume is None,
                    tb_log_name="ppo")  # fmt: skip
    except KeyboardInterrupt:
        interrupted = True
        print("interrupted: saving interrupted.zip; best_model.zip keeps the best policy", file=sys.stderr)
    wall = time.perf_counter() - started
    save_model(model, out / ("interrupted.zip" if interrupted else "final.zip"))
    if not (out / "best_model.zip").exists():
        save_model(model, out / "best_model.zip")
    summary = {"algo": "ppo", "env": config.env, "timesteps": int(model.num_timesteps), "wall_s": wall,
               "interrupted": interrupted, "policy": str(out / "best_model.zip")}  # fmt: skip
    write_json(out / "summary.json", summary)
    return summary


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


def _callbacks(config: PPOConfig, out: Path, eval_env: Any) -> Any:
    """Checkpoints every ``checkpoint_freq`` steps and the best model of each evaluation, all written atomically.

    The checkpoint names are SB3's ``CheckpointCallback``'s (``ppo_<steps>_steps.zip``) and the
    evaluation is sb3-contrib's ``MaskableEvalCallback``; both would ``model.save(path)`` in place.
    """
    from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    class Checkpoints(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls % config.checkpoint_freq == 0:
                save_model(self.model, out / "checkpoints" / f"ppo_{self.num_timesteps}_steps.zip")
            return True

    class SaveBest(BaseCallback):  # called by the evaluation on a new best mean return
        def _on_step(self) -> bool:
            save_model(self.model, out / "best_model.zip")
            return True

    evaluation = MaskableEvalCallback(eval_env, n_eval_episodes=config.eval_pool_size, eval_freq=config.eval_freq,
                                      callback_on_new_best=SaveBest(), deterministic=True, verbose=0)  # fmt: skip
    return CallbackList([Checkpoints(), evaluation])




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
