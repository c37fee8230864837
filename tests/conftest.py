"""Shared fixtures of the pcpg test suite."""

from __future__ import annotations

from pathlib import Path

import pytest

# The pytest-only helper modules beside the tests (skip markers, test doubles) are importable
# through pyproject.toml's ``pythonpath = ["tests"]``; the generators are in pcpg.testing.
TESTS = Path(__file__).resolve().parent

SHARED = TESTS.parents[1] / "shared"


@pytest.fixture(scope="session")
def shared_demos() -> Path:
    demos = SHARED / "demos"
    if not demos.is_dir():
        pytest.skip(f"recordings not available ({demos} is absent)")
    return demos
