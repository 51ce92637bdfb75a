# Everything a fresh machine needs: `make demo` (a demo flight with figures) and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast lint bench setup
setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	$(BIN)/pip install --quiet --no-deps MAVProxy==1.8.75
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/coax-sim fly square --mode split --via mavsdk --estimator ekf --plot --out runs/demo

# lint, types, then the suite on two workers (a file's tests share a worker: fixed ports per file)
test: lint
	$(BIN)/python -m pytest tests -n 2 --dist loadfile

test-fast: $(STAMP)  # the inner loop: no process starts, no whole flights
	$(BIN)/python -m pytest tests -m "not slow" -n 2 --dist loadfile

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python benchmarks/plant_step.py
	$(BIN)/python benchmarks/flight_rtf.py
	$(BIN)/python benchmarks/ekf_step.py
	$(BIN)/python benchmarks/lockstep.py --cpu 0
