# ThrowArm set-up and entry points. Two commands do everything on a fresh machine:
#   make demo   # creates .venv, installs, runs the demo on embedded defaults
#   make test   # creates .venv, installs, runs the test suite and ruff
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
# torch first, pinned: on these machines 2.13.0 is a local CPU build; elsewhere pip fetches
# the default build for the platform. A plain `torch` would pull a multi-GB CUDA build here.
TORCH_PIN := torch==2.13.0
export MUJOCO_GL ?= egl

.PHONY: demo test install system-deps lint results clean

install: $(STAMP) system-deps

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
		{ echo "ThrowArm needs Python >= 3.11, found $$($(PYTHON) --version)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "$(TORCH_PIN)"
	$(PY) -m pip install --quiet -e ".[dev,zoo]"
	touch $(STAMP)

# Headless rendering (MUJOCO_GL=egl) needs Mesa's EGL; install it when missing and we can.
system-deps:
	@if ! dpkg -s libegl1 libgl1-mesa-dri >/dev/null 2>&1; then \
		if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
			apt-get update -qq && apt-get install -y -qq libegl1 libgl1-mesa-dri; \
		else \
			echo "note: libegl1 and libgl1-mesa-dri are missing; rendering tests will skip"; \
		fi; \
	fi

demo: install
	$(PY) scripts/demo.py

test: install
	$(PY) -m ruff check .
	$(PY) -m pytest -q

lint: install
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
