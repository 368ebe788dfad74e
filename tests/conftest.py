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


def pytest_collection_modifyitems(config, items):
    """The tiers: fast tests run in `make test`; slow ones (`make test-all`) are marked
    @pytest.mark.slow(reason=...) and say there why they are slow and how long they take; the
    debug build's tier (`make debug`) leaves out the @pytest.mark.release_only(reason=...) ones,
    each naming there the shorter test that runs its code in that tier."""
    for item in items:
        for name in ("slow", "release_only"):
            marker = item.get_closest_marker(name)
            if marker is not None and not marker.kwargs.get("reason"):
                raise pytest.UsageError(
                    f"{item.nodeid}: a {name} test says why: @pytest.mark.{name}(reason=...)"
                )
