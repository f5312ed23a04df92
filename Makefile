# The two commands of the README: `make demo` and `make test`. Both set up .venv on first use.
VENV := .venv
STAMP := $(VENV)/.rover-rescue-installed
PY := $(VENV)/bin/python

.PHONY: setup demo test test-all lint bench

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh

setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/rover-rescue demo

test: $(STAMP)
	$(PY) -m pytest -n 2 -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done
