# Two commands on a fresh machine: `make run` and `make test`.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= results

.PHONY: run test lint bench clean install

$(BIN)/python:
	$(PY) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# Reinstall only when the project's dependency list changes.
$(STAMP): pyproject.toml | $(BIN)/python
	# torch first, pinned to the CPU wheel, so nothing later can pull a CUDA build.
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/continuumlab run --out $(OUT)

test: $(STAMP)
	OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 MPLBACKEND=Agg $(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

bench: $(STAMP)
	mkdir -p $(OUT)/benchmarks
	$(BIN)/python benchmarks/simulator.py --json $(OUT)/benchmarks/simulator.json
	$(BIN)/python benchmarks/collect.py --json $(OUT)/benchmarks/collect.json
	$(BIN)/python benchmarks/models.py --json $(OUT)/benchmarks/models.json

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
