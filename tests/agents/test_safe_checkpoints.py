"""Loading a checkpoint never runs code from the file (issue 16, item 4).

Crafted files whose unpickling would create a marker file: a pointer ``.pt``, a MaskablePPO
``.zip`` (SB3's ``data`` entry) and a ``.policy.pt``. ``load_agent`` and ``armtable evaluate``
refuse each with one line (exit 2) and the marker never appears, unless ``--trust-checkpoint``
says to unpickle. Policy files round-trip (the same actions as the MaskablePPO model they were
written from) and pointer checkpoints of the old format convert to the weights-only one with the
same greedy orders.
"""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from armtable.agents.batch import collate
from armtable.agents.features import instance_tensors
from armtable.agents.policies import REPOSITORY_ROOT, PPOOrderingAgent, load_agent
from armtable.agents.policy_file import (
    POLICY_FORMAT,
    LoadedPolicy,
    load_policy_file,
    policy_path,
    save_policy_file,
    space_from_plain,
    space_to_plain,
)
from armtable.agents.ppo import load_model, save_model
from armtable.agents.reinforce import CHECKPOINT_FORMAT, load_attention, save_checkpoint
from armtable.cli import main
from armtable.planners.bound import tour_length

SHIPPED = REPOSITORY_ROOT / "agents" / "checkpoints"
POINTER = SHIPPED / "pointer_attention.pt"
ZIPS = {"goal_ordering": SHIPPED / "ppo_goal_ordering.zip", "table_angle": SHIPPED / "ppo_table_angle.zip"}


class Payload:
    """Unpickled, it creates ``marker`` (``open(marker, "w")``): stands for any code a file can run."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def _evaluate(path: Path, tmp_path: Path, *flags: str) -> list[str]:
    argv = ["evaluate", str(path), "--instances", "obj1", "--no-collision", "--no-bound",
            "--out", str(tmp_path / "eval" / "o.csv"), *flags]  # fmt: skip
    return argv


def _one_line(capsys: pytest.CaptureFixture[str], path: Path) -> str:
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"armtable: error: {path}: "), lines[0]
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


def _evil_pointer(folder: Path, marker: Path) -> Path:
    state = torch.load(POINTER, map_location="cpu", weights_only=True)
    state["extra"] = Payload(marker)
    path = folder / "evil.pt"
    torch.save(state, path)
    return path


def _evil_zip(folder: Path, marker: Path) -> Path:
    """The shipped GoalOrdering zip whose ``data`` entry's observation space unpickles the payload."""
    path = folder / "evil.zip"
    with zipfile.ZipFile(ZIPS["goal_ordering"]) as src, zipfile.ZipFile(path, "w") as dst:
        for item in src.infolist():
            raw = src.read(item)
            if item.filename == "data":
                data = json.loads(raw)
                data["observation_space"][":serialized:"] = base64.b64encode(pickle.dumps(Payload(marker))).decode()
                raw = json.dumps(data).encode()
            dst.writestr(item, raw)
    return path


def test_a_crafted_pointer_checkpoint_is_refused_and_runs_nothing(tmp_path, capsys):
    marker = tmp_path / "marker"
    evil = _evil_pointer(tmp_path, marker)
    with pytest.raises(ValueError, match=rf"^{evil}: checkpoint: not loadable as weights only .*--trust-checkpoint"):
        load_agent(evil)
    assert main(_evaluate(evil, tmp_path)) == 2
    assert "Unsupported global: GLOBAL io.open was not an allowed global" in _one_line(capsys, evil)
    assert not marker.exists() and not (tmp_path / "eval").exists()
    # --trust-checkpoint unpickles: what it means is that the file's code runs.
    load_agent(evil, trust_checkpoint=True)
    assert marker.exists()


def test_a_crafted_zip_without_policy_file_is_refused_unless_trusted(tmp_path, capsys):
    marker = tmp_path / "marker"
    evil = _evil_zip(tmp_path, marker)
    assert main(_evaluate(evil, tmp_path)) == 2
    line = _one_line(capsys, evil)
    assert line.endswith("policy file: no evil.policy.pt beside it; give --trust-checkpoint to unpickle the zip "
                         "(runs code from the file)")  # fmt: skip
    assert not marker.exists() and not (tmp_path / "eval").exists()
    with pytest.raises(ValueError):
        load_agent(evil, trust_checkpoint=True)  # SB3 unpickles the zip's data: the payload runs
    assert marker.exists()


