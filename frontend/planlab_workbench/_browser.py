"""The page's address: the ``?env=<id>`` a tab opens with, and the one it shows once an environment is open.

viser's public API (1.1) reaches the browser through the scene, the GUI, the camera,
notifications, file downloads, renders and :attr:`viser.ClientHandle.local_storage`, but it
has no call that reads or writes the page's URL, nor one that runs a line of script in one
client's page. :func:`run_javascript` is therefore the workbench's one use of a private
viser name; everything else here is public API.
"""

from __future__ import annotations

import json

import viser

#: How long a tab waits for its browser to say which ``?env=`` its URL asks for. The browser answers once it has
#: handled every message sent before the question, which takes seconds in a busy browser (software WebGL,
#: plotly's script); a tab that closes ends the wait at once.
URL_ANSWER_TIMEOUT_S = 60.0


def run_javascript(client: viser.ClientHandle, source: str) -> None:
    """Run ``source`` in the client's page.

    The one private use of viser in the workbench: viser 1.1 has no public call for it, so this queues the
    message that viser itself sends to load plotly's script (``viser._gui_api``). Replace it when viser gains one.
    """
    from viser import _messages  # private: see above

    client._websock_connection.queue_message(_messages.RunJavascriptMessage(source=source))


def requested_env_id(client: viser.ClientHandle, timeout: float = URL_ANSWER_TIMEOUT_S) -> str | None:
    """The ``?env=<id>`` of the page's URL, read through the browser's localStorage (None without one).

    The key is the tab's own: the tabs of one browser share its localStorage, and two tabs opening at
    once must not read each other's URL. The script writes the key under the ``viser-user:`` prefix that
    :attr:`viser.ClientHandle.local_storage` reads with ``get_item`` (a prefix viser calls an implementation
    detail): the answer comes back through the public call."""
    key = f"planlab-env-{client.client_id}"
    run_javascript(client, f"localStorage.setItem('viser-user:{key}', "
                           "new URLSearchParams(window.location.search).get('env') || '');")
    try:
        value = client.local_storage.get_item(key, timeout=timeout)
    except (RuntimeError, TimeoutError):  # the tab closed, or a browser that never answers
        return None
    client.local_storage.remove_item(key)
    return value or None


def show_env_id(client: viser.ClientHandle, env_id: str | None) -> None:
    """Put ``?env=<id>`` into the address bar (``?`` alone without one), so that the URL is shareable."""
    query = f"?env={env_id}" if env_id else "?"
    run_javascript(client, f"window.history.replaceState(null, '', window.location.pathname + {json.dumps(query)});")
