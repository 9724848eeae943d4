# The study server's image: the web app built in a Node stage, then the backend package (with
# the built app as its package data, natprog/web) on the CPU build of torch, with alembic.ini
# and db/migrations laid out as in the repository, so `natprog migrate` finds them. The same
# image runs the API (`natprog serve`) and the planner workers (`natprog worker`).
# Build from the repository root (docker-compose.yml does): docker build -f backend/Dockerfile .

# -- the web app (participant app and experimenter console) --------------------------------
FROM node:20-slim AS web
WORKDIR /web
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error
COPY frontend/ ./
RUN npm run build

# -- the server ---------------------------------------------------------------------------
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    ALEMBIC_CONFIG=/app/alembic.ini \
    NATPROG_DATA_DIR=/app/data

WORKDIR /app

# Torch first, pinned and from the CPU index: otherwise sentence-transformers pulls it from
# PyPI with several GB of CUDA libraries that a CPU-only server never uses.
RUN pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu

# The package (and the built app inside it) before the migrations, so that editing a
# migration does not reinstall it. A non-editable install: the server finds the app in its
# package data (NATPROG_FRONTEND_DIR overrides the location).
COPY backend/pyproject.toml backend/pyproject.toml
COPY backend/natprog backend/natprog
COPY --from=web /web/dist backend/natprog/web
RUN pip install ./backend

COPY alembic.ini alembic.ini
COPY db/migrations db/migrations

# Not root: the server needs to write only its data folder (the generated admin token).
RUN useradd --system --create-home --home-dir /home/natprog natprog \
    && mkdir -p /app/data && chown natprog /app/data
USER natprog

EXPOSE 8000
CMD ["natprog", "serve", "--host", "0.0.0.0", "--port", "8000"]
