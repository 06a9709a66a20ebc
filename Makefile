# `make demo`: set up .venv from nothing, then run the main job on the bundled samples.
# `make test`: set up (or update) the same .venv, then run every test.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# three.js for `xft view`, copied from the npm package (committed: rebuilt only when missing).
THREE_JS := src/xformtree/view/three.module.min.js
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: demo test lint bench fuzz clean chromium

$(THREE_JS):
	sh scripts/vendor_three.sh

$(STAMP): pyproject.toml | $(THREE_JS)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,plot,dask]'
	touch $(STAMP)

demo: $(STAMP)
	@bash samples/demo.sh $(BIN)

lint: $(STAMP)
	$(BIN)/ruff check src cli tests bench scripts
	$(BIN)/ruff format --check --quiet src cli tests bench scripts

# The viewer tests drive a headless Chromium: installed here when missing and root.
chromium:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium \
		>/dev/null; } || echo "chromium is missing (not root): the viewer tests will be skipped"

test: $(STAMP) lint chromium
	$(BIN)/python -m pytest -q -p no:cacheprovider

bench: $(STAMP)
	$(BIN)/python bench/rotations.py
	$(BIN)/python bench/compose.py
	$(BIN)/python bench/meshes.py
	$(BIN)/python bench/usd.py
	$(BIN)/python bench/yaml_load.py
	$(BIN)/python bench/check.py
	$(BIN)/python bench/gltf.py
	$(BIN)/python bench/urdf.py
	$(BIN)/python bench/batch.py
	$(BIN)/python bench/mesh_edit.py
	$(BIN)/python bench/view.py

fuzz: $(STAMP)
	HYPOTHESIS_PROFILE=fuzz XFORMTREE_FUZZ=$${XFORMTREE_FUZZ:-2000} $(BIN)/python -m pytest -q -p no:cacheprovider tests

clean:
	rm -rf $(VENV) out build src/*.egg-info cli/*.egg-info
