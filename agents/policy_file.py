"""Weights-only policy files of MaskablePPO: ``X.zip`` -> ``X.policy.pt``, read without unpickling objects.

SB3 saves a model as a zip whose ``data`` entry holds pickled objects (schedules, spaces,
classes): loading it runs whatever code the file names. Beside every zip that
:func:`armtable.agents.ppo.save_model` writes lies a policy file of the same stem (``X.zip`` ->
``X.policy.pt``, :func:`policy_path`), a ``torch.save`` of tensors and plain data only that
evaluation reads with ``torch.load(..., weights_only=True)``. Its keys (format
:data:`POLICY_FORMAT`):

- ``format``: ``"armtable-ppo-policy/1"``;
- ``policy_class``: a name of :data:`POLICY_CLASSES` (e.g. ``"MultiInputPolicy"``);
- ``policy_kwargs``: the model's ``policy_kwargs``, plain data only; the policy is rebuilt as
  ``cls(observation_space, action_space, lr_schedule, **policy_kwargs)``, as SB3 builds it;
- ``observation_space`` / ``action_space``: plain descriptions of the Gymnasium spaces
  (:func:`space_to_plain`: ``{"type": "Dict", "spaces": [[key, space], ...]}``,
  ``{"type": "Box", "shape": [...], "dtype": "float32", "low": tensor, "high": tensor}``,
  ``{"type": "Discrete", "n": int, "start": int}``, ``MultiDiscrete`` (``nvec`` tensor),
  ``MultiBinary`` (``n``: an int or a list));
- ``num_timesteps``: the model's training steps;
- ``zip_sha256``: the SHA-256 of the zip it was written beside (a policy file beside another
  zip, e.g. after the zip alone was copied, is refused), or None;
- ``state_dict``: ``policy.state_dict()``.

:func:`load_policy_file` gives a :class:`LoadedPolicy`, which offers what the agents of
:mod:`armtable.agents.policies` use of a ``MaskablePPO`` model: ``observation_space``,
``action_space``, ``num_timesteps``, ``predict`` and ``set_random_seed``. Any damage is an
:class:`~armtable.planners.fileio.InputError` naming the file, the field and the reason.
"""

from __future__ import annotations

import hashlib
import io
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from sb3_contrib.common.maskable.policies import MaskableMultiInputActorCriticPolicy

from armtable.agents.goal_attention import GoalAttentionPolicy
from armtable.agents.slot_scoring import SlotScoringPolicy
from armtable.planners.fileio import InputError, check_zip_sizes, exception_reason, short_repr, write_atomic

__all__ = [
    "POLICY_CLASSES",
    "POLICY_FORMAT",
    "POLICY_SUFFIX",
    "LoadedPolicy",
    "load_policy_file",
    "policy_path",
    "save_policy_file",
    "space_from_plain",
    "space_to_plain",
]

POLICY_FORMAT = "armtable-ppo-policy/1"
#: What replaces a zip's ``.zip``: ``X.zip`` -> ``X.policy.pt``.
POLICY_SUFFIX = ".policy.pt"
#: The SB3 policy classes a policy file may name, by name (add a custom policy class here).
POLICY_CLASSES: dict[str, type] = {
    "MultiInputPolicy": MaskableMultiInputActorCriticPolicy,
    "GoalAttentionPolicy": GoalAttentionPolicy,
    "SlotScoringPolicy": SlotScoringPolicy,
}
#: Box dtypes a space description may name.
_DTYPES = ("float16", "float32", "float64", "int8", "int16", "int32", "int64", "uint8", "bool")
_KEYS = ("format", "policy_class", "policy_kwargs", "observation_space", "action_space", "num_timesteps",
         "zip_sha256", "state_dict")  # fmt: skip


