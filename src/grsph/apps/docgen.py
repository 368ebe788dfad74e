"""Generate docs/parameters.md from the schemas (``python -m grsph.apps.docgen``); a test keeps it current."""

from __future__ import annotations

import sys
from pathlib import Path

from grsph import params, setups

HEADER = """# Parameters

Generated from the schemas by `python -m grsph.apps.docgen > docs/parameters.md`; do not edit by hand
(tests/test_docs.py checks that this file is current). Both files are Fortran namelists; keys are
case-insensitive, and every file grsph writes lists every key with a comment.
"""


def parameters_markdown() -> str:
    """The text of docs/parameters.md."""
    parts = [
        HEADER,
        "## Run-time parameters: `NAME.in` (read by `grsph-run`)",
        "",
        params.markdown_table(params.RUN_SCHEMA),
        "",
    ]
    for name in setups.SCENES:
        module = setups.get(name)
        parts += [
            f"## Scene `{name}`: `{name}.setup` (read by `grsph-setup {name}`)",
            "",
            module.SUMMARY,
            "",
            params.markdown_table(module.SCHEMA, module.GROUP_DOCS),
            "",
        ]
    return "\n".join(parts)


if __name__ == "__main__":
    sys.stdout.write(parameters_markdown())
    if len(sys.argv) > 1:
        Path(sys.argv[1]).write_text(parameters_markdown())
