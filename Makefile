# Two commands do all the set-up on a fresh machine:
#   make run    create .venv (Python 3.12), install gaitlab, run the humanoid map (GPU) or its preview (CPU)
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

# With a GPU the humanoid force-gap map (sweeps/force-gap.toml, minutes on one H100); on a CPU
# its preview (sweeps/preview.toml, about 4 minutes on 2 cores) into results/preview/.
run: $(STAMP)
	@if $(VENV)/bin/python -c "import jax, sys; sys.exit(jax.default_backend() != 'gpu')" 2>/dev/null; \
	then $(VENV)/bin/gaitlab sweep sweeps/force-gap.toml; \
	else $(VENV)/bin/gaitlab sweep sweeps/preview.toml; fi

# Lint (the rules of pyproject.toml's [tool.ruff.lint]) and the format check, then the tests in
# two worker processes, each test file (or group of files sharing a compiled program,
# tests/conftest.py's SHARED_PROGRAMS) whole in one of them, so that its compiled fixtures
# compile once, the longest files first (LONG_FIRST); `pytest
# tests/FILE.py` alone runs in one process, `pytest -m "not slow"` the math, terrain, spec and
# sweep engine in about a minute.
test: $(STAMP)
	$(VENV)/bin/ruff check gaitlab tests sweeps
	$(VENV)/bin/ruff format --check gaitlab tests sweeps
	$(VENV)/bin/python -m pytest -n 2 --dist loadfile --no-loadscope-reorder

# An offline GPU machine whose image lacks MuJoCo, MJX, Brax and shapely: fill .whl/ (git-ignored)
# with their Python 3.12 wheels to carry there (sweeps/gpu/wheels.sh says how to install them).
gpu-wheels: $(STAMP)
	PYTHON=$(VENV)/bin/python bash sweeps/gpu/wheels.sh

clean:
	rm -rf $(VENV)
