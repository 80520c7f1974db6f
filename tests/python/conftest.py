"""Shared options and fixtures of the Python tests.

The random tests draw ``--count`` seeded cases (default 300, what CI runs); a long run is
one command away: ``pytest tests/python --count 100000 --seed 7``. Every test gets its own
generator seeded with ``--seed``, so a failure reproduces from the seed alone, whatever
ran before it.
"""

import numpy as np
import pytest

from modalbrake import Robot


def pytest_addoption(parser):
    group = parser.getgroup("modalbrake")
    group.addoption("--count", type=int, default=300, help="random cases per test (default 300)")
    group.addoption("--seed", type=int, default=12345, help="seed of the random cases (default 12345)")


def pytest_report_header(config):
    return f"modalbrake: --count {config.getoption('count')} --seed {config.getoption('seed')}"


@pytest.fixture(scope="session")
def count(request) -> int:
    """Random cases per test (``--count``)."""
    return request.config.getoption("count")


@pytest.fixture(scope="session")
def seed(request) -> int:
    """Seed of the random cases (``--seed``)."""
    return request.config.getoption("seed")


@pytest.fixture
def rng(seed) -> np.random.Generator:
    """A fresh generator per test, seeded with ``--seed``."""
    return np.random.default_rng(seed)


@pytest.fixture(scope="session")
def panda7() -> Robot:
    """The 7-DoF Panda (all arm joints moving)."""
    return Robot.panda()


@pytest.fixture(scope="session")
def panda3() -> Robot:
    """The paper's 3-DoF Panda: joints 1, 2, 4 move, the others are locked at the ready pose."""
    return Robot.panda(moving_joints=[1, 2, 4])
