"""Command lines with hostile arguments: the documented exit code, a one-line error, no traceback.

Arguments are drawn from a grammar of the planning subcommands with every number replaced at
random by an out-of-range or malformed one, every file by a missing one, a folder, or a path
under a regular file (permissions do not stop root, so an unwritable output is made this way).
Every ``solve`` stays cheap (one order, a 3-goal instance) whatever the time limit.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
from cli_run import run_cli
from hypothesis import event, given
from hypothesis import strategies as st

pytestmark = pytest.mark.fuzz

_BAD_NUMBERS = ["-1", "0", "nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "9" * 400, "abc", "", "1.5", "0x10"]


def _number(good: list[str]) -> st.SearchStrategy[str]:
    return st.one_of(st.sampled_from(good), st.sampled_from(_BAD_NUMBERS))


@st.composite
def _argv(draw: st.DrawFn, files: dict[str, str]) -> list[str]:
    """One command line; ``files`` names the prepared paths (instance, solution, out, bad paths)."""
    inst = draw(st.sampled_from([files["instance"]] * 4 + [files["missing"], files["folder"], files["garbage"],
                                                           "obj1"]))  # fmt: skip
    out = draw(st.sampled_from([files["out"]] * 3 + [files["under_file"], files["folder"], files["out_in_new"]]))
    command = draw(st.sampled_from(["generate", "urdf", "info", "solve", "bound", "verify", "animate"]))
    if command == "generate":
        argv = ["generate", "random", "--goals", draw(_number(["3", "5"])), "--seed", draw(_number(["0", "7"])),
                "--count", draw(_number(["1", "2"])), "--out", out]  # fmt: skip
    elif command == "urdf":
        argv = ["urdf", inst, "--out", out]
    elif command == "info":
        argv = ["info", inst, "--step-deg", draw(_number(["5", "30"]))]
    elif command == "solve":
        method = draw(st.sampled_from(["gm", "dm", "rs_dm1", "joint", "robotsp", "nonexistent"]))
        argv = ["solve", inst, "--method", method, "--time-limit", draw(_number(["5", "60"])),
                "--seed", draw(_number(["0", "3"])), "--quiet", "--out", out]  # fmt: skip
        argv += ["--max-kicks", "1"] if method == "joint" else ["--max-orders", draw(_number(["1"]))]
        if draw(st.integers(0, 3)) == 0 or (method == "joint" and draw(st.booleans())):  # a warm start
            argv += ["--start-order", draw(st.sampled_from([files["solution"]] * 3 + [files["missing"],
                                                           files["folder"], files["garbage"]]))]  # fmt: skip
            if method == "joint" and draw(st.booleans()):
                argv += ["--start-method", "none", "--no-matrix-start"]
        if method in ("gm", "dm", "rs_dm1") and draw(st.booleans()):
            argv += ["--margin", draw(_number(["0.005", "0"]))]
        if draw(st.booleans()):
            argv += ["--no-bound"]
    elif command == "bound":
        argv = ["bound", inst, "--out", out, "--max-moves", draw(_number(["20000"]))]  # a small budget: obj1 too
        argv += ["--kind", draw(st.sampled_from(["free", "cheapest", "exact"]))] if draw(st.booleans()) else []
    elif command == "verify":
        sol = draw(st.sampled_from([files["solution"]] * 3 + [files["missing"], files["folder"], files["garbage"]]))
        argv = ["verify", inst, sol, "--collision", draw(st.sampled_from(["certified", "sampled", "exact"]))]
        if draw(st.booleans()):
            argv += ["--margin", draw(_number(["0.005", "0"]))]
    else:
        sol = draw(st.sampled_from([files["solution"]] * 3 + [files["missing"], files["garbage"]]))
        argv = ["animate", inst, sol, "--out", out, "--fps", draw(_number(["5"])), "--step", draw(_number(["0.5"]))]
    return argv


@pytest.fixture(scope="module")
def files(small_instance, small_solution):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "instance.json").write_text(json.dumps(small_instance.to_dict()))
        (root / "solution.json").write_text(json.dumps(small_solution))
        (root / "garbage.json").write_bytes(b"\x00\xffnot json")
        (root / "regular_file").write_text("a file, not a folder")
        (root / "folder").mkdir()
        yield {
            "instance": str(root / "instance.json"),
            "solution": str(root / "solution.json"),
            "garbage": str(root / "garbage.json"),
            "missing": str(root / "missing.json"),
            "folder": str(root / "folder"),
            "under_file": str(root / "regular_file" / "out.json"),
            "out": str(root / "outputs" / "out.json"),
            "out_in_new": str(root / "new" / "deeper" / "out.json"),
            "root": str(root),
        }


@given(data=st.data())
def test_any_command_line_exits_cleanly(files, data):
    argv = data.draw(_argv(files))
    out = next((argv[i + 1] for i, a in enumerate(argv) if a == "--out"), None)
    existed = out is not None and Path(out).exists()
    result = run_cli(argv)
    event(f"{argv[0]} exit {result.code}")
    result.check([0, 1, 2, 3])
    if argv[0] == "verify":
        assert result.code != 3
    if result.code != 0 and out is not None and not existed and argv[0] != "generate":
        assert not Path(out).exists(), f"{argv}: failed ({result.code}) but wrote {out}"
    if result.code == 0 and out is not None and argv[0] not in ("generate",):
        assert Path(out).is_file(), f"{argv}: exit 0 but no {out}"
    leftovers = [p for p in Path(files["root"]).rglob("*.tmp")]
    assert not leftovers, leftovers
