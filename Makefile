# Two commands do all the set-up on a fresh machine (Python >= 3.11, pip, gcc):
#   make demo   -- create .venv, install raabb, run a small sweep and a proof
#   make test   -- create .venv, install raabb with its test and hdl extras, run the test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-all bench proto clean venv-check

# a .venv made by another (too old, or since removed) Python: say so, and how to fix it
venv-check:
	@if [ -e $(VENV) ] && ! $(BIN)/python -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then \
	  echo "make: $(VENV) was made with a Python that is missing or older than 3.11" \
	       "(it says: $$($(BIN)/python --version 2>&1 | head -1))." >&2; \
	  echo "make: remove it and try again: make clean && make $(MAKECMDGOALS)" \
	       "(or choose the interpreter: make PYTHON=python3.11 $(MAKECMDGOALS))" >&2; \
	  exit 1; \
	fi
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null || [ -x $(BIN)/python ] || \
	  { echo "make: $(PYTHON) is older than 3.11 (raabb needs >= 3.11): make PYTHON=python3.11 $(MAKECMDGOALS)" >&2; exit 1; }

$(STAMP): pyproject.toml | venv-check
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip >/dev/null
	$(BIN)/python -m pip install -e '.[test,hdl]'
	touch $(STAMP)

demo: venv-check $(STAMP)
	$(BIN)/raabb sweep --mant 1..10,23 --exp 8 --algorithm naive,interval,robust --workload uniform --n 100000 --seed 0
	$(BIN)/raabb prove --mant 7 --exp 8 --algorithm robust
	@# naive is expected to be refuted: exit 1 (counterexample) passes, anything else fails
	$(BIN)/raabb prove --mant 7 --exp 8 --algorithm naive --no-cache; test $$? -eq 1

test: venv-check $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" --durations=25

test-all: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

proto: $(STAMP)
	$(BIN)/python -m cli.codegen

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis .raabb-cache build *.egg-info
