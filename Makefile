# Two entry points: `make demo` (the main job: `eigengait reproduce all`) and `make test`.
# Each creates its own virtual environment in .venv and installs what it needs.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= out

.PHONY: demo browser test test-slow lint bench clean

$(BIN)/eigengait: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(BIN)/eigengait

demo: $(BIN)/eigengait
	$(BIN)/eigengait reproduce all --out $(OUT)

# the HTML report test drives Debian's chromium with Playwright; install it if missing
browser:
	sh scripts/ensure-browser.sh

test: $(BIN)/eigengait browser
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/python -m pytest -q

test-slow: $(BIN)/eigengait
	$(BIN)/python -m pytest -q -m slow

# every benchmark prints its ratio against a baseline run in the same process (quiet machine)
bench: $(BIN)/eigengait
	$(BIN)/python benchmarks/sim_speed.py
	nice $(BIN)/python benchmarks/heyoka_speed.py
	$(BIN)/python benchmarks/orbit_speed.py
	$(BIN)/python benchmarks/manifold_speed.py
	$(BIN)/python benchmarks/mujoco_speed.py
	$(BIN)/python benchmarks/control_speed.py
	$(BIN)/python benchmarks/ocp_scaling.py --steps 1 --intervals 15,20,40 --warm
	$(BIN)/python benchmarks/nmpc_speed.py
	$(BIN)/python benchmarks/study_scaling.py

lint: $(BIN)/eigengait
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
