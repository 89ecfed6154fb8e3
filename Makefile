# The two entry points of the README. Both create .venv inside the repo on first use.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
export VTK_DEFAULT_OPENGL_WINDOW := vtkEGLRenderWindow
export NUMBA_CACHE_DIR := $(CURDIR)/.numba_cache
export MPLBACKEND := Agg
# Every job is a fresh Python process: without bytecode caches each would compile the
# sources it imports again (0.1-0.2 s a process for volpipe's own, more for the
# dependencies pip installs uncompiled below), so a PYTHONDONTWRITEBYTECODE from the
# environment is not passed on.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: run test setup clean

$(STAMP): pyproject.toml
	test -x $(VENV)/bin/python || $(PY) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --upgrade pip
	# --no-compile: Python writes the bytecode of the modules a run imports when it first
	# imports them, instead of pip compiling every file of every package (half the install).
	$(VENV)/bin/python -m pip install -q --no-compile -e '.[test]'
	touch $(STAMP)

# Installs, then compiles the renderer's standard modes into the Numba cache
# (volpipe warmup; minutes once, then every render loads them in well under a second).
setup: $(STAMP)
	$(VENV)/bin/python -m volpipe.cli warmup --jobs 2

run: $(STAMP)
	bash scripts/run.sh

# The Numba cache is warmed first, on 2 processes (the suite then compiles little, on one):
# 8 min 23 s in all from an empty cache against 9 min 18 s for pytest alone (docs/workflow.md).
test: setup
	$(VENV)/bin/python -m pytest -q $(PYTEST_ARGS)

# Generated data and outputs (all git-ignored); the venv and Numba cache stay.
clean:
	find data reports -mindepth 1 -maxdepth 1 ! -name README.md -exec rm -rf {} +
	rm -rf logs .snakemake
