"""The study server's HTTP API (FastAPI): thin routers over `natprog.study`."""
