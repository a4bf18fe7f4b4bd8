# Each target builds its own virtual environment with nothing but python3.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test lint bench clean

$(BIN)/artrack: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

demo: $(BIN)/artrack
	$(BIN)/artrack demo --out demo-output

test: lint
	$(BIN)/python -m pytest -q -n 2

# the architecture (layers import downward only: pyproject.toml's contract) and the lint
lint: $(BIN)/artrack
	$(BIN)/lint-imports
	$(BIN)/ruff check src tests

bench: $(BIN)/artrack
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	$(BIN)/artrack bench

clean:
	rm -rf $(VENV) demo-output .pytest_cache