def test_a_crafted_policy_file_is_refused_and_runs_nothing(tmp_path, capsys):
    marker = tmp_path / "marker"
    evil = _evil_zip(tmp_path, marker)
    state = torch.load(policy_path(ZIPS["goal_ordering"]), map_location="cpu", weights_only=True)
    state["policy_kwargs"] = {"net_arch": Payload(marker)}
    torch.save(state, policy_path(evil))
    for target in (evil, policy_path(evil)):
        assert main(_evaluate(target, tmp_path)) == 2
        line = _one_line(capsys, policy_path(evil))
        assert "policy file: not loadable as weights only (Unsupported global: GLOBAL io.open" in line
        with pytest.raises(ValueError, match=r"not loadable as weights only"):
            load_agent(target, trust_checkpoint=True)  # trust never unpickles a policy file
    assert not marker.exists() and not (tmp_path / "eval").exists()


def test_a_crafted_zip_is_never_read_when_its_policy_file_is_sound(tmp_path, capsys):
    """A sound policy file of the crafted zip (its SHA-256): evaluation reads only the policy file."""
    marker = tmp_path / "marker"
    evil = _evil_zip(tmp_path, marker)
    save_policy_file(load_model(ZIPS["goal_ordering"]), evil)  # the shipped policy, recorded beside the evil zip
    agent = load_agent(evil)
    assert isinstance(agent, PPOOrderingAgent) and isinstance(agent.model, LoadedPolicy)
    assert not marker.exists()
    # A policy file beside another zip than the one it was written for is refused: the zip changed.
    shutil.copy(policy_path(ZIPS["goal_ordering"]), policy_path(evil))
    assert main(_evaluate(evil, tmp_path)) == 2
    line = _one_line(capsys, policy_path(evil))
    assert "zip_sha256: written for another evil.zip (the zip's SHA-256 differs)" in line
    assert not marker.exists()


def test_a_copied_zip_with_a_stale_policy_file_loads_only_trusted(tmp_path):
    zip_path = tmp_path / "m.zip"
    shutil.copy(ZIPS["table_angle"], zip_path)
    shutil.copy(policy_path(ZIPS["goal_ordering"]), policy_path(zip_path))  # stale: of another zip
    with pytest.raises(ValueError, match=r"m\.policy\.pt: zip_sha256: written for another m\.zip"):
        load_agent(zip_path)
    agent = load_agent(zip_path, trust_checkpoint=True)  # the user's own zip: unpickled
    assert agent.name == "ppo_angle"
    assert main(["convert-checkpoint", str(zip_path)]) == 0  # rewrites the policy file from the zip
    assert load_agent(zip_path).name == "ppo_angle"


def _observations(env_name: str, n: int) -> list[tuple[dict, np.ndarray]]:
    """Observations (and masks) of a few steps of the env on a small random object."""
    from armtable.envs.generator import FixedInstanceGenerator
    from armtable.envs.goal_ordering import GoalOrderingEnv
    from armtable.envs.table_angle import TableAngleEnv
    from armtable.planners.problem.generator import random_instance

    instance = random_instance(6, np.random.default_rng(8106), name="held_n6")
    if env_name == "goal_ordering":
        env = GoalOrderingEnv(generator=FixedInstanceGenerator([instance]), max_goals=75)
    else:
        env = TableAngleEnv(generator=FixedInstanceGenerator([instance]), max_goals=75, max_branches=8)
    obs, _ = env.reset(seed=0)
    out, rng = [], np.random.default_rng(0)
    for _ in range(n):
        mask = env.action_masks()
        out.append((obs, mask))
        obs, _, done, truncated, _ = env.step(int(rng.choice(np.flatnonzero(mask))))
        if done or truncated:
            break
    return out


