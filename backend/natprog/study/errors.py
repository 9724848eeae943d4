"""Errors of the study layer, each mapped by the API to one HTTP status with its message."""


class StudyError(Exception):
    """`code`, when set, names the case for clients that must react to it (not just show it)."""

    status = 400

    def __init__(self, message: str, code: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.code = code


class NotFound(StudyError):
    status = 404


class Conflict(StudyError):
    """The request is valid but not now: wrong phase, a job already running, time is up."""

    status = 409


class Invalid(StudyError):
    status = 422


class Forbidden(StudyError):
    status = 403


class Unauthorized(StudyError):
    status = 401


class Unavailable(StudyError):
    """A service the request needs (the search queue) is down; nothing was changed."""

    status = 503
