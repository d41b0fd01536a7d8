"""Shared fixtures: the default cell and small instances, built once per session."""

from __future__ import annotations

import numpy as np
import pytest

from planners.cell import Cell, default_cell
from planners.generator import paper_instance
from planners.instance import Instance


@pytest.fixture(scope="session")
def cell() -> Cell:
    return default_cell()


@pytest.fixture(scope="session")
def obj1() -> Instance:
    return paper_instance("obj1")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
