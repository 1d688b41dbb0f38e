# beamsense: the two commands are `make serve` and `make test`; both set up .venv on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

# The newest supported Python (pyproject's requires-python) for `make test-newest`.
NEWEST_PYTHON ?= $(firstword $(lastword $(sort $(wildcard $(HOME)/.pyenv/versions/3.13*/bin/python))) $(shell command -v python3.13))
NEWEST_VENV := .venv-newest
NEWEST_TESTS := tests/planner tests/test_architecture.py tests/sim/test_export.py

.PHONY: install serve test test-newest lint format bench reproduce screenshots clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

$(NEWEST_VENV)/.installed-stamp: pyproject.toml
	@test -n "$(NEWEST_PYTHON)" || { echo "no Python 3.13 found (set NEWEST_PYTHON)"; exit 1; }
	test -x $(NEWEST_VENV)/bin/python || $(NEWEST_PYTHON) -m venv $(NEWEST_VENV)
	$(NEWEST_VENV)/bin/python -m pip install -q --upgrade pip
	$(NEWEST_VENV)/bin/python -m pip install -q -e '.[dev]'
	touch $@

# The models, the layering and the result's formats on the newest Python (`make test`: the oldest).
test-newest: $(NEWEST_VENV)/.installed-stamp
	$(NEWEST_VENV)/bin/python --version
	$(NEWEST_VENV)/bin/python -m pytest -p no:cacheprovider $(NEWEST_TESTS)

serve: install
	$(PY) -m app.serve

test: install lint
	$(PY) -m pytest $(PYTEST_ARGS)

lint: install
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

format: install
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

bench: install
	@for b in bench/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

screenshots: install  # docs/viewer/*.png, from the browser test that takes them
	BEAMSENSE_REDRAW_DOCS=1 $(PY) -m pytest tests/browser/test_viewer_landscape.py tests/browser/test_viewer_field.py

reproduce: install
	$(VENV)/bin/beamsense reproduce all --out reports/latest
	$(PY) -m sim.reproduce.publish reports/latest  # docs/results.md and docs/results/*.png

clean:
	rm -rf $(VENV) $(NEWEST_VENV) var .pytest_cache
