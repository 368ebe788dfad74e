"""Documentation kept in step with the code."""

from __future__ import annotations

from pathlib import Path

from grsph.docgen import parameters_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_parameter_docs_are_current():
    """docs/parameters.md is exactly what python -m grsph.docgen generates from the schemas."""
    assert (ROOT / "docs" / "parameters.md").read_text() == parameters_markdown()


def test_readme_shows_the_two_commands():
    """README keeps the two set-up commands."""
    text = (ROOT / "README.md").read_text()
    assert "make demo" in text and "make test" in text
