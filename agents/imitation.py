"""Behaviour cloning of a teacher in an armtable env: MaskablePPO's starting policy and critic.

PPO from a random policy in ``GoalOrdering-v1`` spends its first hours learning what the
observation already says (the quickest move is usually good). So training starts from the
``greedy_move`` teacher (:func:`armtable.envs.goal_ordering.greedy_move_action`): episodes played
by it on the training pool give (observation, mask, action, return-to-go) rows;
:func:`pretrain` fits the actor by cross-entropy on the teacher's actions (masked, as PPO samples
them) and the critic by least squares on the returns-to-go, so that PPO's first updates
start from a calibrated value and do not unlearn the teacher. PPO then improves on it in the
env's own reward.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

__all__ = ["Demonstrations", "collect_demonstrations", "merge", "pretrain"]


@dataclass
class Demonstrations:
    """Teacher steps: ``obs`` (key -> (S, ...) float32), ``masks`` (S, A) bool, ``actions`` (S,), ``returns`` (S,).

    ``episode_returns`` holds each finished episode's return (minus its T in s, with the
    greedy reward).
    """

    obs: dict[str, np.ndarray]
    masks: np.ndarray
    actions: np.ndarray
    returns: np.ndarray
    episode_returns: np.ndarray

    def __len__(self) -> int:
        return len(self.actions)


def collect_demonstrations(env: Any, teacher: Callable[[Any], int], episodes: int, *, seed: int = 0,
                           actor: Callable[[Any, Any], int] | None = None, progress: bool = False
                           ) -> Demonstrations:  # fmt: skip
    """``episodes`` episodes labelled by ``teacher(env) -> action`` in ``env`` (a Gymnasium env, maybe wrapped,
    whose ``unwrapped`` has ``action_masks()``).

    The teacher's action is the label of every step; the step itself takes ``actor(obs, env)``
    if given (DAgger, Ross et al. 2011: the states the student visits, labelled by the teacher),
    else the teacher's action. Returns-to-go are those of the episodes as played.

    Episode ``k`` is ``env.reset(seed=seed + k)``; the return-to-go of a step is the sum of the
    rewards from it to the episode's end (no discount: the env's reward is minus the time, s).
    """
    keys = list(env.observation_space.spaces)
    obs_rows: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    masks, actions, returns, totals = [], [], [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        rewards: list[float] = []
        done = False
        while not done:
            mask = np.asarray(env.unwrapped.action_masks(), dtype=bool)
            action = int(teacher(env))
            for key in keys:
                obs_rows[key].append(np.asarray(obs[key], dtype=np.float32))
            masks.append(mask)
            actions.append(action)
            taken = action if actor is None else int(actor(obs, env))
            obs, reward, terminated, truncated, _ = env.step(taken)
            rewards.append(float(reward))
            done = terminated or truncated
        returns += list(np.cumsum(rewards[::-1])[::-1])
        totals.append(sum(rewards))
        if progress and (k + 1) % 16 == 0:
            print(f"imitation: {k + 1}/{episodes} teacher episodes, mean return {np.mean(totals):.3f}",
                  file=sys.stderr, flush=True)  # fmt: skip
    return Demonstrations({k: np.stack(v) for k, v in obs_rows.items()}, np.stack(masks), np.asarray(actions),
                          np.asarray(returns, dtype=np.float32), np.asarray(totals))  # fmt: skip


def merge(a: Demonstrations, b: Demonstrations) -> Demonstrations:
    """The rows of ``a`` then those of ``b`` (DAgger's aggregated data set)."""
    return Demonstrations({k: np.concatenate([a.obs[k], b.obs[k]]) for k in a.obs}, np.concatenate([a.masks, b.masks]),
                          np.concatenate([a.actions, b.actions]), np.concatenate([a.returns, b.returns]),
                          np.concatenate([a.episode_returns, b.episode_returns]))  # fmt: skip


def pretrain(policy: Any, data: Demonstrations, *, epochs: int = 10, batch_size: int = 256, lr: float = 1e-3,
             value_weight: float = 0.5, seed: int = 0, progress: bool = False) -> dict[str, float]:  # fmt: skip
    """Fit ``policy`` (a MaskableActorCriticPolicy) to ``data``: cross-entropy on the actions plus value MSE.

    Its own Adam (lr ``lr``), minibatches drawn by ``seed``. Returns the last epoch's mean
    ``loss_actor``, ``loss_value`` and ``accuracy`` (the share of steps where the policy's most
    likely allowed action is the teacher's).
    """
    generator = torch.Generator().manual_seed(int(seed))
    optimizer = torch.optim.Adam(policy.parameters(), lr=lr)
    obs = {k: torch.as_tensor(v) for k, v in data.obs.items()}
    masks, actions = torch.as_tensor(data.masks), torch.as_tensor(data.actions)
    returns = torch.as_tensor(data.returns)
    policy.set_training_mode(True)
    stats: dict[str, float] = {}
    for epoch in range(epochs):
        order = torch.randperm(len(data), generator=generator)
        sums = np.zeros(3)
        for start in range(0, len(data), batch_size):
            idx = order[start : start + batch_size]
            batch = {k: v[idx] for k, v in obs.items()}
            values, log_prob, _ = policy.evaluate_actions(batch, actions[idx], action_masks=masks[idx])
            loss_actor = -log_prob.mean()
            loss_value = torch.nn.functional.mse_loss(values.flatten(), returns[idx])
            loss = loss_actor + value_weight * loss_value
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
            optimizer.step()
            with torch.no_grad():
                logits = policy.get_distribution(batch, action_masks=masks[idx]).distribution.logits
                hit = (logits.argmax(-1) == actions[idx]).float().mean()
            sums += np.array([loss_actor.item(), loss_value.item(), hit.item()]) * len(idx)
        stats = dict(zip(("loss_actor", "loss_value", "accuracy"), (sums / len(data)).tolist(), strict=True))
        if progress:
            line = (f"imitation epoch {epoch + 1}/{epochs}: actor {stats['loss_actor']:.3f}, "
                    f"value {stats['loss_value']:.4f}, accuracy {stats['accuracy']:.3f}")  # fmt: skip
            print(line, file=sys.stderr, flush=True)
    policy.set_training_mode(False)
    return stats
