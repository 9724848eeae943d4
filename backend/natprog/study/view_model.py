"""The base of every model the server answers with.

It sits in `study`, below `api`, so that the domain (study, prolific) can return its views as
the response models themselves: one field list, which the pydantic mypy plugin checks where a
view is built (issue 21 item 3). `natprog.api.responses.common` re-exports it."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

RESPONSE_CONFIG = ConfigDict(json_schema_serialization_defaults_required=True)
"""For every model the server sends: a field with a default is still always in the answer
(pydantic serialises it), so the response schema lists it as required and the generated
TypeScript type is not optional there. Request schemas are unaffected (FastAPI builds input
and output schemas apart): a client may still leave a defaulted field out of a request."""


class ResponseModel(BaseModel):
    """The base of every response model (see RESPONSE_CONFIG)."""

    model_config = RESPONSE_CONFIG
