"""Suite YAML: the built-in suites load, bad input names file and field, run ids are stable."""

from __future__ import annotations

import pytest

from armtable.experiments.plan import make_run_id, plan_runs
from armtable.experiments.suite import InstanceRef, load_suite
from armtable.planners.fileio import InputError


def _load(tmp_path, text: str):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return load_suite(str(path))


def test_builtin_suites_load():
    paper = load_suite("paper")
    assert [i.name for i in paper.instances] == [f"obj{k}" for k in range(1, 7)]
    assert [m.label for m in paper.methods] == ["gm", "dm", "rs_gm1", "rs_dm1", "rs_gm2", "rs_dm2"]
    assert len(plan_runs(paper)) == 36
    assert plan_runs(paper)[0].settings == {"method": "gm", "time_limit": 60.0}
    assert all(m.options["time_limit"] == 60 for m in paper.methods)
    learning = load_suite("learning")
    sizes = [i.n_goals for i in learning.instances]
    assert len(sizes) >= 20 and min(sizes) == 25 and max(sizes) == 75  # issue 5: >= 20 held-out, N = 25..75
    assert any(m.agent for m in learning.methods) and any(m.method for m in learning.methods)
    # Held out: no instance seed is a training pool seed (agents/checkpoints/README.md).
    assert not {i.seed for i in learning.instances} & {7000, 7001, 7100, 7101}
    beyond = load_suite("beyond")
    assert {m.method for m in beyond.methods} == {"dm", "rs_dm1", "joint", "robotsp", "gtsp", "gtsp_lkh"}


def test_a_user_suite_with_every_kind_of_entry(tmp_path, obj1):
    from armtable.planners.problem.instance import save_instance

    save_instance(obj1, tmp_path / "mine.json")
    suite = _load(tmp_path, """\
time_limit: 30
seeds: [0, 1]
instances:
  - obj2
  - mine.json
  - random: {goals: [25, 50], seeds: [1, 2]}
methods:
  - dm
  - {method: rs_dm1, label: rs_dm1_quick, time_limit: 5, max_orders: 3, one_branch: true}
  - {agent: nearest_neighbour, placement: dm, label: nn}
""")  # fmt: skip
    assert [i.name for i in suite.instances] == [
        "obj2",
        "obj1",
        *[f"random_n{n}_s{s}" for n in (25, 50) for s in (1, 2)],
    ]
    assert suite.instances[1].kind == "file" and suite.instances[1].n_goals == 25
    dm, quick, agent = suite.methods
    assert dm.settings() == {"method": "dm", "time_limit": 30.0}
    assert quick.settings() == {"method": "rs_dm1", "time_limit": 5.0, "one_branch": True, "max_orders": 3}
    assert agent.label == "nn" and agent.settings() == {"agent": "nearest_neighbour", "placement": "dm"}
    assert len(plan_runs(suite)) == 6 * 3 * 2
    over = suite.with_overrides(time_limit=7, seeds=3)
    assert over.seeds == (0, 1, 2) and {m.options.get("time_limit") for m in over.methods[:2]} == {7.0}


