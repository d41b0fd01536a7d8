"""MaskablePPO (sb3-contrib) on the armtable envs, with the masks of their ``action_masks()``.

Training objects come from a pool (:class:`armtable.envs.generator.RandomInstanceGenerator` with
``pool_seed``), evaluation episodes from a second pool (``pool_seed + 1``); neither uses the
seeds of the held-out test objects. ``max_goals`` fixes the padded observation size, so a
policy trained on small objects runs on objects up to that size (75: the paper's largest).

A run directory holds ``config.json``, ``checkpoints/ppo_<steps>_steps.zip`` (SB3's
``CheckpointCallback``), ``best_model.zip`` (sb3-contrib's ``MaskableEvalCallback``: the best
mean evaluation return; what evaluation loads), ``final.zip``, ``summary.json`` and TensorBoard
logs under ``tb/``. ``resume`` continues from any of these zips, counting its steps. Ctrl-C stops
after saving ``interrupted.zip``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from armtable.planners.fileio import write_json

__all__ = ["ENV_NAMES", "PPOConfig", "make_env", "train_ppo"]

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
    """Train (or resume) MaskablePPO in ``out`` (see the module docstring); returns the run summary."""
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", {"algo": "ppo", **config.to_dict()})
    train_env = DummyVecEnv([lambda: make_env(config, config.pool_seed, config.pool_size)])
    eval_env = DummyVecEnv([lambda: make_env(config, config.pool_seed + 1, config.eval_pool_size)])
    train_env.seed(config.seed)
    eval_env.seed(config.seed + 1)
    tb = _tensorboard(out)
    if resume is not None:
        model = MaskablePPO.load(resume, env=train_env, device="cpu", tensorboard_log=tb)
    else:
        model = MaskablePPO(
            "MultiInputPolicy", train_env, n_steps=config.n_steps, batch_size=config.batch_size,
            n_epochs=config.n_epochs, learning_rate=config.learning_rate, gamma=config.gamma, seed=config.seed,
            tensorboard_log=tb, device="cpu", verbose=0,
        )  # fmt: skip
    callbacks = CallbackList([
        CheckpointCallback(config.checkpoint_freq, str(out / "checkpoints"), name_prefix="ppo"),
        MaskableEvalCallback(eval_env, n_eval_episodes=config.eval_pool_size, eval_freq=config.eval_freq,
                             best_model_save_path=str(out), deterministic=True, verbose=0),
    ])  # fmt: skip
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
    _save(model, out / ("interrupted.zip" if interrupted else "final.zip"))
    if not (out / "best_model.zip").exists():
        _save(model, out / "best_model.zip")
    summary = {"algo": "ppo", "env": config.env, "timesteps": int(model.num_timesteps), "wall_s": wall,
               "interrupted": interrupted, "policy": str(out / "best_model.zip")}  # fmt: skip
    write_json(out / "summary.json", summary)
    return summary


def _save(model: Any, path: Path) -> None:
    """``model.save`` to a temp file beside ``path``, then rename: no half-written zip."""
    import os

    tmp = path.with_name(f".{path.stem}.tmp.zip")
    model.save(tmp)
    os.replace(tmp, path)


def _tensorboard(out: Path) -> str | None:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        print("tensorboard is not installed: no TensorBoard logs", file=sys.stderr)
        return None
    return str(out / "tb")
