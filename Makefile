# The two commands of the README.  Both create .venv on first use.
VENV := .venv
PY := $(VENV)/bin/python
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo museum-demo hpts-demo test lint typecheck bench

$(VENV)/.installed: pyproject.toml constraints.txt tools/setup.sh
	./tools/setup.sh

# the flagship: the night grocery, default parameters, the phone ringing at 73 s -- at
# home, just after Sara has told Jean she is expecting (tests/test_grocery_scenario.py
# reads the time here: the chat, the ring, the call to his mother, ending good_news)
demo: $(VENV)/.installed
	$(VENV)/bin/director run stories/night_grocery --event phone_ring@73 --out runs/night_grocery

museum-demo: $(VENV)/.installed
	$(VENV)/bin/director run stories/museum --out runs/museum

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
