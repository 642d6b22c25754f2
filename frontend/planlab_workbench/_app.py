"""The workbench server: one viser server, one :class:`~._session.Session` per browser tab."""

from __future__ import annotations

import logging
import threading

import viser

from ._api import ApiLink
from ._session import Session

log = logging.getLogger(__name__)


class Workbench:
    """The viser page for a planlab API at ``api_url``.

    ::

        bench = Workbench("http://127.0.0.1:8000", port=0)
        bench.start(); print(bench.url); bench.stop()
    """

    def __init__(self, api_url: str, host: str = "127.0.0.1", port: int = 8080, token: str | None = None):
        self.api_url = api_url
        self.host = host
        self.requested_port = port
        self.link = ApiLink(api_url, token=token)
        self.server: viser.ViserServer | None = None
        self.sessions: dict[int, Session] = {}
        self._lock = threading.Lock()

    @property
    def port(self) -> int:
        assert self.server is not None, "start() the workbench first"
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        return f"http://{host}:{self.port}"

    def start(self) -> "Workbench":
        self.link.start()
        self.server = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False)
        self.server.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        self.server.scene.set_up_direction("+z")
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        return self

    def stop(self) -> None:
        with self._lock:
            sessions, self.sessions = list(self.sessions.values()), {}
        for session in sessions:
            session.close()
        if self.server is not None:
            self.server.stop()
        self.link.stop()

    def session(self, client_id: int | None = None) -> Session | None:
        """The session of a tab (the newest one when no id is given); tests read its state."""
        with self._lock:
            if client_id is not None:
                return self.sessions.get(client_id)
            return self.sessions[max(self.sessions)] if self.sessions else None

    def _connect(self, client: viser.ClientHandle) -> None:
        session = Session(client, self.link)
        with self._lock:
            # viser runs the connect and disconnect callbacks on its thread pool: a tab closed while its session
            # was being built has been disconnected already (viser drops a client from get_clients() before its
            # disconnect callbacks run), and its session would never be closed.
            if self.server is None or client.client_id not in self.server.get_clients():
                gone = True
            else:
                gone = False
                self.sessions[client.client_id] = session
        if gone:
            session.close()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()
