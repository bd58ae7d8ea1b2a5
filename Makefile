# sea-arm — `make help` lists the targets.
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help setup demo test test-slow test-all lint docs bench clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-10s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml requirements.lock setup.py
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c requirements.lock -e '.[dev]'
	@# an editable install has no wheel root: the Gymnasium hook goes where a wheel puts it
	$(PY) -c "import shutil, sysconfig; shutil.copy('sea_arm_gym.pth', sysconfig.get_path('purelib'))"
	touch $(STAMP)

setup: $(STAMP)  ## create .venv/ with the pinned dependencies

demo: $(STAMP)  ## set up, then run the main job with its defaults (results in runs/)
	$(VENV)/bin/sea-arm demo

test: $(STAMP)  ## set up, then run the test suite on every core (not the long sweeps: test-all)
	$(VENV)/bin/pytest -q -n auto --dist loadgroup -m "not slow"

test-slow: $(STAMP)  ## the long property sweeps alone (marked slow)
	$(VENV)/bin/pytest -q -n auto --dist loadgroup -m slow

test-all: test test-slow  ## everything: make test, then the long sweeps (what .ci/run runs)

lint: $(STAMP)  ## ruff, the package's layers (import-linter) and the public modules' types (mypy)
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports --cache-dir $(VENV)/.import_linter_cache
	$(VENV)/bin/mypy

docs: $(STAMP)  ## build the guides in docs/ into site/ (strict: a broken link or reference fails)
	$(VENV)/bin/mkdocs build --strict --site-dir site

bench: $(STAMP)  ## inner-loop benchmark
	$(VENV)/bin/sea-arm bench

clean:  ## remove the virtual environment and run outputs
	rm -rf $(VENV) runs site
