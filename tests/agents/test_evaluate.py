"""One evaluation for agents and baselines: verified solution files, a CSV, the commands."""

from __future__ import annotations

import csv
import json

import pytest

from armtable.agents.baselines import ClusteredLKHOrder, MatrixLKHOrder, NearestNeighbourOrder
from armtable.agents.evaluate import evaluate, solve_with
from armtable.agents.policies import load_agent
from armtable.cli import main
from armtable.planners.problem.instance import save_instance
from armtable.planners.verify import path_working_time, verify_solution


@pytest.fixture(scope="module")
def results(pointer_run, small_instances, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "results.csv"
    planners = [NearestNeighbourOrder(), ClusteredLKHOrder(), MatrixLKHOrder(), load_agent(pointer_run)]
    rows = evaluate(planners, small_instances, out, placements=("gm", "dm"), decodes=("greedy", "sample"),
                    samples=4, seed=3, progress=lambda msg: None)  # fmt: skip
    return out, rows


@pytest.mark.slow
def test_every_result_is_a_verified_solution_file_beside_the_csv(results, small_instances):
    out, rows = results
    # 3 baselines x 2 placements + the pointer x 2 decodes x 2 placements, on each instance
    assert len(rows) == (3 * 2 + 2 * 2) * len(small_instances)
    by_name = {i.name: i for i in small_instances}
    listed = list(csv.DictReader(out.open()))
    assert [r["planner"] for r in listed] == [r.planner for r in rows]
    for row in rows:
        assert row.verified and row.feasible, row
        data = json.loads((out.parent / row.solution).read_text())
        instance = by_name[row.instance]
        assert verify_solution(instance, data, check_collisions=False).valid
        assert data["working_time_s"] == pytest.approx(row.working_time_s)
        assert path_working_time(instance, data["path"]) == pytest.approx(row.working_time_s)
        assert row.calc_time_s == pytest.approx(row.plan_time_s + row.placement_time_s)


def test_dm_placement_is_never_worse_than_gm_on_the_same_order(results):
    _, rows = results
    t = {(r.planner, r.decode, r.instance, r.placement): r.working_time_s for r in rows}
    pairs = [(k[:3], v) for k, v in t.items() if k[3] == "gm"]
    for key, gm in pairs:
        assert t[(*key, "dm")] <= gm + 1e-9, key


def test_sampled_decoding_is_reproducible_with_a_seed(pointer_run, small_instances):
    agent = load_agent(pointer_run)
    a = solve_with(agent, small_instances[1], decode="sample", samples=6, seed=11)
    b = solve_with(agent, small_instances[1], decode="sample", samples=6, seed=11)
    assert a.order == b.order and a.working_time == b.working_time
    # More samples of the same stream can only find a tour at most as long on the matrix.
    more = agent.plan(small_instances[1], decode="sample", samples=12, seed=11)
    assert more.stats["matrix_tour_s"] <= a.stats["matrix_tour_s"] + 1e-6


def test_order_agents_refuse_the_agent_placement(pointer_run, small_instances):
    with pytest.raises(ValueError, match="placement must be one of"):
        solve_with(load_agent(pointer_run), small_instances[0], placement="agent")


def test_evaluate_command_writes_the_csv_and_solutions(pointer_run, small_instances, tmp_path, capsys):
    folder = tmp_path / "instances"
    for inst in small_instances:
        save_instance(inst, folder / f"{inst.name}.json")
    out = tmp_path / "res" / "results.csv"
    code = main(["evaluate", str(pointer_run), "nearest_neighbour", "--instances", str(folder), "--placement", "gm",
                 "--no-collision", "--out", str(out)])  # fmt: skip
    assert code == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 * len(small_instances) and all(r["verified"] == "True" for r in rows)
    assert len(list((out.parent / "solutions").glob("*.json"))) == len(rows)


@pytest.mark.parametrize(
    "argv, pattern",
    [
        (["evaluate", "no/such/run", "--instances", "obj1", "--out", "x.csv"], r"no/such/run: agent: no such"),
        (["evaluate", "nearest_neighbour", "--instances", "obj1", "--placement", "fast", "--out", "x.csv"],
         r"--placement: unknown method 'fast'"),
        (["train", "--env", "table_angle", "--algo", "reinforce", "--timesteps", "10", "--out", "r"], r"--algo: "),
        (["train", "--timesteps", "0", "--out", "r"], r"<command line>: --timesteps: must be in \[1, "),
        (["train", "--timesteps", "5", "--resume", "none.zip", "--out", "r"], r"none.zip: --resume: no such"),
    ],
)
def test_bad_command_lines_are_one_line_errors(argv, pattern, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("armtable: error: ")
    import re

    assert re.search(pattern, err), err
    assert not list(tmp_path.iterdir())  # nothing written


def test_a_planner_that_finds_no_cycle_is_a_row_with_its_reason(small_instances, tmp_path):
    from armtable.agents.policies import Plan, Planner

    class Stuck(Planner):
        name = "stuck"

        def plan(self, instance, *, decode="greedy", samples=16, seed=0) -> Plan:
            raise RuntimeError(f"stuck: no complete cycle on {instance.name!r}")

    rows = evaluate([Stuck(), NearestNeighbourOrder()], small_instances[:1], tmp_path / "r.csv", bound=False,
                    progress=lambda msg: None)  # fmt: skip
    stuck, nn = rows
    assert not stuck.verified and not stuck.feasible and stuck.error.startswith("stuck: no complete cycle")
    assert nn.verified
    listed = list(csv.DictReader((tmp_path / "r.csv").open()))
    assert listed[0]["error"] == stuck.error and listed[1]["verified"] == "True"


def test_two_opt_improvement_never_lengthens_the_matrix_tour_and_is_recorded(small_instances, tmp_path):
    instance = small_instances[1]
    plain = solve_with(NearestNeighbourOrder(), instance, placement="gm")
    better = solve_with(NearestNeighbourOrder(), instance, placement="gm", improve="2opt")
    stats = better.stats
    assert stats["matrix_tour_after_s"] <= stats["matrix_tour_before_s"] + 1e-9
    assert sorted(better.order) == sorted(plain.order) and better.settings["improve"] == "2opt"
    assert better.method == "nearest_neighbour/greedy+2opt/gm"
    rows = evaluate([NearestNeighbourOrder()], [instance], tmp_path / "r.csv", improve="2opt", bound=False,
                    progress=lambda msg: None)  # fmt: skip
    assert rows[0].improve == "2opt" and rows[0].working_time_s == pytest.approx(better.working_time)
    with pytest.raises(ValueError, match="improve must be one of"):
        solve_with(NearestNeighbourOrder(), instance, improve="3opt")


def test_the_csv_has_each_instance_s_distribution_or_empty(small_instances, tmp_path):
    import numpy as np

    from armtable.planners.problem.generator import random_instance

    broad = random_instance(5, np.random.default_rng(8100), name="broad", face_weights={"top": 4, "+x": 1},
                            standoff=(0.005, 0.02))  # fmt: skip
    rows = evaluate([NearestNeighbourOrder()], [small_instances[0], broad], tmp_path / "r.csv", bound=False,
                    progress=lambda msg: None)  # fmt: skip
    assert [r.distribution for r in rows] == ["", "faces=top:4,+x:1;spin=fixed;standoff=0.005-0.02"]
    with (tmp_path / "r.csv").open() as f:
        header = next(csv.reader(f))
    assert header[-1] == "distribution" and header[:2] == ["planner", "decode"]
    listed = list(csv.DictReader((tmp_path / "r.csv").open()))
    assert [r["distribution"] for r in listed] == ["", "faces=top:4,+x:1;spin=fixed;standoff=0.005-0.02"]
    assert all(r["verified"] == "True" for r in listed)


def test_a_table_angle_agent_without_a_first_move_is_no_cycle_not_a_crash(tmp_path):
    # Regression: TableAngle-v0's reset raised ValueError on this free-spin object (the first goal's
    # 8 home-nearest branches per angle all collide on the way from home), and evaluate() crashed.
    import numpy as np

    from armtable.planners.problem.generator import random_instance

    instance = random_instance(2, np.random.default_rng(0), faces=("+y",), random_spin=True, free_spin=True,
                               name="no_first_move")  # fmt: skip
    agent = load_agent("agents/checkpoints/ppo_table_angle.zip")
    with pytest.raises(RuntimeError, match="no complete cycle on 'no_first_move'"):
        solve_with(agent, instance)
    (row,) = evaluate([agent], [instance], tmp_path / "r.csv", bound=False, progress=lambda msg: None)
    assert not row.feasible and row.error.startswith("ppo_angle: no complete cycle")


def test_the_pointer_picks_its_sample_by_the_placed_time_never_worse_than_by_the_matrix(small_instances):
    """The same samples (same seed): the one kept by GM's T is at most the T of the one the matrix picks."""
    from armtable.agents.policies import PointerAgent, placed_working_times

    path = "agents/checkpoints/pointer_attention.pt"
    by_gm, by_matrix = PointerAgent(path, select="gm"), PointerAgent(path, select="matrix")
    for instance in small_instances[:2]:
        kept = by_gm.plan(instance, decode="sample", samples=6, seed=3)
        other = by_matrix.plan(instance, decode="sample", samples=6, seed=3)
        assert kept.stats["gm_working_time_s"] == pytest.approx(placed_working_times(instance, [kept.order])[0])
        assert kept.stats["gm_working_time_s"] <= placed_working_times(instance, [other.order])[0] + 1e-9


def test_select_is_for_the_pointer_only_and_the_cli_knows_every_method():
    from armtable.agents.policies import SELECTIONS, resolve_planner
    from armtable.cli import build_parser
    from armtable.planners.methods.paper import METHODS

    evaluate = build_parser()._subparsers._group_actions[0].choices["evaluate"]
    (select,) = [a for a in evaluate._actions if a.dest == "select"]
    assert tuple(select.choices) == SELECTIONS == ("matrix", *METHODS)
    with pytest.raises(ValueError, match="select is for the pointer model"):
        resolve_planner("greedy_move", select="gm")
    with pytest.raises(ValueError, match="select is for the pointer model"):
        resolve_planner("agents/checkpoints/ppo_goal_ordering.zip", select="gm")
    with pytest.raises(ValueError, match="select must be one of"):
        resolve_planner("agents/checkpoints/pointer_attention.pt", select="best")
