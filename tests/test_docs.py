"""Documentation kept in step with the code."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from grsph.apps.docgen import parameters_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_parameter_docs_are_current():
    """docs/parameters.md is exactly what python -m grsph.apps.docgen generates from the schemas."""
    assert (ROOT / "docs" / "parameters.md").read_text() == parameters_markdown()


def test_readme_shows_the_two_commands():
    """README keeps the two set-up commands."""
    text = (ROOT / "README.md").read_text()
    assert "make demo" in text and "make test" in text


def _test_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}


def test_readme_features_name_existing_tests():
    """Every feature in README names a test, and every test it names exists."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Features", 1)[1].split("\n## ", 1)[0]
    refs = re.findall(r"`(test_\w+\.py)::(test_\w+)`", section)
    assert len(refs) >= 15
    missing = [f"{f}::{t}" for f, t in refs if t not in _test_names(ROOT / "tests" / f)]
    assert not missing, f"README names tests that do not exist: {missing}"
    bullets = [b for b in section.split("\n- ")[1:]]
    assert all("::test_" in b for b in bullets), "a feature bullet names no test"


def test_docs_cite_nothing_outside_the_repository():
    """Every Markdown file a tracked file names is a file of the repository (users have nothing else)."""
    skip = {".git", ".venv", ".venv-debug", "build", "build-debug", "__pycache__", ".ruff_cache"}
    files = [
        p
        for p in ROOT.rglob("*")
        if p.is_file()
        and not skip & set(p.relative_to(ROOT).parts)
        and p.suffix in (".py", ".f90", ".md", ".build", ".toml", ".in", ".yaml", "")
    ]
    present = {p.name for p in files if p.suffix == ".md"}
    bad = []
    for path in files:
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        named = set(re.findall(r"([\w-]+\.md)\b", text))
        bad += [f"{path.relative_to(ROOT)}: {name}" for name in sorted(named - present)]
    assert not bad, bad
