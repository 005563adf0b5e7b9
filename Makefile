# Two commands do all the set-up on a fresh machine:
#   make run    create .venv (Python 3.12), install gaitlab, run the default sweep on CPU
#   make test   same set-up, then run the whole test suite
PYENV_ROOT ?= $(shell pyenv root 2>/dev/null || echo $(HOME)/.pyenv)
PY312 := $(firstword $(wildcard $(PYENV_ROOT)/versions/3.12.*/bin/python3.12) $(shell command -v python3.12 2>/dev/null))
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: run test venv clean gpu-wheels

venv: $(STAMP)

$(STAMP): pyproject.toml
	@if [ -z "$(PY312)" ]; then \
	  echo "error: no Python 3.12 found (looked in $(PYENV_ROOT)/versions/3.12.*/bin and on PATH)." >&2; \
	  echo "       install it with 'pyenv install 3.12' and run make again." >&2; exit 1; fi
	$(PY312) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --upgrade pip
	$(VENV)/bin/python -m pip install -q -e '.[test]'
	@touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/gaitlab sweep

# Two worker processes, each test file whole in one of them (its shared compiled fixtures
# compile once); `pytest tests/FILE.py` alone runs in one process.
test: $(STAMP)
	$(VENV)/bin/python -m pytest -n 2 --dist loadfile

# The GPU machine's image lacks MuJoCo, MJX, Brax and shapely and has no network: fill .whl/
# (git-ignored; carried to it, see README, Performance) with their Python 3.12 wheels.
gpu-wheels: $(STAMP)
	bash ../shared/device/wheels.sh
	$(VENV)/bin/python -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
	  --platform manylinux_2_28_x86_64 -d .whl 'shapely>=2.0'

clean:
	rm -rf $(VENV)
