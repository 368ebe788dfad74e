"""The scene registry: one module per scene, installed as ``grsph.setups``.

Each scene module defines
    SUMMARY: str                       one line for ``grsph-setup --list``
    SCHEMA: grsph.params.Schema        the groups and keys of NAME.setup
    GROUP_DOCS: dict[str, str]         a comment line per group
    make(values) -> Scene              particles, header extras and run-file settings
"""

from __future__ import annotations

import importlib
from types import ModuleType

SCENES: tuple[str, ...] = ("orbit",)
DEFAULT_SCENE = "orbit"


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
