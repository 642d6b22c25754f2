"""What every tab of the workbench's panel shares: its session, and callbacks that never raise into viser."""

from __future__ import annotations

import functools
import logging
from typing import TYPE_CHECKING

from planlab.client import ApiError

if TYPE_CHECKING:
    from ._session import Session

log = logging.getLogger(__name__)


def guarded(method):
    """Run a GUI callback, turning API errors into notifications instead of stack traces.

    For methods of a :class:`Tab` or of the session: both have ``notify`` and ``show_api_error``."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except ApiError as error:
            self.show_api_error(error)
        except Exception as error:  # a bug must not kill the tab; show it and log it
            log.exception("workbench callback %s failed", method.__name__)
            self.notify("Workbench error", f"{type(error).__name__}: {error}", color="red")
        return None

    return wrapper


class Tab:
    """One tab of the panel: it builds its inputs in ``__init__`` (inside viser's tab context) and owns them."""

    def __init__(self, session: "Session"):
        self.session = session
        self.gui = session.client.gui

    def notify(self, *args, **kwargs):
        return self.session.notify(*args, **kwargs)

    def show_api_error(self, error: ApiError) -> None:
        self.session.show_api_error(error)

    def adopt(self, environment: dict) -> None:
        """An environment was opened: set this tab's inputs for it (under the session's lock, quietly)."""
