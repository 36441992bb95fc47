"""Fixtures every test folder may use: the shipped domains that several layers' tests read; and
the ``numba`` marker's skip (a test that runs the compiled engine says so, and skips with the
reason where numba is not installed)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

import rltops
from rltops.model import Domain

DOMAINS = Path(__file__).resolve().parents[1] / "domains"


@pytest.fixture(scope="session")
def five_rooms() -> Domain:
    """The paper's gridworld domain (Table 1), loaded once per session."""
    return rltops.load(DOMAINS / "five_rooms.tops")


@pytest.fixture(scope="session")
def blocks() -> Domain:
    """The shipped blocks world, loaded once per session."""
    return rltops.load(DOMAINS / "blocks.tops")


@pytest.fixture(scope="session", autouse=True)
def compiled_kernel_loaded() -> None:
    """The compiled kernel loaded (compiled into numba's cache first, once per machine) before any
    test runs: no test pays the cold compile, nor sees its one line on stderr, by running first
    (the tests of that line use a cache of their own, tests/robustness/test_new_user.py)."""
    if importlib.util.find_spec("numba") is None:
        return
    from rltops.exec.core import Engine, preload

    preload([Engine.COMPILED])


def pytest_runtest_setup(item: pytest.Item) -> None:
    """Skip a test marked ``numba`` (the compiled engine) where numba is not installed."""
    if item.get_closest_marker("numba") is not None and importlib.util.find_spec("numba") is None:
        pytest.skip("the compiled engine needs numba, which is not installed (rltops[fast])")
