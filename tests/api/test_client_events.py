"""``Client.events`` never waits for ever: a silent stream is a timeout, a broken one "unreachable"."""

from __future__ import annotations

import socket
import threading

import pytest

from planlab.client import ApiError, Client


def silent_server(after: bytes) -> tuple[str, threading.Event]:
    """A socket that answers the event stream's headers, sends ``after``, then says nothing."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    done = threading.Event()

    def serve():
        connection, _ = listener.accept()
        connection.recv(65536)
        connection.sendall(b"HTTP/1.1 200 OK\r\ncontent-type: text/event-stream\r\ntransfer-encoding: chunked\r\n\r\n"
                           + after)
        done.wait(60)  # longer than the test waits: only the client's timeout ends the stream
        connection.close()
        listener.close()

    threading.Thread(target=serve, daemon=True).start()
    return f"http://127.0.0.1:{listener.getsockname()[1]}", done


def test_a_silent_event_stream_raises_a_timeout_after_silence_s():
    event = b'data: {"status": "running", "progress": 0.5}\n\n'
    url, done = silent_server(f"{len(event):x}\r\n".encode() + event + b"\r\n")
    seen = []
    with Client(url) as client, pytest.raises(ApiError) as raised:
        for job in client.events("job", silence_s=0.5):
            seen.append(job)
    done.set()
    assert raised.value.status == 0 and raised.value.code == "timeout" and "silent for 0.5 s" in raised.value.message
    assert seen == [{"status": "running", "progress": 0.5}]  # what came before the silence is delivered


def test_an_unreachable_server_is_reported_as_such():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with Client(f"http://127.0.0.1:{port}") as client, pytest.raises(ApiError) as raised:
        list(client.events("job"))
    assert raised.value.status == 0 and raised.value.code == "unreachable"
