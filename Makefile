# Everything a fresh machine needs is installed by these targets.
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
STAMP := $(VENV)/.installed

.PHONY: run test lint bench demo clean

$(STAMP): backend/pyproject.toml
	python3 -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	# The CPU build of torch lies on this disk; install it first and pinned so that
	# sentence-transformers does not pull several GB of CUDA wheels.
	$(PIP) install --quiet torch==2.13.0
	$(PIP) install --quiet -e 'backend[test]'
	touch $(STAMP)

# The embedded default: SQLite under ./data, local planner workers, on 127.0.0.1:8000.
run: $(STAMP)
	$(VENV)/bin/natprog serve --migrate --demo --host 127.0.0.1 --port 8000

demo: $(STAMP)
	$(VENV)/bin/natprog demo

test: $(STAMP)
	$(VENV)/bin/ruff check backend bench
	$(VENV)/bin/ruff format --check backend bench
	cd backend && ../$(PY) -m pytest

lint: $(STAMP)
	$(VENV)/bin/ruff check backend bench
	$(VENV)/bin/ruff format --check backend bench

bench: $(STAMP)
	$(PY) bench/run_all.py

clean:
	rm -rf $(VENV)
