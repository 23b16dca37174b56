# depthfill: `make demo` runs the main job on the bundled sample, `make test` runs the tests.
# Both create .venv and install everything on first use (Python 3.11, pip and gcc are all they need;
# as root they also apt-get SuiteSparse for the fast CHOLMOD solver, else scipy's SuperLU is used).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test bench clean

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh "$(PY)" "$(VENV)"
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/depthfill demo --out out/demo

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_solver.py

clean:
	rm -rf $(VENV) out
