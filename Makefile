# Each target builds its own virtual environment with nothing but python3 (the tests also install the optional
# export, rerun, video and realsense extras, so that C3D, .rrd, MP4 and RealSense recordings are read and
# written by their own libraries).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test lint bench clean browser usb library docs

$(BIN)/artrack: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,export,rerun,video,realsense]"
	touch $@

demo: $(BIN)/artrack
	$(BIN)/artrack demo --out demo-output

test: lint browser usb docs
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

# libusb for pyrealsense2 (the RealSense tests, tests/io/test_realsense.py): installed from the Debian package when
# it is missing and this runs as root with apt-get; never fails the build (the tests then skip, saying why)
usb:
	-@ldconfig -p 2>/dev/null | grep -q libusb-1.0.so.0 || \
	  { if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	      echo "installing libusb-1.0-0 (apt-get) for the RealSense tests"; \
	      export DEBIAN_FRONTEND=noninteractive; \
	      apt-get install -y --no-install-recommends libusb-1.0-0 >/dev/null 2>&1 || \
	      { apt-get update >/dev/null 2>&1 && apt-get install -y --no-install-recommends libusb-1.0-0 >/dev/null 2>&1; } || \
	      echo "could not install libusb-1.0-0: the RealSense tests will skip"; \
	  else echo "libusb-1.0 not found (and not root with apt-get): the RealSense tests will skip"; fi; }

# the architecture (layers import downward only: pyproject.toml's contract) and the lint
lint: $(BIN)/artrack
	$(BIN)/lint-imports
	$(BIN)/ruff check src tests

# the documentation site (mkdocs.yml: docs/ and the API reference from the docstrings) in build/site; every
# warning (a broken link, a missing page or module) fails the build
$(BIN)/mkdocs: pyproject.toml $(BIN)/artrack
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	touch $@

docs: $(BIN)/mkdocs
	$(BIN)/mkdocs build --strict --quiet --site-dir build/site

bench: $(BIN)/artrack
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	$(BIN)/artrack bench

clean:
	rm -rf $(VENV) demo-output .pytest_cache

# the bundled prior library (package data), learned from every shared clip (see README: attribution)
DATA ?= ../shared/data
library: $(BIN)/artrack
	$(BIN)/artrack learn $(DATA)/bandai/*.bvh $(DATA)/cmu/*.bvh --out src/artrack/priors/library/data/default-library.json \
	  --attribution "Bandai Namco Research Motion Dataset (Bandai Namco Research Inc., datasets 1 and 2), CC BY-NC 4.0: non-commercial use, attribution required" \
	  --attribution "CMU Graphics Lab Motion Capture Database, mocap.cs.cmu.edu (BVH by B. Hahne, cgspeed). The data used in this project was obtained from mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217."
	$(BIN)/artrack learn $(DATA)/bandai/*.bvh $(DATA)/cmu/*.bvh --mixture --out src/artrack/priors/library/data/default-mixture.json \
	  --attribution "Bandai Namco Research Motion Dataset (Bandai Namco Research Inc., datasets 1 and 2), CC BY-NC 4.0: non-commercial use, attribution required" \
	  --attribution "CMU Graphics Lab Motion Capture Database, mocap.cs.cmu.edu (BVH by B. Hahne, cgspeed). The data used in this project was obtained from mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217."
	$(BIN)/artrack learn $(DATA)/bandai/*.bvh $(DATA)/cmu/*.bvh --regimes --out src/artrack/priors/library/data/default-regimes.json \
	  --attribution "Bandai Namco Research Motion Dataset (Bandai Namco Research Inc., datasets 1 and 2), CC BY-NC 4.0: non-commercial use, attribution required" \
	  --attribution "CMU Graphics Lab Motion Capture Database, mocap.cs.cmu.edu (BVH by B. Hahne, cgspeed). The data used in this project was obtained from mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217."
