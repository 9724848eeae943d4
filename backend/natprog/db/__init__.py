"""Persistence: SQLAlchemy 2 models, engines and sessions (SQLite or Postgres)."""

from natprog.db import models
from natprog.db.base import Base, make_engine, session_factory

__all__ = ["Base", "make_engine", "models", "session_factory"]
