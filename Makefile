# Each target builds its own virtual environment with nothing but python3.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test bench clean

$(BIN)/artrack: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

demo: $(BIN)/artrack
	$(BIN)/artrack demo --out demo-output

test: $(BIN)/artrack
	$(BIN)/python -m pytest -q -n 2

bench: $(BIN)/artrack
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	$(BIN)/artrack bench

clean:
	rm -rf $(VENV) demo-output .pytest_cache
