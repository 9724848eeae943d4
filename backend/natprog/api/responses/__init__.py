"""Response models: the declared shape of every answer the API gives.

Request bodies live in `natprog.api.schemas`; these modules hold what comes back, so the
OpenAPI schema (and the TypeScript client generated from it) describes every operation,
including its error answers (`common.errors`).
"""
