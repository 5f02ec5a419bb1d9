# jaxrod — the two commands of the README: `make demo` and `make test`.
# Both build .venv from pyproject.toml on a fresh machine (and rebuild it when pyproject.toml changes).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo ring-demo test test-slow lint bench docs notebooks clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

.venv: $(STAMP)

demo: $(STAMP)
	$(PY) -m jaxrod.frontends.demo --out demo

# The rod-mechanics demo of the first release (relaxation and Michell threshold of the dry ring).
ring-demo: $(STAMP)
	$(PY) -m jaxrod.frontends.ring_demo --out demo

lint: $(STAMP)
	$(VENV)/bin/ruff check jaxrod tests scripts notebooks
	$(VENV)/bin/ruff format --check jaxrod tests scripts

test: lint
	$(VENV)/bin/pytest -q -n 2 --dist worksteal

# Long studies (CI runs them when time allows).
test-slow: $(STAMP)
	$(VENV)/bin/pytest -q -n 2 -m slow; rc=$$?; [ $$rc -eq 0 ] || [ $$rc -eq 5 ]

# The documentation site (mkdocs + mkdocs-material + mkdocstrings), strict: a broken reference or an
# exported name without an API entry fails the build. Output in site/.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

# Re-execute the example notebooks in place; they are committed with their outputs (the docs render
# them without executing).
notebooks: $(STAMP)
	$(PY) scripts/tools/run_notebooks.py

bench: $(STAMP)
	$(PY) scripts/bench/bench_rod_loads.py

clean:
	rm -rf $(VENV) demo site .pytest_cache
