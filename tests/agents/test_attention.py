"""The pointer model: valid orders for any N, costs that match the matrix, symmetry, teacher forcing."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from armtable.agents.attention import AttentionModel
from armtable.agents.baselines import expert_order
from armtable.agents.batch import collate
from armtable.agents.features import N_FEATURES, InstanceTensors, instance_tensors
from tests.agents.conftest import SMALL_MODEL


def _random_item(n: int, rng: np.random.Generator) -> InstanceTensors:
    """A synthetic instance: random features and a symmetric matrix of a metric (points in the plane)."""
    points = rng.uniform(size=(n + 1, 2))
    d = np.abs(points[:, None] - points[None]).max(-1)
    features = rng.normal(size=(n + 1, N_FEATURES)).astype(np.float32)
    return InstanceTensors(f"synthetic{n}", features, d.astype(np.float32))


def _tour_cost(item: InstanceTensors, order) -> float:
    tour = [0, *[g + 1 for g in order], 0]
    return float(sum(item.distance[a, b] for a, b in itertools.pairwise(tour)))


@pytest.fixture
def model() -> AttentionModel:
    torch.manual_seed(0)
    m = AttentionModel(SMALL_MODEL)
    torch.nn.init.normal_(m.logit_k.weight, std=0.3)  # not the zero start: a policy with its own opinion
    return m.eval()


def test_padded_batches_give_permutations_with_their_matrix_costs(model):
    rng = np.random.default_rng(0)
    items = [_random_item(n, rng) for n in (3, 9, 5, 1)]
    for greedy in (True, False):
        out = model.decode(collate(items), greedy=greedy, generator=torch.Generator().manual_seed(1))
        for k, item in enumerate(items):
            order = out.orders[k][out.orders[k] >= 0].tolist()
            assert sorted(order) == list(range(item.n_goals))
            assert (out.orders[k][item.n_goals :] == -1).all()
            assert out.cost[k].item() == pytest.approx(_tour_cost(item, order), rel=1e-5)
        assert torch.isfinite(out.log_prob).all() and (out.log_prob <= 1e-6).all()


def test_padding_does_not_change_an_instance_result(model):
    rng = np.random.default_rng(1)
    small, large = _random_item(4, rng), _random_item(11, rng)
    alone = model.decode(collate([small]), greedy=True)
    padded = model.decode(collate([small, large]), greedy=True)
    assert alone.orders[0].tolist() == padded.orders[0, :4].tolist()
    assert alone.log_prob[0].item() == pytest.approx(padded.log_prob[0].item(), abs=1e-5)


def test_renumbering_the_goals_renumbers_the_greedy_order(model):
    """No positional encoding: the policy sees a set of goals, so the order follows the goals."""
    rng = np.random.default_rng(2)
    item = _random_item(8, rng)
    perm = rng.permutation(8)  # new goal k is old goal perm[k]
    nodes = np.concatenate([[0], perm + 1])
    moved = InstanceTensors("moved", item.features[nodes], item.distance[np.ix_(nodes, nodes)])
    first = model.decode(collate([item]), greedy=True).orders[0].tolist()
    second = model.decode(collate([moved]), greedy=True).orders[0].tolist()
    assert [int(perm[g]) for g in second] == first


def test_teacher_forcing_scores_the_forced_order_as_the_policy_does(model):
    rng = np.random.default_rng(3)
    items = [_random_item(6, rng), _random_item(4, rng)]
    batch = collate(items)
    greedy = model.decode(batch, greedy=True)
    forced = model.decode(batch, forced=greedy.orders)
    assert torch.equal(forced.orders, greedy.orders)
    assert torch.allclose(forced.log_prob, greedy.log_prob, atol=1e-5)
    # The probabilities of all orders of a 4-goal instance sum to 1.
    four = collate([items[1]] * 24)
    orders = torch.tensor(list(itertools.permutations(range(4))))
    assert model.decode(four, forced=orders).log_prob.exp().sum().item() == pytest.approx(1.0, abs=1e-4)


def test_sampling_is_reproducible_from_the_generator(model):
    batch = collate([_random_item(9, np.random.default_rng(4))] * 5)
    a = model.decode(batch, greedy=False, generator=torch.Generator().manual_seed(7)).orders
    b = model.decode(batch, greedy=False, generator=torch.Generator().manual_seed(7)).orders
    c = model.decode(batch, greedy=False, generator=torch.Generator().manual_seed(8)).orders
    assert torch.equal(a, b) and not torch.equal(a, c)


def test_expert_order_is_the_brute_force_optimum_on_the_matrix(small_instances):
    item = instance_tensors(small_instances[0])
    best = min(_tour_cost(item, p) for p in itertools.permutations(range(item.n_goals)))
    assert _tour_cost(item, expert_order(item)) == pytest.approx(best, rel=1e-4)


def test_features_describe_the_instance(small_instances):
    inst = small_instances[1]
    item = instance_tensors(inst)
    assert item.features.shape == (inst.n_goals + 1, N_FEATURES)
    assert np.allclose(item.distance, item.distance.T) and np.all(np.diag(item.distance) == 0)
    assert np.all(item.features[1:, 6:11].sum(1) == 1) and item.features[0, 11] == 1
    # Row 0 of the matrix is the cheapest move from home: never above the home move to any candidate.
    from armtable.planners.search import build_graph

    graph = build_graph(inst)
    for g in range(inst.n_goals):
        q = graph.vertices(g)
        direct = np.max(np.abs(q - graph.home) / graph.max_speed, axis=1).min()
        assert item.distance[0, g + 1] == pytest.approx(direct, rel=1e-5)
