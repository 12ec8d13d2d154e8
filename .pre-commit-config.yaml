# The static checks of .ci/run, before each commit: `pip install -e '.[test]' pre-commit && pre-commit install`.
# Local hooks run the versions pinned in pyproject.toml's test extra (no download of other ones).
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
        types_or: [python, pyi, markdown]
      - id: mypy
        name: mypy (ntgdsl, cli)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
