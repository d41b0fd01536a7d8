"""Shared fixtures: the default cell and small instances, built once per session."""

from __future__ import annotations

import numpy as np
import pytest

from armtable.planners.cell.model import Cell, default_cell
from armtable.planners.problem.generator import paper_instance
from armtable.planners.problem.instance import Instance


@pytest.fixture(scope="session")
def cell() -> Cell:
    return default_cell()


@pytest.fixture(scope="session")
def obj1() -> Instance:
    return paper_instance("obj1")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
