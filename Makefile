# ThrowArm set-up and entry points. Two commands do everything on a fresh machine:
#   make demo   # creates .venv, installs, runs the demo on embedded defaults
#   make test   # creates .venv, installs, runs ruff, mypy and the test suite
# Neither changes the system outside this folder. `make system-deps` (root) installs Debian's
# EGL libraries for headless rendering; without them the rendering test skips.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
# torch first, with the one pin in pyproject.toml: on these machines that version is a local
# CPU build; installed after the rest, pip would pull a multi-GB CUDA build.
TORCH_PIN := $(shell grep -o '"torch==[^"]*"' pyproject.toml | tr -d '"')
# Exact versions of every dependency, direct or not, that the tests ran with (make constraints).
CONSTRAINTS := constraints.txt
# Everything: training, sweeps, recording, the tests' tools and RL Zoo.
EXTRAS := all,dev,zoo
export MUJOCO_GL ?= egl

.PHONY: setup demo test lint typecheck constraints system-deps clean

setup: $(STAMP)

$(STAMP): pyproject.toml $(CONSTRAINTS)
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
		{ echo "ThrowArm needs Python >= 3.11, found $$($(PYTHON) --version)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c $(CONSTRAINTS) "$(TORCH_PIN)"
	$(PY) -m pip install --quiet -c $(CONSTRAINTS) -e ".[$(EXTRAS)]"
	touch $(STAMP)

demo: setup
	$(PY) scripts/demo.py

lint: setup
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

typecheck: setup
	$(PY) -m mypy

# Two pytest-xdist workers, one per core of the CI machine: the suite is CPU-bound MuJoCo, and
# every test already has to pass on a loaded machine.
test: lint typecheck
	$(PY) -m pytest -q -n 2

# Re-pin after a deliberate upgrade: the installed closure of throwarm[$(EXTRAS)].
constraints: setup
	$(PY) tools/constraints.py > $(CONSTRAINTS)

# Headless rendering (MUJOCO_GL=egl) needs Mesa's EGL. Root only; changes the system.
system-deps:
	apt-get update -qq && apt-get install -y -qq libegl1 libgl1-mesa-dri

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .mypy_cache .hypothesis
