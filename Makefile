# Two commands on a fresh machine: `make run` and `make test`.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= results

.PHONY: run test lint docs bench clean install

$(BIN)/python:
	$(PY) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# Reinstall only when the project's dependency list changes.
# pyproject.toml states compatible ranges; constraints.txt the exact versions used here.
$(STAMP): pyproject.toml constraints.txt | $(BIN)/python
	# torch first, pinned to the CPU wheel, so nothing later can pull a CUDA build.
	$(BIN)/pip install --quiet torch==2.13.0
	# the 'distributed' extra too: the tests run a 2-worker Dask LocalCluster on 127.0.0.1;
	# the 'docs' extra for `make docs`.
	$(BIN)/pip install --quiet -c constraints.txt -e '.[dev,distributed,docs]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/continuumlab run --out $(OUT)

# Both cores (pytest-xdist): 2 workers, not -n auto, because the machine this project
# targets (and CI) has 2 cores, and several tests start 2-process pools or a 2-worker
# Dask cluster of their own: more pytest workers than cores only add contention.
# --dist loadgroup as tests/xdist_schedule.py shapes it: each module (and its
# module-scoped fixtures: trained models, small runs) stays on one worker, the modules
# that read the session's quick run are one group on one worker, and a free worker
# takes the heaviest unit left. `--cpu-durations 30` adds the CPU seconds per test.
TEST_WORKERS ?= 2
test: $(STAMP)
	OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 MPLBACKEND=Agg $(BIN)/python -m pytest -q \
		-n $(TEST_WORKERS) --dist loadgroup

# Style, the layer contract (pyproject.toml [tool.importlinter]) and types: zero errors.
lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks conftest.py
	$(BIN)/ruff format --check src tests benchmarks conftest.py
	$(BIN)/lint-imports
	$(BIN)/mypy

# The documentation site (mkdocs.yml, sources in docs/) into site/; warnings are errors.
# Its executed examples run the package at build time, so it imports this checkout.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 MPLBACKEND=Agg OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 \
		$(BIN)/mkdocs build --strict --site-dir site
	# offline: no page may load a script, style sheet or image from the web
	! grep -rlE '<(script|img)[^>]+src="https?://|<link[^>]+href="https?://' site --include='*.html'

bench: $(STAMP)
	mkdir -p $(OUT)/benchmarks
	$(BIN)/python benchmarks/simulator.py --json $(OUT)/benchmarks/simulator.json
	$(BIN)/python benchmarks/collect.py --json $(OUT)/benchmarks/collect.json
	$(BIN)/python benchmarks/models.py --json $(OUT)/benchmarks/models.json
	$(BIN)/python benchmarks/csv_input.py --json $(OUT)/benchmarks/csv_input.json
	$(BIN)/python benchmarks/friction.py --json $(OUT)/benchmarks/friction.json
	$(BIN)/python benchmarks/scale.py --json $(OUT)/benchmarks/scale.json
	# transfer-function latency needs a finished run's models and functions (make run)
	if [ -d $(OUT)/benchmark/models ] && [ -f $(OUT)/identify/transfer_functions.json ]; then \
		$(BIN)/python benchmarks/transfer.py --models $(OUT)/benchmark/models \
			--tf $(OUT)/identify/transfer_functions.json --json $(OUT)/benchmarks/transfer.json; \
	else echo "benchmarks/transfer.py skipped: run 'make run' first"; fi

clean:
	rm -rf $(VENV) $(OUT) site .pytest_cache
