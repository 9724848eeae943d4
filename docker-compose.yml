# Production-like deployment (DESIGN.md §7): Postgres, the migrations as a step of their own
# that must succeed before the server starts, and the server on port 8000.
#
#   NATPROG_ADMIN_TOKEN=… docker-compose up -d --build
#
# (or put NATPROG_ADMIN_TOKEN=… in a .env file beside this one, which compose reads).

# One image for both steps, built from the repository root.
x-app-build: &app-build
  context: .
  dockerfile: backend/Dockerfile

x-database-url: &database-url postgresql+psycopg://natprog:natprog@db:5432/natprog

services:
  db:
    image: postgres:15
    environment:
      POSTGRES_USER: natprog
      POSTGRES_PASSWORD: natprog
      POSTGRES_DB: natprog
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U natprog -d natprog"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  migrate:
    build: *app-build
    image: natprog:latest
    command: ["natprog", "migrate"]
    environment:
      DATABASE_URL: *database-url
    depends_on:
      db:
        condition: service_healthy
    restart: "no"

  app:
    build: *app-build
    image: natprog:latest
    command: ["natprog", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      DATABASE_URL: *database-url
      # Required: without a fixed token every container would generate one of its own.
      NATPROG_ADMIN_TOKEN: ${NATPROG_ADMIN_TOKEN:?set NATPROG_ADMIN_TOKEN (the admin API token)}
      NATPROG_PUBLIC_URL: ${NATPROG_PUBLIC_URL:-http://localhost:8000}
      NATPROG_WORKERS: ${NATPROG_WORKERS:-2}
    ports:
      - "8000:8000"
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      test:
        - CMD
        - python
        - -c
        - import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=3)
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 60s
    restart: unless-stopped

volumes:
  pgdata:
