"""``armtable train`` killed with SIGKILL: every checkpoint left loads, and ``--resume`` of the latest finishes the run.

A save cut short (the process dies inside ``torch.save``) leaves no file that looks like a
checkpoint: simulated in process, deterministically. Then, for real, each algorithm trains a
tiny run (``--config`` of small pools, a small model, frequent checkpoints) in a subprocess
with a budget it cannot finish, is killed (SIGKILL: no handler runs) at a seeded random moment
after its first checkpoint, and is resumed from its latest checkpoint to a target a little
further on (about 30 s an algorithm on two cores, most of it process start-up and the pools).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from armtable.agents.attention import AttentionConfig
from armtable.agents.policy_file import POLICY_SUFFIX, load_policy_file
from armtable.agents.ppo import PPOConfig, load_model, train_ppo
from armtable.agents.reinforce import CHECKPOINT_FORMAT, ReinforceConfig, _read_state, load_attention, train_reinforce

#: Tiny settings: checkpoints every 64 env steps (ppo) or every epoch of 3 batches (reinforce).
SETTINGS = {
    "ppo": {"max_goals": 8, "pool_size": 2, "eval_pool_size": 1, "n_steps": 64, "batch_size": 32, "n_epochs": 1,
            "eval_freq": 64, "checkpoint_freq": 64, "n_envs": 1, "imitation_episodes": 4, "imitation_epochs": 1,
            "dagger_rounds": 1},
    "reinforce": {"pool_size": 6, "val_size": 4, "batch_size": 4, "samples": 4, "epoch_batches": 3,
                  "imitation_batches": 3, "keep_checkpoints": 1000,
                  "model": {"embed_dim": 32, "n_heads": 4, "n_layers": 2, "ff_dim": 64}},
}  # fmt: skip
SUFFIX = {"ppo": ".zip", "reinforce": ".pt"}
#: Steps the resumed run adds beyond its checkpoint: two checkpoints' worth.
MORE = {"ppo": 128, "reinforce": 600}
HANG_GUARD_S = 300  # not a measurement: only stops a test that would otherwise wait for ever


def _train(algo: str, config: Path, out: Path, timesteps: int, resume: Path | None = None) -> list[str]:
    argv = [sys.executable, "-m", "armtable", "train", "--algo", algo, "--n-goals", "5", "8", "--timesteps",
            str(timesteps), "--config", str(config), "--quiet", "--out", str(out)]  # fmt: skip
    return argv + (["--resume", str(resume)] if resume is not None else [])


def _steps(algo: str, path: Path) -> int:
    """The step count a checkpoint holds (loading it: a half-written file fails here)."""
    if algo == "ppo":
        return int(load_model(path).num_timesteps)
    state = _read_state(path)
    assert state["format"] == CHECKPOINT_FORMAT and "optimizer" in state, path
    load_attention(path)
    return int(state["steps"])


def _checkpoints(algo: str, folder: Path) -> dict[Path, int]:
    """Every file of ``folder`` that looks like a checkpoint, loaded, with its steps; anything else is a temp file.

    A zip's policy file (``X.policy.pt``, written after the zip) must be of that zip, with its steps.
    """
    found = {}
    for path in sorted(folder.iterdir()):
        if algo == "ppo" and path.name.endswith(POLICY_SUFFIX) and not path.name.startswith("."):
            zip_path = path.with_name(path.name.removesuffix(POLICY_SUFFIX) + ".zip")
            assert load_policy_file(path, zip_path=zip_path).num_timesteps == _steps(algo, zip_path), path.name
        elif path.suffix == SUFFIX[algo]:
            assert not path.name.startswith("."), f"a temp file that looks like a checkpoint: {path.name}"
            found[path] = _steps(algo, path)
        else:  # write_atomic's temp file of a save that the kill cut short
            assert path.name.startswith(".") and path.name.endswith(".tmp"), path.name
    return found


class _Killed(BaseException):
    """Stands for the process dying: nothing catches it, nothing after it runs."""


@pytest.mark.parametrize("algo", ["reinforce", "ppo"])
def test_a_save_cut_short_leaves_no_checkpoint(algo, tmp_path, monkeypatch):
    real_save = torch.save
    calls = []

    def dies_on_the_second_tensor_file(obj, f, *args, **kwargs):
        calls.append(1)
        if len(calls) == 2:  # SB3 writes pytorch_variables.pth, then policy.pth: the zip is half written
            real_save(obj, f, *args, **kwargs)
            raise _Killed
        real_save(obj, f, *args, **kwargs)

    monkeypatch.setattr(torch, "save", dies_on_the_second_tensor_file)
    settings = dict(SETTINGS[algo], timesteps=10**6, n_goals=(5, 8))
    with pytest.raises(_Killed):
        if algo == "ppo":
            train_ppo(PPOConfig(**settings), tmp_path / "run", progress=False)
        else:
            settings["model"] = AttentionConfig(**settings["model"])
            train_reinforce(ReinforceConfig(**settings), tmp_path / "run", progress=False)
    assert len(calls) == 2
    left = [p.relative_to(tmp_path) for p in (tmp_path / "run").rglob(f"*{SUFFIX[algo]}")]
    assert len(left) == (1 if algo == "reinforce" else 0), left  # reinforce: the one saved whole before
    assert all(not p.name.startswith(".") for p in left)
    for path in left:
        load_attention(tmp_path / path)


@pytest.mark.slow  # two training processes
@pytest.mark.parametrize("algo", ["reinforce", "ppo"])
def test_a_killed_training_resumes_from_its_latest_checkpoint(algo, tmp_path):
    rng = np.random.default_rng({"reinforce": 31, "ppo": 32}[algo])
    config = tmp_path / "settings.json"
    config.write_text(json.dumps(SETTINGS[algo]))
    run = tmp_path / "run"
    log = (tmp_path / "killed.log").open("w")
    proc = subprocess.Popen(_train(algo, config, run, 10**8), stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + HANG_GUARD_S
        while not list((run / "checkpoints").glob(f"[!.]*{SUFFIX[algo]}")):
            assert proc.poll() is None, (tmp_path / "killed.log").read_text()
            assert time.monotonic() < deadline, "no checkpoint appeared"
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 1.5))  # a moment between (or during) the next saves
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        log.close()
    assert proc.returncode == -signal.SIGKILL

    before = _checkpoints(algo, run / "checkpoints")
    assert before
    best = run / ("best_model.zip" if algo == "ppo" else "best.pt")  # what evaluation loads: never half written
    if best.exists():
        load_model(best) if algo == "ppo" else load_attention(best)
    latest = max(before, key=before.get)
    start = before[latest]
    stamps = {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in before}

    target = start + MORE[algo]
    done = subprocess.run(_train(algo, config, run, target, resume=latest), capture_output=True, text=True,
                          timeout=HANG_GUARD_S)  # fmt: skip
    assert done.returncode == 0, done.stderr
    summary = json.loads((run / "summary.json").read_text())
    assert not summary["interrupted"]
    assert target <= summary["timesteps"] < target + 200  # at most one batch past the target
    final = run / ("final" + SUFFIX[algo])
    assert _steps(algo, final) == summary["timesteps"]
    after = _checkpoints(algo, run / "checkpoints")
    # It went on from the checkpoint's count: it rewrote none of the earlier checkpoints (a restart
    # from 0 would write the same names again), and every new one is further on than the latest.
    assert {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in before} == stamps
    new = {p: s for p, s in after.items() if p not in before}
    assert new and min(new.values()) > start
    if algo == "reinforce":
        assert summary["imitation_batches"] == SETTINGS[algo]["imitation_batches"]  # not imitated again
