"""Keep personal identifiers out of the server's access log.

Participants arrive at `/study/<id>?PROLIFIC_PID=…&STUDY_ID=…&SESSION_ID=…`, and uvicorn's
access log prints each request's path with its query string: every participant's Prolific
ID ended up in the log, which is kept and shared far more loosely than the study's data.
The filter below blanks the values of those parameters (and of any token) before the line
is written.
"""

from __future__ import annotations

import logging
import re

SENSITIVE = ("prolific_pid", "study_id", "session_id", "pid", "token", "access_token")
_PARAM = re.compile(
    r"(?P<key>[?&](?:" + "|".join(SENSITIVE) + r"))=(?P<value>[^&#\s]*)", re.IGNORECASE
)


def scrub(target: str) -> str:
    """`target` with the values of sensitive query parameters replaced by `…`."""
    if "?" not in target:
        return target
    return _PARAM.sub(lambda m: f"{m.group('key')}=…", target)


class ScrubQuery(logging.Filter):
    """For uvicorn's access log, whose record args are (client, method, path, version,
    status); any other record has its message scrubbed as a whole."""

    def filter(self, record: logging.LogRecord) -> bool:
        args = record.args
        if isinstance(args, tuple) and len(args) >= 3 and isinstance(args[2], str):
            record.args = (*args[:2], scrub(args[2]), *args[3:])
        elif isinstance(record.msg, str) and "?" in record.msg and not args:
            record.msg = scrub(record.msg)
        return True


def scrub_access_log() -> None:
    """Install the filter on uvicorn's access logger (once)."""
    logger = logging.getLogger("uvicorn.access")
    if not any(isinstance(f, ScrubQuery) for f in logger.filters):
        logger.addFilter(ScrubQuery())
