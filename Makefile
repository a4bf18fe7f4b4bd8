# Each target builds its own virtual environment with nothing but python3.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test lint bench clean library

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

# the bundled prior library (package data), learned from every shared clip (see README: attribution)
DATA ?= ../shared/data
library: $(BIN)/artrack
	$(BIN)/artrack learn $(DATA)/bandai/*.bvh $(DATA)/cmu/*.bvh --out src/artrack/models/priors/data/default-library.json \
	  --attribution "Bandai Namco Research Motion Dataset (Bandai Namco Research Inc., datasets 1 and 2), CC BY-NC 4.0: non-commercial use, attribution required" \
	  --attribution "CMU Graphics Lab Motion Capture Database, mocap.cs.cmu.edu (BVH by B. Hahne, cgspeed). The data used in this project was obtained from mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217."
