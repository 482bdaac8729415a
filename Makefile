# hpe: `make demo` sets everything up and runs the main job on a shipped sample;
# `make test` runs the tests (what CI runs). Both install what they need first.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: setup system demo test lint bench clean

setup: system $(VENV)/.installed

system:
	@scripts/install-system-packages

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	@touch $@

demo: setup
	@mkdir -p $(OUT)
	$(BIN)/hpe info samples/gestures
	$(BIN)/hpe calibrate samples/calibration -o $(OUT)/user.json --name demo --force
	$(BIN)/hpe track samples/gestures -o $(OUT)/gestures.h5 --profile $(OUT)/user.json --force
	$(BIN)/hpe evaluate $(OUT)/gestures.h5 samples/gestures/ground_truth.h5
	$(BIN)/hpe render $(OUT)/gestures.h5 samples/gestures -o $(OUT)/gestures-render --force -q
	$(BIN)/hpe export $(OUT)/gestures.h5 -o $(OUT)/gestures.bvh --force
	@echo "profile: $(OUT)/user.json, poses: $(OUT)/gestures.h5, pictures: $(OUT)/gestures-render/, animation: $(OUT)/gestures.bvh"

test: setup lint
	# one worker per core, each test file on one worker (its module fixtures computed once)
	$(BIN)/python -m pytest -q -n auto --dist loadfile

lint: $(VENV)/.installed
	$(BIN)/ruff check hpe_cli tests bench
	$(BIN)/ruff format --check hpe_cli tests bench
	$(BIN)/lint-imports --no-cache

bench: setup
	$(BIN)/python bench/pipeline.py

clean:
	rm -rf $(OUT) .pytest_cache .ruff_cache
