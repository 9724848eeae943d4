# Everything a fresh machine needs is installed by these targets.
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
UV := $(VENV)/bin/uv
STAMP := $(VENV)/.installed
# The CPU build of torch lies on this disk (pip's find-links, /etc/pip.conf).
WHEELS := /opt/wheels

.PHONY: run test lint bench demo clean frontend test-backend test-fast test-frontend test-e2e client lint-frontend redis deploy-tools bench-tools tools install

# uv resolves and downloads in parallel: the same 111 packages, same versions, in 38 s here where
# pip took 16 min on the same loaded machine (bench/RESULTS.md §18b). It is told to use the
# system's certificates (this network's TLS goes through its own CA) and the wheel folder. Torch
# is pinned with its local version so that neither sentence-transformers nor PyPI's build pulls
# several GB of CUDA wheels.
$(STAMP): backend/pyproject.toml
	python3 -m venv $(VENV)
	$(PIP) install --quiet uv==0.13.15
	$(UV) pip install --quiet --system-certs --python $(PY) --find-links $(WHEELS) \
		'torch==2.13.0+cpu' -e 'backend[test]'
	touch $(STAMP)

# The web app (participant app + experimenter console), served by the API server.
FRONTEND_SRC := $(shell find frontend/src frontend/public frontend/scripts -type f -not -path '*/blockly-media/*' 2>/dev/null) frontend/index.html frontend/package.json frontend/vite.config.ts
frontend/node_modules/.installed: frontend/package-lock.json
	cd frontend && npm ci --no-audit --no-fund --loglevel=error
	touch $@

frontend/dist/index.html: frontend/node_modules/.installed $(FRONTEND_SRC)
	cd frontend && npm run build --silent

frontend: frontend/dist/index.html

# Playwright without its browsers (the system Chromium is used), as e2e/run.sh installs it; npm
# writes .package-lock.json last, and run.sh skips its own npm ci while it is newer than the lock.
e2e/node_modules/.package-lock.json: e2e/package-lock.json
	cd e2e && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error

# The embedded default: SQLite under ./data, local planner workers, on 127.0.0.1:8000.
run: $(STAMP) frontend
	$(VENV)/bin/natprog serve --migrate --demo --host 127.0.0.1 --port 8000

demo: $(STAMP)
	$(VENV)/bin/natprog demo

# The tests' Python processes keep their compiled modules. This machine's environment sets
# PYTHONDONTWRITEBYTECODE, so every process of a run (two xdist workers, each planner worker,
# every CLI, server and simulation started by a test, the e2e server) compiled torch,
# transformers, SQLAlchemy, FastAPI and natprog from source again: 2.3 s of CPU for the app's
# imports alone, 16 s for the embedding model's where 8 s do with compiled modules (test-fast:
# 223 s of CPU before this and the tests' own cuts, 131 s after; bench/RESULTS.md §18b). The
# cache lives under .venv, so that the source tree stays clean and `make clean` removes it.
PYCACHE := $(abspath $(VENV))/pycache
PY_TESTS := test test-backend test-fast test-frontend test-e2e
$(PY_TESTS): export PYTHONDONTWRITEBYTECODE :=
$(PY_TESTS): export PYTHONPYCACHEPREFIX := $(PYCACHE)

# Everything, in four steps (bench/RESULTS.md §18b and §18c have the measured times):
# 1. the installs at once: uv, the two npm ci and apt mostly wait on the network;
# 2. the backend suite, with the web app's build beside it (its ~30 s of CPU has no test
#    timing to upset);
# 3. the frontend's checks and unit tests, then 4. the end-to-end run, each alone: the run is
#    CPU-bound, and beside the backend suite each made it longer by more than its own time
#    (the frontend's checks 5:35 -> 7:00; e2e 6:20 -> 10:10), while e2e's performance figures
#    want the machine to themselves.
# -O keeps each part's output together instead of interleaving pytest's and npm's lines.
test:
	$(MAKE) --no-print-directory -j4 -O install
	$(MAKE) --no-print-directory -j2 -O test-backend frontend
	$(MAKE) --no-print-directory test-frontend
	$(MAKE) --no-print-directory test-e2e

# What `make test` needs installed, in parallel (`make -j4 install`).
install: $(STAMP) frontend/node_modules/.installed e2e/node_modules/.package-lock.json redis deploy-tools

test-backend: $(STAMP) redis deploy-tools
	$(VENV)/bin/ruff check backend bench
	$(VENV)/bin/ruff format --check backend bench
	cd backend && ../$(VENV)/bin/mypy  # config in backend/pyproject.toml: 0 errors
	cd backend && ../$(PY) -m pytest $(PYTEST_PARALLEL)

# Two xdist workers, each with its own SQLite files and Postgres databases; the tests that use
# Redis share one group, run in order in one worker (tests/conftest.py).
PYTEST_PARALLEL := -n 2 --dist loadgroup --no-loadscope-reorder

# The quick loop while editing: SQLite only, no Redis, no server processes, nothing slow
# (markers from tests/conftest.py). `make test` still runs everything.
test-fast: $(STAMP)
	cd backend && ../$(PY) -m pytest $(PYTEST_PARALLEL) -m "not postgres and not redis and not e2e and not slow"

# Debian's packages the tests use, the missing ones in one apt-get (two at once, as under
# make -j, would fight over dpkg's lock): redis-server for the planner-queue tests, caddy and
# docker-compose for tests/test_deploy.py, chromium for the end-to-end run.
DEBS := redis-server caddy docker-compose chromium
tools:
	@missing=$$(for c in $(DEBS); do command -v $$c >/dev/null || echo $$c; done); \
	if [ -n "$$missing" ]; then apt-get update -qq && apt-get install -y -qq $$missing >/dev/null; fi

# The planner-queue tests use the Redis at 127.0.0.1:6379 (databases 1-3 and 5; the
# benchmarks use 4, 6 and 12) and start redis-servers of their own: start one if none answers.
redis: tools
	redis-cli -p 6379 ping >/dev/null 2>&1 || redis-server --port 6379 --save '' --daemonize yes

# tests/test_deploy.py checks docker-compose.yml and the Caddyfile with the real tools.
deploy-tools: tools

test-frontend: $(STAMP) frontend/node_modules/.installed
	cd frontend && bash scripts/check-client.sh
	cd frontend && npm run typecheck --silent && npm run lint --silent && npm test --silent

# The typed API client (frontend/src/client) from the server's OpenAPI schema, dumped from the
# FastAPI app (no server needed). test-frontend and lint fail while it is stale.
client: $(STAMP) frontend/node_modules/.installed
	cd frontend && bash scripts/gen-client.sh

lint-frontend: $(STAMP) frontend/node_modules/.installed
	cd frontend && bash scripts/check-client.sh
	cd frontend && npm run typecheck --silent && npm run lint --silent

# End-to-end: the real server on SQLite, driven by Playwright in the system Chromium.
test-e2e: $(STAMP) frontend tools e2e/node_modules/.package-lock.json
	bash e2e/run.sh

lint: $(STAMP) lint-frontend
	$(VENV)/bin/ruff check backend bench
	$(VENV)/bin/ruff format --check backend bench
	cd backend && ../$(VENV)/bin/mypy  # config in backend/pyproject.toml: 0 errors

bench: $(STAMP) bench-tools
	$(PY) bench/run_all.py

# tcpdump: the load tests' wire clock (bench/loadtest/wire.py).
bench-tools: redis
	command -v tcpdump >/dev/null || (apt-get update -qq && apt-get install -y -qq tcpdump >/dev/null)

clean:
	rm -rf $(VENV)
