"""planlab's side effects: the store (SQLAlchemy), the C-space cache, the executors
(local process pool or Dask) and the job lifecycle.  The API and the CLI both go
through :class:`~planlab.service.app.Service`, so a job behaves the same from a script,
the browser or the command line."""

from .app import Service
from .errors import Conflict, NotFound, ServiceError, TooBusy, TooLarge, Unavailable
from .settings import Settings

__all__ = ["Service", "Settings", "ServiceError", "NotFound", "Conflict", "TooLarge", "TooBusy", "Unavailable"]
