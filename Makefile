# Each target builds its own virtual environment with nothing but python3.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test lint bench clean browser

$(BIN)/artrack: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

demo: $(BIN)/artrack
	$(BIN)/artrack demo --out demo-output

test: lint browser
	$(BIN)/python -m pytest -q -n 2

# headless Chromium for the browser tests of the viewer (tests/viz): installed from the Debian package when it
# is missing and this runs as root with apt-get; never fails the build (the tests then skip, saying why)
browser:
	-@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	  { if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	      echo "installing chromium (apt-get) for the browser tests"; \
	      export DEBIAN_FRONTEND=noninteractive; \
	      apt-get install -y --no-install-recommends chromium >/dev/null 2>&1 || \
	      { apt-get update >/dev/null 2>&1 && apt-get install -y --no-install-recommends chromium >/dev/null 2>&1; } || \
	      echo "could not install chromium: the browser tests will skip"; \
	  else echo "chromium not found (and not root with apt-get): the browser tests will skip"; fi; }

# the architecture (layers import downward only: pyproject.toml's contract) and the lint
lint: $(BIN)/artrack
	$(BIN)/lint-imports
	$(BIN)/ruff check src tests

bench: $(BIN)/artrack
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	$(BIN)/artrack bench

clean:
	rm -rf $(VENV) demo-output .pytest_cache
