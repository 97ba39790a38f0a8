# Lint before each commit: `make install`, then `.venv/bin/pre-commit install` (CONTRIBUTING.md).
# Local hooks: ruff and mypy from the project's venv (.venv), so no hook repository is fetched
# and the versions are the ones `make lint` and CI use.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (the packages, as configured in pyproject.toml)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false   # mypy checks the packages of [tool.mypy] files, not the staged files alone
