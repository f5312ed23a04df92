# The two commands of the README: `make demo` and `make test`. Both set up .venv on first use.
VENV := .venv
STAMP := $(VENV)/.rover-rescue-installed
PY := $(VENV)/bin/python

.PHONY: setup demo test test-fast integration lint typecheck bench docs

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh

setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/rover-rescue demo

# The whole suite, including the slow physics tests, the architecture contracts and the type check.
test: $(STAMP)
	$(PY) -m pytest -n 2 -q

# Everything not marked slow.
test-fast: $(STAMP)
	$(PY) -m pytest -n 2 -q -m "not slow"

# RLlib, TorchRL, Tianshou and RL Zoo on the envs, each library in its own venv (.venv-rllib, .venv-torchrl, ...).
integration:
	bash scripts/integration.sh

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports

typecheck: $(STAMP)
	$(PY) -m mypy detector rescue_env/mission

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

# The API reference and tutorials as a static site in site/ (`mkdocs serve` to browse it live).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict
