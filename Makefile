# The README's two set-up commands. Both create or update .venv and are no-ops the second
# time until pyproject.toml changes.
#   make run   install the app and serve it on the built-in simulator (http://127.0.0.1:8000/)
#   make test  install the app with its dev tools, then ruff and pytest
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
APP_STAMP := $(VENV)/.installed-app
DEV_STAMP := $(VENV)/.installed-dev
SHARED_DATA ?= ../shared/data

.PHONY: run test models chromium

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(APP_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --editable .
	touch $@

$(DEV_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --editable '.[dev]'
	touch $@ $(APP_STAMP)

# the web app on the simulator; every simulator exercise is enrolled at the first start.
# HOST other than loopback needs KINEFIT_TOKEN (docker/Dockerfile runs this with HOST=0.0.0.0)
DATA ?= kinefit-data
HOST ?= 127.0.0.1
run: $(APP_STAMP)
	$(BIN)/kinefit serve --source sim --host "$(HOST)" --data "$(DATA)"

# the 2D pose models (ONNX, converted from the pinned MediaPipe wheel; a no-op when cached)
# and the fusion's, the coach's and the simulator's compiled kernels (numba, ~50 s once here,
# then loaded from its cache), so neither a container's first start nor the first test
# pays for them
models: $(APP_STAMP)
	$(BIN)/kinefit models build
	$(BIN)/python -c "from pipeline.kinematics import Kinematics; Kinematics()"
	$(BIN)/python -c "from pipeline.visibility import warm_up; warm_up()"
	$(BIN)/python -c "from pipeline.frame_kernels import warm_up; warm_up()"
	$(BIN)/python -c "from pipeline.coach.dtw import warm_up; warm_up()"
	$(BIN)/python -c "from pipeline.sim.depth import warm_up; warm_up()"
	$(BIN)/python -c "from pipeline.sim.occlusion import warm_up; warm_up()"

# the end-to-end tests drive Debian's Chromium; installed here when missing and we are root
# (CI is), otherwise the e2e tests fail naming the command
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	  else echo "chromium missing: run 'apt-get install -y chromium' as root for the e2e tests"; fi; }

test: $(DEV_STAMP) models chromium
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/pytest --numprocesses=auto --maxprocesses=4 --dist=loadfile
