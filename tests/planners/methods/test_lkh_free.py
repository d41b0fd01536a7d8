"""The LKH-free mode: every method with ``tsp="ortools"`` plans and verifies with elkai's import blocked.

``gtsp_lkh`` is LKH itself (GLKH's transformation): it has no LKH-free mode and refuses ``tsp="ortools"``.

One subprocess sets ``sys.modules["elkai"] = None`` (any ``import elkai`` then raises
ImportError) before importing armtable, solves a small random object with every method of the
registry and with the two LKH baselines, verifies each plan, and reports what it found as JSON.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import textwrap

import pytest

from armtable.planners.methods import REGISTRY, make_options
from armtable.planners.ordering import TSP_BACKENDS

pytest.importorskip("ortools")

#: Methods that are LKH itself and have no LKH-free mode (they refuse ``tsp="ortools"``).
LKH_ONLY = {"gtsp_lkh"}

_SCRIPT = textwrap.dedent(
    """
    import json, sys
    sys.modules["elkai"] = None  # blocks the import: the LKH-free mode must not need it
    import numpy as np
    from armtable.agents.baselines import ClusteredLKHOrder, MatrixLKHOrder
    from armtable.agents.evaluate import solve_with
    from armtable.planners.methods import REGISTRY, make_options, solve
    from armtable.planners.problem.generator import random_instance
    from armtable.planners.search import build_graph
    from armtable.planners.verify import verify_solution

    inst = random_instance(8, np.random.default_rng(11), name="eight")
    graph = build_graph(inst)  # one graph (and its collision verdicts) for every method
    short = {"joint": {"time_limit": 3.0, "max_kicks": 1, "start_max_orders": 2},
             "gtsp": {"time_limit": 0.5, "solution_limit": 100, "angle_step_deg": 60.0}}
    out = {}
    for method, spec in REGISTRY.items():
        if method == "gtsp_lkh":  # LKH itself: no LKH-free mode (LKH_ONLY)
            continue
        fields = short.get(method, {"max_orders": 2} if spec.takes_method else {})
        sol = solve(inst, method, make_options(method, tsp="ortools", **fields), graph=graph)
        verdict = verify_solution(inst, sol.to_dict())
        out[method] = {"valid": verdict.valid, "errors": verdict.errors, "tsp": sol.settings.get("tsp")}
    for planner in (ClusteredLKHOrder(tsp="ortools"), MatrixLKHOrder(tsp="ortools")):
        sol = solve_with(planner, inst, placement="gm")
        verdict = verify_solution(inst, sol.to_dict())
        out[planner.name] = {"valid": verdict.valid, "errors": verdict.errors, "tsp": sol.settings.get("tsp")}
    from armtable.envs.generator import ClusteredOrder  # TableAngle-v0's default order, LKH-free

    out["table_angle_order"] = {"valid": sorted(ClusteredOrder(tsp="ortools")(inst).tolist()) == list(range(8)),
                                "errors": [], "tsp": "ortools"}
    out["elkai_imported"] = sys.modules.get("elkai") is not None
    print(json.dumps(out))
    """
)


def test_every_method_takes_a_tsp_backend_defaulting_to_lkh_where_it_runs_lkh():
    for method, spec in REGISTRY.items():
        fields = {f.name: f for f in dataclasses.fields(spec.options)}
        assert "tsp" in fields, f"{method} has no tsp option"
        assert fields["tsp"].default in TSP_BACKENDS
        if method in LKH_ONLY:
            with pytest.raises(ValueError, match="no LKH-free mode"):
                make_options(method, tsp="ortools")
            continue
        assert make_options(method, tsp="ortools").tsp == "ortools"
        with pytest.raises(ValueError, match="unknown TSP backend 'concorde'"):
            make_options(method, tsp="concorde")
    assert make_options("rs_dm1").tsp == make_options("joint").tsp == make_options("robotsp").tsp == "lkh"
    with pytest.raises(ValueError, match="never runs LKH"):
        make_options("gtsp", tsp="lkh")


def test_every_method_runs_lkh_free_with_elkai_blocked():
    run = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    found = json.loads(run.stdout.strip().splitlines()[-1])
    assert found.pop("elkai_imported") is False
    assert set(found) == {*(set(REGISTRY) - LKH_ONLY), "clustered_lkh", "matrix_lkh", "table_angle_order"}
    for name, result in found.items():
        assert result["valid"], (name, result["errors"])
        assert result["tsp"] == "ortools", name


def test_the_lkh_backend_fails_loudly_with_elkai_blocked():
    script = textwrap.dedent(
        """
        import sys
        sys.modules["elkai"] = None
        import numpy as np
        from armtable.planners.ordering import solve_tsp
        solve_tsp(np.random.default_rng(0).random((6, 6)), backend="lkh")
        """
    )
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert run.returncode != 0 and "import of elkai halted" in run.stderr.strip().splitlines()[-1]


@pytest.mark.slow  # torch and a (tiny) REINFORCE run: about 30 s
def test_the_pointer_model_trains_lkh_free_with_elkai_blocked(tmp_path):
    pytest.importorskip("torch")
    script = textwrap.dedent(
        f"""
        import json, sys
        sys.modules["elkai"] = None
        from armtable.agents.reinforce import ReinforceConfig, train_reinforce
        cfg = ReinforceConfig(timesteps=40, n_goals=(6, 8), pool_size=4, val_size=2, batch_size=2, samples=2,
                              imitation_batches=1, epoch_batches=1, tsp="ortools")
        train_reinforce(cfg, {str(tmp_path / "run")!r}, progress=False)
        print(json.dumps({{"elkai_imported": sys.modules.get("elkai") is not None}}))
        """
    )
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert json.loads(run.stdout.strip().splitlines()[-1]) == {"elkai_imported": False}
    assert json.loads((tmp_path / "run" / "config.json").read_text())["tsp"] == "ortools"