def policy_path(zip_path: str | Path) -> Path:
    """The policy file beside a MaskablePPO zip: ``X.zip`` -> ``X.policy.pt``."""
    zip_path = Path(zip_path)
    return zip_path.with_name(zip_path.name.removesuffix(".zip") + POLICY_SUFFIX)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _is_plain(value: Any) -> bool:
    """Plain data: None, bool, int, float, str, and lists, tuples and str-keyed dicts of them."""
    if value is None or isinstance(value, bool | int | float | str):
        return True
    if isinstance(value, list | tuple):
        return all(_is_plain(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _is_plain(v) for k, v in value.items())
    return False


def space_to_plain(space: spaces.Space) -> dict[str, Any]:
    """A plain description of a Gymnasium space (tensors for arrays); ``ValueError`` for a kind not described."""
    if isinstance(space, spaces.Dict):
        return {"type": "Dict", "spaces": [[key, space_to_plain(sub)] for key, sub in space.spaces.items()]}
    if isinstance(space, spaces.Box):
        low, high = torch.from_numpy(np.array(space.low)), torch.from_numpy(np.array(space.high))
        shape = [int(d) for d in space.shape]
        return {"type": "Box", "shape": shape, "dtype": str(space.dtype), "low": low, "high": high}
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.MultiDiscrete):
        return {"type": "MultiDiscrete", "nvec": torch.from_numpy(np.array(space.nvec, dtype=np.int64))}
    if isinstance(space, spaces.MultiBinary):
        n = space.n
        return {"type": "MultiBinary", "n": int(n) if np.ndim(n) == 0 else [int(d) for d in n]}
    raise ValueError(f"a {type(space).__name__} space cannot be written to a policy file")


def _int(value: Any, where: str, low: int, high: int) -> int:
    if type(value) is not int or not low <= value <= high:
        raise ValueError(f"{where}: expected an integer in [{low}, {high}], got {short_repr(value)}")
    return value


def _shape(value: Any, where: str, limit: int) -> tuple[int, ...]:
    if not isinstance(value, list | tuple) or len(value) > 8:
        raise ValueError(f"{where}: expected a list of at most 8 sizes, got {short_repr(value)}")
    shape = tuple(_int(d, where, 1, limit) for d in value)
    if int(np.prod(shape, dtype=np.float64)) > limit:
        raise ValueError(f"{where}: {shape} holds more entries than the policy has weights")
    return shape


def _array(value: Any, where: str, shape: tuple[int, ...], dtype: str) -> np.ndarray:
    if not isinstance(value, torch.Tensor) or tuple(value.shape) != shape:
        got = tuple(value.shape) if isinstance(value, torch.Tensor) else short_repr(value)
        raise ValueError(f"{where}: expected a tensor of shape {list(shape)}, got {got}")
    return value.detach().cpu().numpy().astype(dtype, copy=True)


def space_from_plain(data: Any, where: str = "", limit: int = 10**8) -> spaces.Space:
    """The Gymnasium space of a :func:`space_to_plain` description; ``ValueError`` ``"<where>: reason"`` if damaged.

    ``limit`` bounds every size (a damaged size must not make the policy allocate it).
    """
    kind = data.get("type") if isinstance(data, dict) else None
    here = where or "space"
    if kind == "Dict":
        items = data.get("spaces")
        if not isinstance(items, list) or not all(isinstance(i, list | tuple) and len(i) == 2 for i in items):
            raise ValueError(f"{here}.spaces: expected a list of [key, space] pairs")
        keys = [key for key, _ in items]
        if not all(isinstance(k, str) for k in keys) or len(set(keys)) != len(keys):
            raise ValueError(f"{here}.spaces: keys must be distinct strings")
        return spaces.Dict([(key, space_from_plain(sub, f"{where}.{key}" if where else key, limit))
                            for key, sub in items])  # fmt: skip
    if kind == "Box":
        dtype = data.get("dtype")
        if dtype not in _DTYPES:
            raise ValueError(f"{here}.dtype: expected one of {', '.join(_DTYPES)}, got {short_repr(dtype)}")
        shape = _shape(data.get("shape"), f"{here}.shape", limit)
        low = _array(data.get("low"), f"{here}.low", shape, dtype)
        high = _array(data.get("high"), f"{here}.high", shape, dtype)
        if np.any(low > high):
            raise ValueError(f"{here}: low above high")
        return spaces.Box(low=low, high=high, shape=shape, dtype=np.dtype(dtype))
    if kind == "Discrete":
        n = _int(data.get("n"), f"{here}.n", 1, limit)
        return spaces.Discrete(n, start=_int(data.get("start"), f"{here}.start", -(2**62), 2**62))
    if kind == "MultiDiscrete":
        nvec = data.get("nvec")
        if not isinstance(nvec, torch.Tensor) or nvec.dim() != 1 or not 0 < nvec.numel() <= limit:
            raise ValueError(f"{here}.nvec: expected a non-empty 1-d tensor")
        values = nvec.to(torch.int64).numpy()
        if np.any(values < 1) or np.any(values > limit):
            raise ValueError(f"{here}.nvec: sizes must be in [1, {limit}]")
        return spaces.MultiDiscrete(values)
    if kind == "MultiBinary":
        n = data.get("n")
        if type(n) is int:
            return spaces.MultiBinary(_int(n, f"{here}.n", 1, limit))
        return spaces.MultiBinary(list(_shape(n, f"{here}.n", limit)))
    raise ValueError(f"{here}.type: expected Dict, Box, Discrete, MultiDiscrete or MultiBinary, got {short_repr(kind)}")


