# The study server's image: the backend package on the CPU build of torch, with alembic.ini and
# db/migrations laid out as in the repository, so `natprog migrate` finds them.
# Build from the repository root (docker-compose.yml does): docker build -f backend/Dockerfile .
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

# The package before the migrations, so that editing a migration does not reinstall it.
COPY backend/pyproject.toml backend/pyproject.toml
COPY backend/natprog backend/natprog
RUN pip install ./backend

COPY alembic.ini alembic.ini
COPY db/migrations db/migrations

# Not root: the server needs to write only its data folder (the generated admin token).
RUN useradd --system --create-home --home-dir /home/natprog natprog \
    && mkdir -p /app/data && chown natprog /app/data
USER natprog

EXPOSE 8000
CMD ["natprog", "serve", "--host", "0.0.0.0", "--port", "8000"]
