"""The study server's settings: one object, read from environment variables.

Defaults give the embedded set-up (`make run`): a SQLite file under ./data and a local pool of
planner workers. Production sets DATABASE_URL to Postgres and a fixed admin token.
"""

from __future__ import annotations

import secrets
from decimal import Decimal
from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="", extra="ignore")

    database_url: str = Field(default="sqlite:///./data/natprog.db", alias="DATABASE_URL")
    admin_token: str = Field(default="", alias="NATPROG_ADMIN_TOKEN")
    public_base_url: str = Field(default="http://127.0.0.1:8000", alias="NATPROG_PUBLIC_URL")
    workers: int = Field(default=2, ge=1, le=64, alias="NATPROG_WORKERS")
    data_dir: Path = Field(default=Path("./data"), alias="NATPROG_DATA_DIR")
    sweep_seconds: float = Field(default=15.0, gt=0, alias="NATPROG_SWEEP_SECONDS")
    # Off in tests that do not need the model: the distance proposer then falls back to naive.
    embeddings: bool = Field(default=True, alias="NATPROG_EMBEDDINGS")
    # Each API process's database connections on Postgres: kept open, and opened beyond that
    # at peaks. A request holds one only inside one thread-pool call (a few ms), so 10 serve
    # hundreds of requests a second. Every process of a deployment counts against Postgres's
    # max_connections (100 by default): API processes × (pool + overflow) + 2 per planner
    # worker must stay below it (docs/scaling.md; `natprog serve` checks it at start).
    db_pool_size: int = Field(default=5, ge=1, le=500, alias="NATPROG_DB_POOL_SIZE")
    db_max_overflow: int = Field(default=5, ge=0, le=500, alias="NATPROG_DB_MAX_OVERFLOW")
    # How many of an API process's requests run their database work at once (each in a pool
    # thread). The threads share one interpreter lock, so more than a few at once interleave
    # in 5 ms slices and every request takes as long as the slowest; the rest wait their turn
    # on the event loop, holding neither a thread nor a connection. 4, not the thread pool's
    # 40 (docs/decisions.md D6).
    db_threads: int = Field(default=4, ge=1, le=500, alias="NATPROG_DB_THREADS")
    # How long a request waits for a free connection before it is answered 503.
    db_pool_timeout: float = Field(default=30.0, gt=0, alias="NATPROG_DB_POOL_TIMEOUT")
    # Planner searches on RQ workers (`natprog worker`) over this Redis; unset: a local pool.
    queue_url: str = Field(default="", alias="NATPROG_QUEUE_URL")
    # How much lower than the API's the planner's search processes' CPU priority is (os.nice):
    # the local pool's and RQ's workers', so that a machine running both keeps answering
    # participants while searches run.
    worker_nice: int = Field(default=10, ge=0, le=19, alias="NATPROG_WORKER_NICE")
    # The search processes in the kernel's idle class too (Linux): they then give way to the
    # API the moment it wakes, but on a saturated machine a search gets almost nothing and
    # runs out its budget. Off unless asked for: its gain is not yet shown as a series
    # (bench/RESULTS.md §20c).
    worker_idle: bool = Field(default=False, alias="NATPROG_WORKER_IDLE")
    # The built web app; unset: the copy packaged with natprog (natprog/web: in the image, or
    # in a wheel built after `make frontend`), else the checkout's frontend/dist.
    frontend_dir: Path | None = Field(default=None, alias="NATPROG_FRONTEND_DIR")
    # "json": one JSON object per log line (for a log collector); "text": for a terminal.
    log_format: Literal["text", "json"] = Field(default="text", alias="NATPROG_LOG_FORMAT")
    # uvicorn's access log, a line per request: off by default, since a line per request cost
    # 6% of the API's interpreter time (issue 20's profile) and the latency of every route is
    # in /metrics anyway; on to see each request (its query's identifiers are blanked).
    access_log: bool = Field(default=False, alias="NATPROG_ACCESS_LOG")
    # Prolific's API (natprog.prolific): on when a token is set.
    prolific_token: str = Field(default="", alias="NATPROG_PROLIFIC_TOKEN")
    prolific_api_url: str = Field(
        default="https://api.prolific.com", alias="NATPROG_PROLIFIC_API_URL"
    )
    prolific_currency: Literal["GBP", "USD"] = Field(
        default="GBP", alias="NATPROG_PROLIFIC_CURRENCY"
    )
    prolific_workspace_id: str = Field(default="", alias="NATPROG_PROLIFIC_WORKSPACE_ID")
    prolific_poll_seconds: float = Field(default=45.0, gt=0, alias="NATPROG_PROLIFIC_POLL_SECONDS")
    # The first retry's wait after a 429/5xx/timeout (doubling each time); tests shorten it.
    prolific_backoff: float = Field(default=1.0, ge=0, alias="NATPROG_PROLIFIC_BACKOFF")
    # A webhook delivery is refused (401) when its signed X-Prolific-Request-Timestamp is
    # further than this from the server's clock: a replayed old delivery cannot free a slot.
    prolific_webhook_window_seconds: float = Field(
        default=300.0, gt=0, alias="NATPROG_PROLIFIC_WEBHOOK_WINDOW_SECONDS"
    )
    # The Prolific project studies are created in (its id, or its title: created in the
    # webhook's workspace at publish when no project has that title). Empty: "natprog".
    prolific_project: str = Field(default="", alias="NATPROG_PROLIFIC_PROJECT")
    # How long Prolific's answer to "is this SESSION_ID a submission of this study for this
    # PROLIFIC_PID?" is reused for an entry (a refresh asks again only after this).
    prolific_verify_seconds: float = Field(
        default=60.0, ge=0, alias="NATPROG_PROLIFIC_VERIFY_SECONDS"
    )
    # Screened-out participants (the comprehension check not passed): empty, they are asked
    # to return the study; an amount (e.g. 0.20), their completion code carries Prolific's
    # FIXED_SCREEN_OUT_PAYMENT action and Prolific pays them that, for at most
    # NATPROG_PROLIFIC_SCREEN_OUT_SLOTS of them (Prolific pauses the study after that).
    prolific_screen_out_reward: Decimal | None = Field(
        default=None, ge=0, alias="NATPROG_PROLIFIC_SCREEN_OUT_REWARD"
    )
    prolific_screen_out_slots: int = Field(
        default=10, ge=1, alias="NATPROG_PROLIFIC_SCREEN_OUT_SLOTS"
    )

    @property
    def prolific_enabled(self) -> bool:
        return bool(self.prolific_token)

    # Rate limits (natprog.api.ratelimit): UI events per session, a burst then a steady rate,
    # counted in events and in payload bytes; failed admin-token attempts per client address
    # (a burst, refilled over 5 minutes).
    event_rate: float = Field(default=5.0, gt=0, alias="NATPROG_EVENT_RATE")
    event_burst: float = Field(default=60.0, ge=1, alias="NATPROG_EVENT_BURST")
    event_bytes_rate: float = Field(default=20_000.0, gt=0, alias="NATPROG_EVENT_BYTES_RATE")
    event_burst_bytes: float = Field(
        default=300_000.0, ge=10_000, alias="NATPROG_EVENT_BURST_BYTES"
    )
    admin_failures_burst: float = Field(default=10.0, ge=1, alias="NATPROG_ADMIN_FAILURES")
    # New entries per client address into an experiment not published on Prolific (one on
    # Prolific has each entry vouched for by Prolific instead): a burst, then a steady rate
    # per minute. Generous, so a lab running everyone through one address (or the load
    # test's 200 participants) is not refused; a script squatting on slots is slowed.
    entry_burst: float = Field(default=300.0, ge=1, alias="NATPROG_ENTRY_BURST")
    entry_per_minute: float = Field(default=120.0, gt=0, alias="NATPROG_ENTRY_PER_MINUTE")
    # The reverse proxies whose X-Forwarded-For / X-Forwarded-Proto are believed: their
    # addresses or networks, comma-separated ("*": any peer, never behind a public port).
    # Only a request from one of these has its client address taken from the header; from
    # any other peer the header is ignored. The rate limits count per client address, so
    # behind an untrusted proxy every participant would share the proxy's (README
    # "Deploying a study"). docker-compose.yml sets it to its Caddy's fixed address.
    trusted_proxies: str = Field(default="127.0.0.1", alias="NATPROG_TRUSTED_PROXIES")

    def resolved_frontend_dir(self) -> Path:
        """Where the built web app is served from (see `frontend_dir`)."""
        if self.frontend_dir is not None:
            return self.frontend_dir.resolve()
        packaged = Path(__file__).resolve().parent / "web"
        if (packaged / "index.html").is_file():
            return packaged
        return Path(__file__).resolve().parents[2] / "frontend" / "dist"

    def resolved_admin_token(self) -> str:
        """The admin token: the configured one, else one generated once and kept in data_dir."""
        if self.admin_token:
            return self.admin_token
        path = self.data_dir / "admin_token"
        if path.exists():
            return path.read_text().strip()
        self.data_dir.mkdir(parents=True, exist_ok=True)
        token = secrets.token_urlsafe(24)
        path.write_text(token)
        path.chmod(0o600)
        return token


@lru_cache
def get_settings() -> Settings:
    return Settings()
