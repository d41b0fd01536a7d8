"""Damaged or foreign checkpoints given to ``train --resume`` and ``evaluate``: one line, exit 2, nothing written.

In process through :func:`armtable.cli.main` (fast: every file is refused before any training or
planning). Each damage kind is made from a real checkpoint of each kind: the shipped pointer
``.pt`` (a ``torch.save`` zip), the shipped MaskablePPO ``.zip`` (SB3's zip; evaluation reads it
only with ``--trust-checkpoint``: it unpickles) and its weights-only ``.policy.pt`` (what
evaluation reads). Bad ``train --config`` settings, and a checkpoint resumed with other settings
than its own, too.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from armtable.agents.policies import REPOSITORY_ROOT
from armtable.cli import main

REAL = {".pt": REPOSITORY_ROOT / "agents" / "checkpoints" / "pointer_attention.pt",
        ".zip": REPOSITORY_ROOT / "agents" / "checkpoints" / "ppo_goal_ordering.zip",
        ".policy.pt": REPOSITORY_ROOT / "agents" / "checkpoints" / "ppo_goal_ordering.policy.pt"}  # fmt: skip
OTHER = {".pt": ".zip", ".zip": ".pt", ".policy.pt": ".pt"}
ALGO = {".pt": "reinforce", ".zip": "ppo"}
DAMAGE = ["truncated", "random_bytes", "json", "empty", "directory", "missing_entry", "other_kind"]


def _without_entry(real: Path, path: Path) -> None:
    """``real`` with one entry left out (SB3's ``data``; the pointer's model weights; the policy's state_dict)."""
    if real.suffix == ".zip":
        with zipfile.ZipFile(real) as src, zipfile.ZipFile(path, "w") as dst:
            for item in src.infolist():
                if item.filename != "data":
                    dst.writestr(item, src.read(item))
    else:
        state = torch.load(real, map_location="cpu", weights_only=True)
        del state["state_dict" if real.name.endswith(".policy.pt") else "model"]
        torch.save(state, path)


def damaged(kind: str, suffix: str, folder: Path) -> Path:
    """A file (or folder) named ``*<suffix>`` damaged as ``kind`` says."""
    path = folder / f"{kind}{suffix}"
    real = REAL[suffix]
    if kind == "truncated":
        data = real.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif kind == "random_bytes":
        path.write_bytes(np.random.default_rng(20).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    elif kind == "json":
        path.write_text(json.dumps({"format": "armtable-attention/2", "model": {}}))
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "directory":
        path.mkdir()
        (path / "notes.txt").write_text("not a run directory")
    elif kind == "missing_entry":
        _without_entry(real, path)
    elif kind == "other_kind":
        path.write_bytes(REAL[OTHER[suffix]].read_bytes())
    else:
        raise AssertionError(kind)
    return path


def _one_line_error(capsys: pytest.CaptureFixture[str], path: Path) -> str:
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"armtable: error: {path}: "), lines[0]
    assert "Traceback" not in captured.err + captured.out
    field, _, reason = lines[0].removeprefix(f"armtable: error: {path}: ").partition(": ")
    assert field and reason, lines[0]
    return lines[0]


@pytest.mark.parametrize("suffix", [".pt", ".zip"])
@pytest.mark.parametrize("kind", DAMAGE)
def test_train_resume_from_a_bad_checkpoint_is_one_line_and_writes_nothing(kind, suffix, tmp_path, capsys):
    bad = damaged(kind, suffix, tmp_path)
    out = tmp_path / "run"
    argv = ["train", "--env", "goal_ordering", "--algo", ALGO[suffix], "--timesteps", "64", "--n-goals", "5", "8",
            "--resume", str(bad), "--quiet", "--out", str(out)]  # fmt: skip
    assert main(argv) == 2
    _one_line_error(capsys, bad)
    assert not out.exists()


@pytest.mark.parametrize("trust", [False, True], ids=["", "trusted"])
@pytest.mark.parametrize("suffix", [".pt", ".zip", ".policy.pt"])
@pytest.mark.parametrize("kind", DAMAGE)
def test_evaluating_a_bad_checkpoint_is_one_line_and_writes_nothing(kind, suffix, trust, tmp_path, capsys):
    bad = damaged(kind, suffix, tmp_path)
    csv = tmp_path / "eval" / "o.csv"
    argv = ["evaluate", str(bad), "--instances", "obj1", "--no-collision", "--no-bound", "--out", str(csv)]
    assert main(argv + (["--trust-checkpoint"] if trust else [])) == 2
    _one_line_error(capsys, bad)
    assert not (tmp_path / "eval").exists()


def test_a_policy_only_checkpoint_cannot_be_resumed(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--algo", "reinforce", "--timesteps", "64", "--resume", str(REAL[".pt"]), "--out", str(out)]
    assert main(argv) == 2
    assert "policy-only" in _one_line_error(capsys, REAL[".pt"])
    assert not out.exists()


@pytest.mark.parametrize(
    "algo, settings, expected",
    [
        ("reinforce", [1], "settings: expected a JSON object"),
        ("reinforce", {"algo": "ppo"}, "algo: is 'ppo', but the command line says --algo reinforce"),
        ("reinforce", {"pool_sise": 3}, "pool_sise: unknown setting; known: timesteps, seed"),
        ("reinforce", {"model": {"embed": 3}}, "model.embed: unknown setting; known: embed_dim"),
        ("reinforce", {"pool_size": "x"}, "pool_size: expected int, got 'x'"),
        ("reinforce", {"lr": -1}, "lr: must be > 0, got -1.0"),
        ("ppo", {"checkpoint_freq": 0}, "checkpoint_freq: must be >= 1, got 0"),
        ("ppo", {"n_goals": [3]}, "n_goals: expected a list of 2 integers, got [3]"),
    ],
)
def test_bad_train_settings_are_one_line_errors(algo, settings, expected, tmp_path, capsys):
    config = tmp_path / "settings.json"
    config.write_text(json.dumps(settings))
    out = tmp_path / "run"
    assert main(["train", "--algo", algo, "--timesteps", "64", "--config", str(config), "--out", str(out)]) == 2
    assert _one_line_error(capsys, config).startswith(f"armtable: error: {config}: {expected}")
    assert not out.exists()


def test_resuming_with_other_model_settings_than_the_checkpoints_is_one_line(pointer_run, tmp_path, capsys):
    checkpoint = max((pointer_run / "checkpoints").glob("*.pt"), key=lambda p: p.stat().st_mtime)
    out = tmp_path / "run"
    argv = ["train", "--algo", "reinforce", "--timesteps", "64", "--resume", str(checkpoint), "--out", str(out)]
    assert main(argv) == 2  # the default model is larger than the tiny one of pointer_run
    line = _one_line_error(capsys, checkpoint)
    assert line.startswith(f"armtable: error: {checkpoint}: model: does not fit the model of these settings")
    assert "--config" in line
    assert not out.exists()


@pytest.mark.parametrize("suffix", [".pt", ".zip"])
@pytest.mark.parametrize("error", [OverflowError("BINBYTES exceeds system's maximum size"),
                                   UnicodeDecodeError("utf-8", b"\x80ata", 0, 1, "invalid start byte"),
                                   MemoryError()])  # fmt: skip
def test_any_failure_while_reading_a_checkpoint_names_the_file(tmp_path, monkeypatch, suffix, error):
    """The long fuzz profile found these: unpickling or listing a damaged file can raise anything."""
    from armtable.agents.policies import load_agent

    path = tmp_path / f"damaged{suffix}"
    path.write_bytes(REAL[suffix].read_bytes())

    def fail(*args, **kwargs):
        raise error

    if suffix == ".pt":
        monkeypatch.setattr(torch, "load", fail)
    else:
        monkeypatch.setattr(zipfile.ZipFile, "namelist", fail)
    with pytest.raises(ValueError, match=rf"^{path}: "):
        load_agent(path, trust_checkpoint=True)  # a zip without policy file: unpickled


@pytest.mark.parametrize("suffix", [".pt", ".zip"])
def test_a_zip_entry_claiming_more_bytes_than_the_file_is_refused_before_reading(tmp_path, monkeypatch, suffix):
    """The long fuzz profile drove a loader to 23 GB (OOM-killed) through such a damaged size."""
    from armtable.agents.policies import load_agent

    plain = tmp_path / f"plain{suffix}"  # the same members, rewritten without zip64 extras
    with zipfile.ZipFile(REAL[suffix]) as src, zipfile.ZipFile(plain, "w") as dst:
        for item in src.infolist():
            dst.writestr(item.filename, src.read(item))
    data = bytearray(plain.read_bytes())
    at = data.rfind(b"PK\x01\x02")  # the last central-directory entry; its compressed size is at +20
    data[at + 20 : at + 24] = (0x7FFFFFFF).to_bytes(4, "little")
    path = tmp_path / f"huge{suffix}"
    path.write_bytes(bytes(data))
    read = []
    monkeypatch.setattr(zipfile.ZipFile, "open", lambda *a, **k: read.append(1))
    monkeypatch.setattr(torch, "load", lambda *a, **k: read.append(1))
    with pytest.raises(ValueError, match=rf"^{path}: .*claims more bytes than the file holds"):
        load_agent(path, trust_checkpoint=True)  # a zip without policy file: unpickled
    assert not read
