# pre-commit hooks: the same checks as `make lint`, from the venv that `make setup` builds.
# Install with `.venv/bin/pip install pre-commit && .venv/bin/pre-commit install`.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.5   # as pinned in requirements-dev.txt
    hooks:
      - id: ruff-check
  - repo: local
    hooks:
      - id: mypy
        name: mypy (ROS-free modules, pyproject.toml)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false   # the files to check are listed in pyproject.toml
