# The project's checks under Stable-Baselines3's Makefile target names. CI (.ci/run) runs `make ci`.
SHELL=/bin/bash

# The README's test command.
pytest:
	python -m pytest tests

# mypy reads its files (sb3_gr2po, zoo_plugins) from pyproject.toml.
mypy:
	mypy

type: mypy

lint:
	ruff check .

# Rewrites files: lint autofixes (import order, upgrades), then the formatter. `make lint` reports what is left.
format:
	ruff check --fix --exit-zero .
	ruff format .

check-codestyle:
	ruff format --check .

# Checks only, nothing rewritten: run before committing.
commit-checks: check-codestyle type lint

ci: commit-checks pytest

.PHONY: pytest mypy type lint format check-codestyle commit-checks ci