def _class_name(policy: Any) -> str:
    for name, cls in POLICY_CLASSES.items():
        if type(policy) is cls:
            return name
    raise ValueError(f"{type(policy).__name__} is not in POLICY_CLASSES: it cannot be written to a policy file")


def save_policy_file(model: Any, zip_path: str | Path) -> Path:
    """Write the weights-only policy file of ``model`` beside ``zip_path`` (``X.zip`` -> ``X.policy.pt``), atomically.

    ``model`` is a MaskablePPO (anything with ``policy``, ``policy_kwargs``, ``observation_space``,
    ``action_space`` and ``num_timesteps``); its policy class must be in :data:`POLICY_CLASSES`
    and its ``policy_kwargs`` plain data, else ``ValueError``. The SHA-256 of ``zip_path`` is
    recorded if that file exists (write the zip first). Returns the policy file's path.
    """
    zip_path = Path(zip_path)
    kwargs = dict(getattr(model, "policy_kwargs", None) or {})
    if not _is_plain(kwargs):
        raise ValueError(f"policy_kwargs {short_repr(kwargs, 80)} are not plain data: no policy file can hold them")
    state = {
        "format": POLICY_FORMAT,
        "policy_class": _class_name(model.policy),
        "policy_kwargs": kwargs,
        "observation_space": space_to_plain(model.observation_space),
        "action_space": space_to_plain(model.action_space),
        "num_timesteps": int(model.num_timesteps),
        "zip_sha256": _sha256(zip_path) if zip_path.is_file() else None,
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.policy.state_dict().items()},
    }
    buffer = io.BytesIO()
    torch.save(state, buffer)
    return write_atomic(policy_path(zip_path), buffer.getvalue())


class LoadedPolicy:
    """A MaskablePPO policy read from a policy file: what evaluation uses of a ``MaskablePPO`` model."""

    def __init__(self, policy: Any, num_timesteps: int, path: Path) -> None:
        self.policy, self.num_timesteps, self.path = policy, num_timesteps, path
        self.observation_space = policy.observation_space
        self.action_space = policy.action_space

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, Any]:
        """``MaskablePPO.predict``: the policy's action (and recurrent state, None) for ``observation``."""
        return self.policy.predict(observation, state, episode_start, deterministic, action_masks=action_masks)

    def set_random_seed(self, seed: int) -> None:
        """Seed sampling as ``MaskablePPO.set_random_seed`` does (python, numpy, torch; the action space)."""
        from stable_baselines3.common.utils import set_random_seed

        set_random_seed(int(seed))
        self.action_space.seed(int(seed))


def _constant_schedule(_: float) -> float:
    return 0.0  # the optimizer SB3 builds with the policy is never stepped here


