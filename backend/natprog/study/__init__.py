"""The study: experiments, batches of seed-matched chains, assignment, sessions, export.

Functions here take a SQLAlchemy session and do one unit of work; the API routers and the
CLI are thin layers over them, and they commit only where a unit of work ends.
"""
