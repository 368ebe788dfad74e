"""Test configuration: the helpers module on the path, and a clean core state per test."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from grsph import core


@pytest.fixture(autouse=True)
def reset_core():
    """Every test starts from Minkowski with default integrator settings."""
    core.set_metric("minkowski")
    core.set_integrator()
    yield
