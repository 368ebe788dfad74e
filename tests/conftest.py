"""Test configuration: the helpers module on the path, and a clean core state per test."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from grsph import core


@pytest.fixture(autouse=True)
def reset_core():
    """Every test starts from the core's start-up settings (Minkowski, default integrator and SPH
    solver), and leaves none of its own behind."""
    core.reset_settings()
    with core.saved_settings():
        yield
