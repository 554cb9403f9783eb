# Conveniences around dev.py (which needs nothing but Python): `make demo`, `make test`.
PYTHON ?= python3

.PHONY: demo test lint bench clean

demo:
	$(PYTHON) dev.py demo

test:
	$(PYTHON) dev.py test

lint:
	.venv/bin/ruff check companion sim tests benchmarks dev.py
	.venv/bin/mypy

bench:
	.venv/bin/python benchmarks/bench_plume.py --json
	.venv/bin/python benchmarks/bench_lmls.py --json
	.venv/bin/python benchmarks/bench_batch.py --json

clean:
	rm -rf .venv flights out