@pytest.mark.parametrize("env_name", ["goal_ordering", "table_angle"])
def test_shipped_policy_files_act_as_their_zips(env_name):
    model = load_model(ZIPS[env_name])
    policy = load_policy_file(policy_path(ZIPS[env_name]), zip_path=ZIPS[env_name])
    assert policy.observation_space == model.observation_space and policy.action_space == model.action_space
    assert policy.num_timesteps == model.num_timesteps
    observations = _observations(env_name, 4)
    assert len(observations) >= 3
    for k, (obs, mask) in enumerate(observations):
        expected, _ = model.predict(obs, action_masks=mask, deterministic=True)
        got, _ = policy.predict(obs, action_masks=mask, deterministic=True)
        assert int(got) == int(expected)
        model.set_random_seed(k)
        expected, _ = model.predict(obs, action_masks=mask, deterministic=False)
        policy.set_random_seed(k)
        got, _ = policy.predict(obs, action_masks=mask, deterministic=False)
        assert int(got) == int(expected)


def test_save_model_writes_a_policy_file_that_round_trips(tmp_path, small_instances):
    from sb3_contrib import MaskablePPO

    from armtable.agents.ppo import PPOConfig, make_env, training_generator

    config = PPOConfig(n_goals=(4, 6), max_goals=8, pool_size=1)
    env = make_env(config, training_generator(config, 7100, 1))
    model = MaskablePPO("MultiInputPolicy", env, seed=3, device="cpu", n_steps=64)
    zip_path = save_model(model, tmp_path / "run" / "m.zip")
    assert zip_path == tmp_path / "run" / "m.zip" and policy_path(zip_path).is_file()
    state = torch.load(policy_path(zip_path), weights_only=True)
    assert state["format"] == POLICY_FORMAT and state["policy_class"] == "MultiInputPolicy"
    assert sorted(state) == sorted(["format", "policy_class", "policy_kwargs", "observation_space", "action_space",
                                    "num_timesteps", "zip_sha256", "state_dict"])  # fmt: skip
    trusted = PPOOrderingAgent(zip_path, MaskablePPO.load(zip_path, device="cpu"))
    agent = load_agent(zip_path)
    assert isinstance(agent.model, LoadedPolicy)
    instance = small_instances[0]
    assert agent.plan(instance).order == trusted.plan(instance).order
    a = agent.plan(instance, decode="sample", samples=2, seed=4)
    b = trusted.plan(instance, decode="sample", samples=2, seed=4)
    assert a.order == b.order and a.stats == b.stats


def test_spaces_round_trip_through_their_plain_description():
    from gymnasium import spaces

    space = spaces.Dict([("b", spaces.Box(-1.0, np.array([1.0, 2.0]), dtype=np.float32)), ("a", spaces.Discrete(4, 1)),
                         ("m", spaces.MultiDiscrete([2, 3])), ("z", spaces.MultiBinary(5))])  # fmt: skip
    plain = space_to_plain(space)
    assert space_from_plain(plain) == space and list(space_from_plain(plain).spaces) == ["b", "a", "m", "z"]
    with pytest.raises(ValueError, match=r"^a\.n: expected an integer in \[1, 10\]"):
        space_from_plain({**plain, "spaces": [["a", {"type": "Discrete", "n": 11, "start": 0}]]}, limit=10)


def _policy_state() -> dict:  # a SlotScoringPolicy's file (the GoalOrdering agent's is a GoalAttentionPolicy)
    return torch.load(policy_path(ZIPS["table_angle"]), map_location="cpu", weights_only=True)


