# sea-arm — `make help` lists the targets.
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help setup demo test lint docs bench clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-8s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml requirements.lock
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c requirements.lock -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)  ## create .venv/ with the pinned dependencies

demo: $(STAMP)  ## set up, then run the main job with its defaults (results in runs/)
	$(VENV)/bin/sea-arm demo

test: $(STAMP)  ## set up, then run the test suite
	$(VENV)/bin/pytest -q

lint: $(STAMP)  ## ruff lint and format check
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check .

docs: $(STAMP)  ## build the guides in docs/ into site/ (strict: a broken link or reference fails)
	$(VENV)/bin/mkdocs build --strict --site-dir site

bench: $(STAMP)  ## inner-loop benchmark
	$(VENV)/bin/sea-arm bench

clean:  ## remove the virtual environment and run outputs
	rm -rf $(VENV) runs site
