"""The Noon-Bean transformation: on tiny random GTSPs the ATSP optimum is the GTSP optimum (brute force both)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from armtable.planners.bound import tour_length
from armtable.planners.ordering.noon_bean import decode_tour, encode_tour, noon_bean_matrix


def _random_gtsp(rng: np.random.Generator, sizes: list[int]) -> tuple[np.ndarray, list[list[int]]]:
    """Asymmetric random costs on shuffled node ids, cluster 0 first."""
    n = sum(sizes)
    ids = rng.permutation(n).tolist()
    clusters, lo = [], 0
    for k in sizes:
        clusters.append(ids[lo : lo + k])
        lo += k
    return rng.uniform(0.0, 10.0, (n, n)), clusters


def _gtsp_optimum(cost: np.ndarray, clusters: list[list[int]]) -> float:
    """Every cluster order (cluster 0 first) x every node choice."""
    best = np.inf
    for order in itertools.permutations(range(1, len(clusters))):
        for nodes in itertools.product(*(clusters[c] for c in (0, *order))):
            best = min(best, tour_length(cost, np.array(nodes)))
    return best


def _atsp_optimum(matrix: np.ndarray) -> tuple[float, list[int]]:
    n = len(matrix)
    tours = ([0, *p] for p in itertools.permutations(range(1, n)))
    return min(((tour_length(matrix, np.array(t)), t) for t in tours), key=lambda x: x[0])


@pytest.mark.parametrize("seed", range(6))
def test_the_atsp_optimum_is_the_gtsp_optimum(seed):
    rng = np.random.default_rng(seed)
    sizes = [1, *rng.integers(1, 4, size=int(rng.integers(2, 4))).tolist()]  # home's cluster, 2 or 3 more
    while sum(sizes) > 8:  # brute force over (n - 1)! ATSP tours
        sizes[int(np.argmax(sizes))] -= 1
    cost, clusters = _random_gtsp(rng, sizes)
    optimum = _gtsp_optimum(cost, clusters)
    big = float(cost.sum())  # above any tour's cost
    matrix = noon_bean_matrix(cost, clusters, big)
    value, tour = _atsp_optimum(matrix)
    assert value == pytest.approx(optimum + len(clusters) * big, rel=1e-12)
    decoded = decode_tour(tour, clusters)
    assert decoded[0] in clusters[0] and len(decoded) == len(clusters)
    assert tour_length(cost, np.array(decoded)) == pytest.approx(optimum, rel=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_decode_inverts_encode_and_costs_match(seed):
    rng = np.random.default_rng(100 + seed)
    sizes = [1, *rng.integers(1, 6, size=int(rng.integers(2, 7))).tolist()]
    cost, clusters = _random_gtsp(rng, sizes)
    order = [0, *rng.permutation(np.arange(1, len(clusters))).tolist()]
    gtsp_tour = [int(rng.choice(clusters[c])) for c in order]
    atsp = encode_tour(gtsp_tour, clusters)
    assert sorted(atsp) == list(range(sum(sizes)))
    assert decode_tour(atsp, clusters) == gtsp_tour
    k = int(rng.integers(len(atsp)))  # any rotation decodes the same
    assert decode_tour(atsp[k:] + atsp[:k], clusters) == gtsp_tour
    big = 1e3
    matrix = noon_bean_matrix(cost, clusters, big)
    assert tour_length(matrix, np.array(atsp)) == pytest.approx(
        tour_length(cost, np.array(gtsp_tour)) + len(clusters) * big, rel=1e-12
    )


def test_bad_clusters_are_rejected():
    cost = np.zeros((3, 3))
    with pytest.raises(ValueError, match="partitioning"):
        noon_bean_matrix(cost, [[0, 1]], 1.0)
    with pytest.raises(ValueError, match="one node of every cluster"):
        encode_tour([1, 2], [[0], [1, 2]])
