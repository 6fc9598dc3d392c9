# Two commands work on a fresh machine with only Python 3.11 and make:
#   make demo   set up .venv and run the main job on the embedded sample data
#   make test   set up .venv and run lint, type checks and the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= out

.PHONY: setup demo test lint typecheck pytest bench eval-real accuracy reproduce lock clean

# The first `make setup` takes ~10-15 min and is quiet by itself (pip --quiet, numba compiling):
# say what runs, so the silence does not read as a hang.
$(STAMP): pyproject.toml constraints.txt
	@echo "imunav: installing dependencies into $(VENV) (one-time, ~1 min)..."
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev]'
	@echo "imunav: compiling the numba kernels once (5-12 min seen on a 2-core VM: one version per method, and for the statistical rest detectors shoe/ared/mag/mbgtd; cached on disk for later runs)..."
	$(BIN)/python -m imunav.warmup
	touch $(STAMP)
	@echo "imunav: setup done ($(VENV))"

setup: $(STAMP)

demo: setup
	@echo "imunav: running the demo on the embedded sample data into $(OUT)/demo..."
	$(BIN)/imunav demo -o $(OUT)/demo

lint: setup
	$(BIN)/ruff check src tests bench
	$(BIN)/ruff format --check src tests bench

typecheck: setup
	$(BIN)/mypy

pytest: setup
	$(BIN)/python -m pytest -q

test: lint typecheck pytest

bench: setup
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r bench/requirements.txt
	$(BIN)/python bench/run.py

eval-real: setup
	$(BIN)/imunav evaluate --suite ../shared/data -o $(OUT)/eval-real

accuracy: setup
	$(BIN)/python -m imunav.report.acceptance 100

reproduce: setup
	$(BIN)/imunav reproduce -o $(OUT)/reproduce

# Refresh the tested constraints file from what is installed in .venv (run after changing ranges).
lock: setup
	$(BIN)/python -m pip freeze --exclude-editable --disable-pip-version-check | grep -v '^imunav' > constraints.txt

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
