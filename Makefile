# The two commands of the README.  Both create .venv on first use.
VENV := .venv
PY := $(VENV)/bin/python
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo hpts-demo test lint typecheck bench

$(VENV)/.installed: pyproject.toml constraints.txt tools/setup.sh
	./tools/setup.sh

demo: $(VENV)/.installed
	$(VENV)/bin/director run stories/museum/story.yaml --out runs/museum

hpts-demo: $(VENV)/.installed
	$(VENV)/bin/hpts run stories/behaviours/director.hpts --machine Director --duration 30 \
		--event dialogue_start@5 --event dialogue_end@15 --trace runs/director/trace.jsonl

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .

typecheck: $(VENV)/.installed
	$(PY) -m mypy

# the default run skips wall-clock tests and benchmarks (pytest marker `bench`)
test: $(VENV)/.installed lint typecheck
	$(PY) -m pytest -q -n 2 -p no:cacheprovider

bench: $(VENV)/.installed
	$(PY) -m pytest -q -p no:cacheprovider -m bench
