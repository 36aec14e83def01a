# Two entry points: `make demo` (the main job) and `make test` (the test suite).
# Each creates its own virtual environment in .venv and installs what it needs.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= out

.PHONY: demo test test-slow lint bench clean

$(BIN)/eigengait: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(BIN)/eigengait

demo: $(BIN)/eigengait
	$(BIN)/eigengait demo --out $(OUT)

test: $(BIN)/eigengait
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/python -m pytest -q

test-slow: $(BIN)/eigengait
	$(BIN)/python -m pytest -q -m slow

bench: $(BIN)/eigengait
	$(BIN)/python benchmarks/sim_speed.py

lint: $(BIN)/eigengait
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
