# For those who use pre-commit (https://pre-commit.com): `pre-commit install` runs, before each
# commit, the same ruff checks as `make lint` and CI, with the ruff pinned in pyproject.toml.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check --force-exclude
        language: system
        types_or: [python, pyi]
