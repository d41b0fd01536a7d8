"""Every solution that armtable emits passes ``armtable verify``: methods, envs and agents on mixed objects.

Sizing (CI runs slow tests on 2 cores; this module takes about 2 minutes there, budget 4): the
50 mixed random objects of :func:`emitted.mixed_objects` with N = 5..15 (faces, spin and free
spin mixed; free-spin objects dominate the time, DM on a 20-goal one takes half a minute), and
the 20 emitters of :data:`emitted.EMITTERS` rotated over them: emitter ``j`` plans objects
``(j + 20 k) mod 50`` for ``k = 0, 1, 2``, so every emitter sees 3 objects and every object is
planned at least once (60 runs). The methods are capped (:data:`emitted.METHOD_CAPS`: two
orders, one kick, a 60-degree GTSP stopped after 30 solutions); agents rotate their placement
(GM, DM, RS_DM1) and decoding (greedy, sampled) with the object. Every emitted solution is
checked by :func:`armtable.planners.verify.verify_solution` (certified collisions) and the first
of each emitter again through the real ``armtable verify`` on files. An emitter that finds no
plan (no collision-free path, a dead-end episode, no allowed first move) is infeasible, not a
failure, but each must emit at least once: one with no plan on its three objects tries up to
three more in turn. ``benchmarks/run.py --sections verify`` runs all
50 x 20 on larger objects.
"""

from __future__ import annotations

import numpy as np
import pytest
from emitted import EMITTERS, METHOD_CAPS, cli_verify, emit_and_verify, mixed_objects

from armtable.planners.methods import REGISTRY
from armtable.planners.problem.generator import face_goal_rotation
from armtable.planners.problem.instance import FACES, Instance

pytestmark = pytest.mark.slow

#: Objects, their sizes, runs per emitter, and the most extra objects an emitter with no plan tries.
N_OBJECTS, N_RANGE, PER_EMITTER, MAX_EXTRA = 50, (5, 15), 3, 3
NAMES = list(EMITTERS)


def assigned(j: int, count: int = PER_EMITTER) -> list[int]:
    """The objects emitter ``j`` plans (its first ``count`` in turn)."""
    return [(j + len(NAMES) * k) % N_OBJECTS for k in range(count)]


@pytest.fixture(scope="module")
def objects() -> list[Instance]:
    return mixed_objects(N_OBJECTS, N_RANGE)


def test_the_emitters_cover_every_method_and_the_objects_are_mixed(objects):
    assert set(METHOD_CAPS) == set(REGISTRY)
    assert {f"method:{m}" for m in REGISTRY} <= set(EMITTERS)
    assert {i for j in range(len(NAMES)) for i in assigned(j)} == set(range(N_OBJECTS))
    sizes = {o.n_goals for o in objects}
    assert sizes <= set(range(N_RANGE[0], N_RANGE[1] + 1)) and len(sizes) > 8
    assert {f for o in objects for f in o.faces()} == set(FACES)
    assert len({tuple(sorted(set(o.faces()))) for o in objects}) > 10
    # random_spin on some objects only: the others have every tool at the face's default rotation.
    default = {o.name: all(np.allclose(g.rotation, face_goal_rotation(g.face)) for g in o.goals) for o in objects}
    assert {default[o.name] != ("-spin" in o.name) for o in objects} == {True}
    assert set(default.values()) == {True, False}
    assert {bool(o.free_spin().all()) for o in objects} == {True, False}
    assert all(o.free_spin().all() == o.free_spin().any() for o in objects)


@pytest.mark.parametrize("j", range(len(NAMES)), ids=NAMES)
def test_every_emitted_solution_verifies(j, objects, tmp_path):
    name = NAMES[j]
    outcomes, checked_cli = [], False
    for i in assigned(j):
        outcome, solution = emit_and_verify(name, objects[i], seed=i)
        outcomes.append(outcome)
        if solution is not None and not checked_cli:
            assert cli_verify(objects[i], solution, tmp_path) == (0 if outcome.status == "valid" else 1)
            checked_cli = True
    # An emitter with no plan on its objects (dead ends are legitimate) goes on to the next ones in
    # turn, up to MAX_EXTRA more, so that each one is shown to emit a plan that verifies.
    for i in assigned(j, PER_EMITTER + MAX_EXTRA)[PER_EMITTER:]:
        if any(o.status == "valid" for o in outcomes):
            break
        outcomes.append(emit_and_verify(name, objects[i], seed=i)[0])
    invalid = [(o.instance, o.errors[:3]) for o in outcomes if o.status == "invalid"]
    assert not invalid, f"{name} emitted invalid solutions: {invalid}"
    assert any(o.status == "valid" for o in outcomes), f"{name} emitted nothing on {[o.instance for o in outcomes]}"
