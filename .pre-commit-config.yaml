# pre-commit (pip install pre-commit; pre-commit install): the checks of `make lint`, run on the
# files a commit touches. The tools are the venv's (make install), so versions match CI's.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check
        language: system
        types: [python]
      - id: fortitude
        name: fortitude (Fortran lint, fortitude.toml)
        entry: .venv/bin/fortitude check
        language: system
        files: \.f90$
      - id: findent
        name: findent layout (Fortran)
        entry: scripts/findent-layout
        language: system
        files: \.f90$
