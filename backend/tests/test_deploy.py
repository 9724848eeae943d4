"""The Docker deployment (docker-compose.yml, backend/Dockerfile), checked without an engine.

No Docker engine is available to build or run the image, so these tests check what can be
checked: that docker-compose accepts the file (when the binary is installed), and — always —
that the services start in the right order with the right commands and settings, and that
the Dockerfile copies what `natprog migrate` and the package need from paths that exist.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
COMPOSE = REPO / "docker-compose.yml"
DOCKERFILE = REPO / "backend" / "Dockerfile"
DATABASE_URL = "postgresql+psycopg://natprog:natprog@db:5432/natprog"


def check_services(config: dict[str, Any]) -> None:
    """The structure DESIGN.md §7 asks for: Postgres, then migrations, then the server."""
    services = config["services"]
    assert set(services) == {"db", "migrate", "app"}

    db = services["db"]
    assert db["image"] == "postgres:15"
    assert "pg_isready" in " ".join(db["healthcheck"]["test"])
    [volume] = db["volumes"]
    name, target = str(volume).split(":")[:2]
    assert target == "/var/lib/postgresql/data"
    assert name in config["volumes"]  # a named volume, not a host folder

    migrate, app = services["migrate"], services["app"]
    assert migrate["command"] == ["natprog", "migrate"]
    assert migrate["depends_on"] == {"db": {"condition": "service_healthy"}}
    assert app["command"] == ["natprog", "serve", "--host", "0.0.0.0", "--port", "8000"]
    assert app["depends_on"] == {"migrate": {"condition": "service_completed_successfully"}}
    for service in (migrate, app):
        assert service["environment"]["DATABASE_URL"] == DATABASE_URL
        assert service["image"] == "natprog:latest"
        build = service["build"]
        assert (REPO / build["context"]).resolve() == REPO  # relative to the compose file
        assert (REPO / build["dockerfile"]).resolve() == DOCKERFILE
    ports = [
        str(p["target"]) if isinstance(p, dict) else str(p).split(":")[-1] for p in app["ports"]
    ]
    assert ports == ["8000"]


def test_compose_file_structure() -> None:
    config = yaml.safe_load(COMPOSE.read_text())
    check_services(config)
    token = config["services"]["app"]["environment"]["NATPROG_ADMIN_TOKEN"]
    assert re.fullmatch(r"\$\{NATPROG_ADMIN_TOKEN(:\?[^}]*)?\}", token), token


def _compose(*args: str, token: str | None) -> subprocess.CompletedProcess[str]:
    binary = shutil.which("docker-compose")
    if binary is None:
        pytest.skip("docker-compose is not installed (the structure is checked above)")
    env = {k: v for k, v in os.environ.items() if k != "NATPROG_ADMIN_TOKEN"}
    if token is not None:
        env["NATPROG_ADMIN_TOKEN"] = token
    return subprocess.run(
        [binary, "-f", str(COMPOSE), *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_docker_compose_accepts_the_file() -> None:
    quiet = _compose("config", "-q", token="a-token")
    assert quiet.returncode == 0, quiet.stderr
    resolved = _compose("config", token="a-token")
    assert resolved.returncode == 0, resolved.stderr
    config = yaml.safe_load(resolved.stdout)
    check_services(config)
    assert config["services"]["app"]["environment"]["NATPROG_ADMIN_TOKEN"] == "a-token"


def test_docker_compose_refuses_to_start_without_an_admin_token() -> None:
    result = _compose("config", "-q", token=None)
    assert result.returncode != 0
    assert "NATPROG_ADMIN_TOKEN" in result.stderr


def _instructions() -> list[tuple[str, str]]:
    text = DOCKERFILE.read_text().replace("\\\n", " ")
    lines = [line.strip() for line in text.splitlines()]
    return [
        (line.split(None, 1)[0].upper(), line.split(None, 1)[1])
        for line in lines
        if line and not line.startswith("#")
    ]


def test_dockerfile_installs_cpu_torch_then_the_package_and_the_migrations() -> None:
    steps = _instructions()
    assert steps[0] == ("FROM", "python:3.11-slim")
    runs = [arg for op, arg in steps if op == "RUN"]
    torch = next(i for i, r in enumerate(runs) if "torch==" in r)
    assert runs[torch] == (
        "pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu"
    )
    package = next(i for i, r in enumerate(runs) if r.startswith("pip install ./backend"))
    assert torch < package
    pinned = re.search(r"torch==([\d.]+)", (REPO / "Makefile").read_text())
    assert pinned is not None and f"torch=={pinned.group(1)}" in runs[torch]
    copies = {dest: src for op, arg in steps if op == "COPY" for src, dest in [arg.split()]}
    assert copies["alembic.ini"] == "alembic.ini"
    assert copies["db/migrations"] == "db/migrations"
    for src in copies.values():
        assert (REPO / src).exists(), src
    workdir = next(arg for op, arg in steps if op == "WORKDIR")
    env = next(arg for op, arg in steps if op == "ENV")
    assert f"ALEMBIC_CONFIG={workdir}/alembic.ini" in env


def test_dockerignore_lets_every_copied_path_through() -> None:
    ignore = (REPO / ".dockerignore").read_text().splitlines()
    allowed = {line[1:] for line in ignore if line.startswith("!")}
    copied = {arg.split()[0] for op, arg in _instructions() if op == "COPY"}
    assert copied <= allowed
    assert "*" in ignore  # everything else (.venv, .git, data) stays out of the context