@pytest.mark.parametrize(
    ("text", "field", "reason"),
    [
        ("instances: [obj1]\nmethods: [gm]\ntimelimit: 5\n", "timelimit", "unknown field"),
        ("instances: [obj1]\nmethods: [gm, fast]\n", "methods[1].method", "unknown method 'fast'"),
        ("instances: [obj1]\nmethods: [{method: gm, max_orders: 0}]\n", "methods[0].max_orders", "must be in [1, "),
        (
            "instances: [obj1]\nmethods: [{method: gm, one_branch: yes please}]\n",
            "methods[0].one_branch",
            "true or false",
        ),
        ("instances: [obj1]\nmethods: [{method: gm, seed: 3}]\n", "methods[0].seed", "unknown field"),
        ("instances: [obj1]\nmethods: [{method: gm, max_orders: 2.5}]\n", "methods[0].max_orders", "an integer"),
        ("instances: [obj1]\nmethods: [{method: gm, time_limit: 0}]\n", "methods[0].time_limit", "must be > 0"),
        ("instances: [obj1]\nmethods: [gm, gm]\n", "methods[1]", "duplicate label"),
        ("instances: [obj1]\nmethods: [{agent: nearest_neighbour, placement: fast}]\n", "methods[0].placement",
         "unknown method 'fast'"),
        ("instances: [obj1]\nmethods: [{agent: clustered_lkh, decode: beam}]\n", "methods[0].decode", "greedy or"),
        ("instances: [obj1]\nmethods: [{agent: clustered_lkh, samples: 0}]\n", "methods[0].samples", "must be in [1, "),
        ("instances: [obj1]\nmethods: [{agent: clustered_lkh, improve: 3opt}]\n", "methods[0].improve", "must be 2opt"),
        ("instances: [obj1]\nmethods: [{agent: clustered_lkh, temperature: 2}]\n", "methods[0].temperature",
         "unknown field"),
        ("instances: [obj1]\nmethods: [gm, {method: gm, label: g2}]\n", "methods[1]", "same method and settings"),
        ("instances: [obj9]\nmethods: [gm]\n", "instances[0]", "neither a paper object"),
        ("instances: [{random: {goals: [ten], seeds: [1]}}]\nmethods: [gm]\n", "instances[0].random.goals", "integers"),
        ("instances: [{random: {goals: 5}}]\nmethods: [gm]\n", "instances[0].random.seeds", "missing"),
        ("instances: [obj1, obj1]\nmethods: [gm]\n", "instances[1]", "duplicate instance name"),
        ("instances: []\nmethods: [gm]\n", "instances", "non-empty list"),
        ("instances: [obj1]\n", "methods", "missing"),
        ("instances: [obj1]\nmethods: [gm]\nseeds: [1, 1]\n", "seeds", "repeated"),
        ("instances: [obj1]\nmethods: [gm]\ntime_limit: -1\n", "time_limit", "must be > 0"),
        ("- obj1\n- gm\n", "(top level)", "expected a mapping"),
        ("instances: [obj1\nmethods: [gm]\n", "line 2 column", "invalid YAML"),
    ],
)
def test_bad_yaml_names_file_field_and_reason(tmp_path, text, field, reason):
    with pytest.raises(InputError) as info:
        _load(tmp_path, text)
    e = info.value
    assert e.source.endswith("s.yaml")
    assert e.field.startswith(field), str(e)
    assert reason in e.reason, str(e)
    assert "\n" not in str(e)


def test_a_bad_instance_file_is_reported_by_its_own_name(tmp_path):
    (tmp_path / "broken.json").write_text('{"format": "armtable-instance/1", "name": "x"}')
    with pytest.raises(InputError, match=r"broken\.json: cell: missing"):
        _load(tmp_path, "instances: [broken.json]\nmethods: [gm]\n")


def test_an_unknown_suite_name_is_an_input_error():
    with pytest.raises(InputError, match=r"not a built-in suite .*paper") as info:
        load_suite("no-such-suite")
    assert info.value.field == "SUITE"


def test_joint_and_peer_options_are_checked_by_their_own_fields(tmp_path):
    suite = _load(tmp_path, "instances: [obj1]\nmethods: [{method: joint, max_kicks: 5, window: 8}, robotsp]\n")
    assert suite.methods[0].settings() == {"method": "joint", "time_limit": 1200.0, "max_kicks": 5, "window": 8}
    assert suite.methods[1].settings() == {"method": "robotsp"}
    with pytest.raises(InputError, match=r"methods\[0\]\.max_orders: unknown field"):
        _load(tmp_path, "instances: [obj1]\nmethods: [{method: joint, max_orders: 3}]\n")  # a Table II field
    with pytest.raises(InputError, match=r"methods\[0\].*window must be >= 2"):
        _load(tmp_path, "instances: [obj1]\nmethods: [{method: joint, window: 1}]\n")
    with pytest.raises(InputError, match=r"methods\[0\]\.method: unknown method 'jiont'"):
        _load(tmp_path, "instances: [obj1]\nmethods: [jiont]\n")


def test_every_solver_option_but_method_and_seed_can_be_set(tmp_path):
    from armtable.planners.methods.registry import method_fields

    names = set(method_fields("gm"))
    assert {"time_limit", "one_branch", "max_orders"} <= names and not {"method", "seed"} & names
    suite = _load(tmp_path, "instances: [obj1]\nmethods: [{method: gm, one_branch: false, max_orders: 4}]\n")
    assert suite.methods[0].settings() == {"method": "gm", "time_limit": 1200.0, "max_orders": 4}  # defaults left out


def test_run_ids_are_stable_and_depend_on_instance_settings_and_seed():
    ref = InstanceRef("paper", "obj1", 25)
    settings = {"method": "gm", "time_limit": 60.0}
    run_id = make_run_id(ref, settings, 0)
    # Pinned: changing the scheme would orphan every finished run on disk.
    assert run_id == "obj1-gm-s0-220025412ce5"
    assert make_run_id(ref, dict(reversed(list(settings.items()))), 0) == run_id
    assert make_run_id(ref, settings, 1) != run_id
    assert make_run_id(ref, {**settings, "time_limit": 61.0}, 0) != run_id
    assert make_run_id(ref, {**settings, "one_branch": True}, 0) != run_id
    assert make_run_id(InstanceRef("paper", "obj2", 25), settings, 0) != run_id
    suite = load_suite("paper")
    assert [r.run_id for r in plan_runs(suite)] == [r.run_id for r in plan_runs(load_suite("paper"))]
    assert len({r.run_id for r in plan_runs(suite)}) == 36


def test_random_instances_may_have_uneven_faces_and_their_run_ids_say_so(tmp_path):
    base = "name: s\ninstances:\n  - random: {goals: [30], seeds: [3]%s}\nmethods: [gm]\n"
    even = _load(tmp_path, base % "").instances[0]
    uneven = _load(tmp_path, base % ', random_spin: true, face_weights: "top=1,-x=3"').instances[0]
    assert even.key() == {"random": {"goals": 30, "seed": 3, "random_spin": False}}  # as before face weights
    assert uneven.key()["random"]["face_weights"] == "top=1,-x=3" and uneven.name.endswith("_uneven_spin")
    faces = [g.face for g in uneven.build().goals]
    assert set(faces) == {"top", "-x"} and faces.count("-x") > faces.count("top")
    with pytest.raises(InputError, match=r"instances\[0\]\.random\.face_weights: unknown face 'up'"):
        _load(tmp_path, base % ', face_weights: "up=1"')


def test_a_checkpoint_retrained_in_place_gets_new_run_ids(tmp_path):
    """A suite folder resumed after the weights changed must rerun the agent's runs, not keep the old ones."""
    import shutil

    from armtable.agents.policies import REPOSITORY_ROOT

    shipped = REPOSITORY_ROOT / "agents" / "checkpoints"
    text = f"name: s\ninstances: [obj1]\nmethods:\n  - {{agent: {tmp_path / 'ckpt.pt'}, label: p}}\n"
    text += "  - {agent: nearest_neighbour}\n"
    shutil.copy(shipped / "pointer_attention.pt", tmp_path / "ckpt.pt")
    before = [r.run_id for r in plan_runs(_load(tmp_path, text))]
    shutil.copy(shipped / "pointer_matrix.pt", tmp_path / "ckpt.pt")  # other weights, same path and settings
    after = [r.run_id for r in plan_runs(_load(tmp_path, text))]
    assert before[0] != after[0] and before[1] == after[1]  # the baseline has no weights: its id stays


def test_a_suite_runs_methods_and_lkh_baselines_lkh_free(tmp_path):
    suite = _load(tmp_path, "instances: [obj1]\nmethods: [{method: rs_dm1, tsp: ortools}, {method: joint, tsp: lkh},"
                            " {agent: matrix_lkh, tsp: ortools}, {agent: clustered_lkh, label: c}]\n")  # fmt: skip
    settings = [m.settings() for m in suite.methods]
    assert settings[0] == {"method": "rs_dm1", "time_limit": 1200.0, "tsp": "ortools"}
    assert settings[1] == {"method": "joint", "time_limit": 1200.0}  # the default is left out: run ids unchanged
    assert settings[2] == {"agent": "matrix_lkh", "tsp": "ortools"} and settings[3] == {"agent": "clustered_lkh"}
    with pytest.raises(InputError, match=r"methods\[0\].*unknown TSP backend 'concorde'"):
        _load(tmp_path, "instances: [obj1]\nmethods: [{method: gm, tsp: concorde}]\n")
    with pytest.raises(InputError, match=r"methods\[0\]\.tsp: unknown TSP backend"):
        _load(tmp_path, "instances: [obj1]\nmethods: [{agent: matrix_lkh, tsp: concorde}]\n")
    with pytest.raises(InputError, match=r"methods\[0\]\.tsp: greedy_move: tsp is for the baselines that solve a TSP"):
        _load(tmp_path, "instances: [obj1]\nmethods: [{agent: greedy_move, tsp: ortools}]\n")
