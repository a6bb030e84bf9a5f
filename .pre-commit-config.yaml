# pre-commit install  (then every commit runs what CI runs first: ruff's lint and formatter)
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7  # the ruff of the [test] extra
    hooks:
      - id: ruff-check
      - id: ruff-format
  - repo: local
    hooks:
      - id: commit-subject
        name: commit subject at most 72 characters
        language: pygrep
        entry: '\A.{73,}'
        args: [--multiline]
        stages: [commit-msg]
