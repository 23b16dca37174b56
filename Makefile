# Shortcuts; the scripts work without make (a fresh machine may not have it).
.PHONY: setup demo test bench clean
setup:
	bash scripts/ensure-env.sh
demo:
	bash scripts/demo.sh
test:
	bash scripts/test.sh
bench:
	bash scripts/ensure-env.sh && .venv/bin/python benchmarks/bench_solver.py
clean:
	rm -rf .venv out build *.egg-info  # (pip install . builds in build/: a stale one can ship deleted modules)
