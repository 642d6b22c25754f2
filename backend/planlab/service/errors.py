"""Refusals of the service, each with a machine-readable ``code`` and the ``field`` it is about.

The API maps each class to its HTTP status; the CLI prints the message.
"""

from __future__ import annotations

from ..core.errors import InvalidInput, PlanlabError
from ..core.errors import TooLarge as CoreTooLarge


class ServiceError(PlanlabError):
    code = "error"

    def __init__(self, message: str, field: str | None = None, code: str | None = None):
        super().__init__(message)
        self.message = message
        self.field = field
        if code:
            self.code = code


class NotFound(ServiceError):
    code = "not_found"


class Conflict(ServiceError):
    code = "conflict"


class TooLarge(ServiceError):
    code = "too_large"


class TooBusy(ServiceError):
    code = "too_many_jobs"


class Unavailable(ServiceError):
    code = "no_workers"


def refine(error: InvalidInput) -> ServiceError:
    """An InvalidInput as a service refusal: over a size limit is TooLarge, else invalid."""
    if isinstance(error, CoreTooLarge):
        return TooLarge(str(error), error.field)
    return ServiceError(str(error), error.field, code="invalid_input")
