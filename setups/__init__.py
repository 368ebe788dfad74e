"""The scene registry: one module per scene, installed as ``grsph.setups``.

Each scene module defines
    SUMMARY: str                       one line for ``grsph-setup --list``
    SCHEMA: grsph.params.Schema        the groups and keys of NAME.setup
    GROUP_DOCS: dict[str, str]         a comment line per group
    make(values, directory) -> Scene   particles, header extras and run-file settings (directory:
                                       where grsph-setup writes, for files a scene keeps there)
    exact_solution(header, x, t)       optional: the exact solution, for plots and tests
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import ModuleType

from grsph.particles import Particles

SCENES: tuple[str, ...] = (
    "orbit", "shocktube", "sinewave", "blastwave", "bondi", "torus", "star", "disc", "tde",
)  # fmt: skip
DEFAULT_SCENE = "tde"  #: what make demo runs (small)


@dataclass
class Scene:
    """What a setup produces: particles, extra dump-header entries and .in settings."""

    particles: Particles
    header: dict = field(default_factory=dict)
    run: dict = field(default_factory=dict)
    #: warnings for the user (legal but probably unintended choices); grsph-setup prints them
    warnings: list[str] = field(default_factory=list)
    #: what the set-up worked out that the user should see (an orbit's elements); printed too
    notes: list[str] = field(default_factory=list)


def get(name: str) -> ModuleType:
    """The module of scene ``name``; ValueError listing the scenes otherwise."""
    if name not in SCENES:
        raise ValueError(
            f"unknown scene {name!r}; available: {', '.join(SCENES)} (grsph-setup --list)"
        )
    return importlib.import_module(f"grsph.setups.{name}")


def summaries() -> dict[str, str]:
    """Scene name -> one-line description."""
    return {name: get(name).SUMMARY for name in SCENES}