def _plain_ints(value: Any) -> list[int]:
    if isinstance(value, bool):
        return []
    if isinstance(value, int):
        return [value]
    if isinstance(value, list | tuple):
        return [i for v in value for i in _plain_ints(v)]
    if isinstance(value, dict):
        return [i for v in value.values() for i in _plain_ints(v)]
    return []


def load_policy_file(path: str | Path, *, zip_path: str | Path | None = None) -> LoadedPolicy:
    """The policy of a policy file, read weights-only (no code from the file runs).

    ``zip_path``: the zip it must have been written beside (its SHA-256 must match). Every damage
    is an :class:`~armtable.planners.fileio.InputError` naming the file, the field and the reason.
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(path, "policy file", "is a directory, expected a .policy.pt of `armtable train --algo ppo`")
    if not path.is_file():
        raise InputError(path, "policy file", "no such file")
    check_zip_sizes(path, "policy file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except pickle.UnpicklingError as exc:
        from armtable.agents.reinforce import weights_only_reason

        reason = f"not loadable as weights only ({weights_only_reason(exc)}): a policy file holds only tensors and data"
        raise InputError(path, "policy file", reason) from None
    except Exception as exc:  # reading a damaged file can fail in any way
        raise InputError(path, "policy file", f"not a readable policy file: truncated, or not a PyTorch file "
                                              f"({exception_reason(exc)})") from None  # fmt: skip
    if not isinstance(data, dict) or data.get("format") != POLICY_FORMAT:
        raise InputError(path, "format", f"expected {POLICY_FORMAT!r} (a .policy.pt of `armtable train --algo ppo`)")
    for key in _KEYS:
        if key not in data:
            raise InputError(path, key, "missing from the policy file")
    weights = data["state_dict"]
    if (
        not isinstance(weights, dict)
        or not weights
        or not all(isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in weights.items())
    ):
        raise InputError(path, "state_dict", "expected a non-empty dict of named tensors")
    limit = sum(int(v.numel()) for v in weights.values())  # held by the file: bounds every size it declares
    name = data["policy_class"]
    if not isinstance(name, str) or name not in POLICY_CLASSES:
        raise InputError(path, "policy_class", f"unknown {short_repr(name)}; known: {', '.join(POLICY_CLASSES)}")
    kwargs = data["policy_kwargs"]
    if not isinstance(kwargs, dict) or not _is_plain(kwargs):
        raise InputError(path, "policy_kwargs", "expected a dict of plain data (str keys)")
    if any(abs(i) > limit for i in _plain_ints(kwargs)):
        raise InputError(path, "policy_kwargs", "a size larger than the policy's weights")
    built: dict[str, spaces.Space] = {}
    for key in ("observation_space", "action_space"):
        try:
            built[key] = space_from_plain(data[key], key, limit)
        except ValueError as exc:
            field, _, reason = str(exc).partition(": ")
            raise InputError(path, field, reason) from None
    steps = data["num_timesteps"]
    if type(steps) is not int or steps < 0:
        raise InputError(path, "num_timesteps", f"expected a count, got {short_repr(steps)}")
    if zip_path is not None:
        zip_path = Path(zip_path)
        if data["zip_sha256"] != _sha256(zip_path):
            reason = (f"written for another {zip_path.name} (the zip's SHA-256 differs): rewrite it with "
                      f"`armtable convert-checkpoint {zip_path}`, or give --trust-checkpoint to unpickle the zip "
                      "(runs code from the file)")  # fmt: skip
            raise InputError(path, "zip_sha256", reason)
    try:
        policy = POLICY_CLASSES[name](built["observation_space"], built["action_space"], _constant_schedule, **kwargs)
    except Exception as exc:  # settings of another policy: any error of its constructor
        raise InputError(path, "policy_kwargs", f"do not build a {name} ({exception_reason(exc)})") from None
    try:
        policy.load_state_dict(weights)
    except (RuntimeError, KeyError, TypeError, ValueError) as exc:
        raise InputError(path, "state_dict", f"does not fit the policy ({exception_reason(exc)})") from None
    policy.set_training_mode(False)
    return LoadedPolicy(policy, steps, path)