@pytest.mark.parametrize(
    "change, expected",
    [
        (lambda s: s.update(format="armtable-ppo-policy/0"), "format: expected 'armtable-ppo-policy/1'"),
        (lambda s: s.pop("num_timesteps"), "num_timesteps: missing from the policy file"),
        (lambda s: s.update(policy_class="MlpPolicy"), "policy_class: unknown 'MlpPolicy'; known: Multi"),
        (lambda s: s.update(policy_kwargs={"net_arch": [10**9]}), "policy_kwargs: a size larger than"),
        (lambda s: s.update(policy_kwargs={"bogus": 1}), "policy_kwargs: do not build a SlotScoringPolicy (TypeError"),
        (lambda s: s["action_space"].update(n=10**12), "action_space.n: expected an integer in [1, "),
        (lambda s: s["observation_space"]["spaces"][0][1].update(dtype="object"), "observation_space.action_mask"
                                                                                 ".dtype: expected one of"),
        (lambda s: s["observation_space"]["spaces"][0][1].update(shape=[74]), "observation_space.action_mask.low: "
                                                                             "expected a tensor of shape [74]"),
        (lambda s: s["observation_space"].update(type="Tuple"), "observation_space.type: expected Dict, Box"),
        (lambda s: s["state_dict"].pop("mlp_extractor.score.bias"), "state_dict: does not fit the policy"),
        (lambda s: s.update(state_dict={"w": 1}), "state_dict: expected a non-empty dict of named tensors"),
        (lambda s: s.update(num_timesteps=-1), "num_timesteps: expected a count, got -1"),
    ],
)  # fmt: skip
def test_damaged_policy_fields_are_named(tmp_path, change, expected):
    state = _policy_state()
    change(state)
    path = tmp_path / "x.policy.pt"
    torch.save(state, path)
    with pytest.raises(ValueError) as info:
        load_agent(path)
    assert str(info.value).startswith(f"{path}: {expected}"), str(info.value)
    assert "\n" not in str(info.value)


def _greedy(model, instances) -> list[list[int]]:
    with torch.no_grad():
        out = model.decode(collate([instance_tensors(i) for i in instances]), greedy=True)
    return [[int(g) for g in o[o >= 0]] for o in out.orders]


def test_the_shipped_pointer_checkpoint_is_weights_only(small_instances):
    state = torch.load(POINTER, map_location="cpu", weights_only=True)
    assert state["format"] == CHECKPOINT_FORMAT == "armtable-attention/2"
    model, _ = load_attention(POINTER)
    with torch.no_grad():
        out = model.decode(collate([instance_tensors(i) for i in small_instances]), greedy=True)
    for instance, order, cost in zip(small_instances, out.orders, out.cost, strict=True):
        order = order[order >= 0].numpy()
        assert sorted(order.tolist()) == list(range(instance.n_goals))
        tensors = instance_tensors(instance)
        assert tour_length(tensors.distance, np.r_[0, order + 1]) == pytest.approx(float(cost), rel=1e-5)


def test_old_format_pointer_checkpoints_are_refused_until_converted(pointer_run, small_instances, tmp_path, capsys):
    for name in ("best.pt", "final.pt", *(f"checkpoints/{p.name}" for p in (pointer_run / "checkpoints").glob("*.pt"))):
        state = torch.load(pointer_run / name, map_location="cpu", weights_only=True)  # what the trainer writes
        assert state["format"] == CHECKPOINT_FORMAT
    reference = _greedy(load_attention(pointer_run / "best.pt")[0], small_instances)
    old = tmp_path / "old.pt"
    state = torch.load(pointer_run / "best.pt", map_location="cpu", weights_only=True)
    torch.save({**state, "format": "armtable-attention/1"}, old)
    assert main(_evaluate(old, tmp_path)) == 2
    line = _one_line(capsys, old)
    assert "format: 'armtable-attention/1' is an old checkpoint format" in line
    assert f"`armtable convert-checkpoint {old}`" in line and "--trust-checkpoint" in line
    assert _greedy(load_attention(old, trust_checkpoint=True)[0], small_instances) == reference
    new = tmp_path / "new.pt"
    assert main(["convert-checkpoint", str(old), "--out", str(new)]) == 0
    assert capsys.readouterr().err == f"converted {old} -> {new}\n"
    assert torch.load(new, weights_only=True)["format"] == CHECKPOINT_FORMAT
    assert _greedy(load_attention(new)[0], small_instances) == reference
    out = tmp_path / "run"
    argv = ["train", "--algo", "reinforce", "--timesteps", "64", "--resume", str(old), "--out", str(out)]
    assert main(argv) == 2  # resuming reads the same way
    assert "old checkpoint format" in _one_line(capsys, old) and not out.exists()
    with pytest.raises(TypeError, match=r"state\.extra: Payload is not a tensor or plain data"):
        save_checkpoint(tmp_path / "never.pt", {**state, "extra": Payload(tmp_path / "marker")})
    assert not (tmp_path / "never.pt").exists() and not (tmp_path / "marker").exists()
