"""Database faults under a running API: the SQLite file deleted or damaged, PostgreSQL stopped.

What each test holds the server to: a database that cannot serve answers 503
``database_unavailable`` with ``Retry-After`` (never 500, never a 201 that is then lost);
``/readyz`` says so within a few seconds; a write answered 201/202 is there after a
restart; a damaged file stops the next start with one line that names it.  Every wait
is a bounded poll, nothing asserts on time.
"""

from __future__ import annotations

import os
import socket
import sqlite3
import subprocess
import sys
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

import httpx
import pytest
from sqlalchemy import create_engine, event, text

from apitools import ROOT, SMALL_ENV, SMALL_GRID, free_port, small_env
from planlab import cli_service
from planlab.service.settings import Settings
from planlab.service.store import DatabaseUnavailable, Store

DATABASE = "planlab.sqlite3"
PAGE = 4096
#: A bound on a server's start (a worker warms up its compiled kernels): generous, for a loaded machine.
START_TIMEOUT_S = 240.0


def wait_until(predicate, what: str, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while not (value := predicate()):
        assert time.monotonic() < deadline, f"not within {timeout:g} s: {what}"
        time.sleep(0.2)
    return value


def assert_refused(response: httpx.Response, *words: str) -> None:
    assert response.status_code == 503, (response.status_code, response.text)
    error = response.json()["error"]
    assert error["code"] == "database_unavailable" and response.headers["Retry-After"]
    assert all(word in error["message"] for word in words), error["message"]


def database_state(server) -> str | bool:
    """/readyz's database field when it reports the database unavailable, else False."""
    response = httpx.get(f"{server.url}/readyz", timeout=10)
    state = response.json()["database"]
    return response.status_code == 503 and state.startswith("unavailable") and state


def assert_start_fails_with_one_line(server, *words: str) -> str:
    """Start the server's command on its data: it must exit non-zero with one line on stderr."""
    run = subprocess.run([sys.executable, "-m", "planlab.cli_service", "api", "--host", "127.0.0.1",
                          "--port", str(free_port())], env=server.environment, cwd=ROOT, capture_output=True,
                         text=True, timeout=180)
    lines = run.stderr.strip().splitlines()
    assert run.returncode != 0 and len(lines) == 1, (run.returncode, run.stderr[-3000:])
    assert all(word in lines[0] for word in words), lines[0]
    return lines[0]


def checkpoint(path: Path) -> None:
    """Move the write-ahead log into the database file, so that damage to the file is damage to the data."""
    with sqlite3.connect(path) as connection:
        wait_until(lambda: connection.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchone()[0] == 0,
                   "a checkpoint without readers", timeout=30)
    connection.close()


def db(data_dir: Path, *args: str) -> int:
    """``planlab db ARGS`` in this process, on the SQLite database of ``data_dir``."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("PLANLAB_DATA_DIR", str(data_dir))
        patch.delenv("DATABASE_URL", raising=False)
        return cli_service.main(["db", *args])


def post_environment(server, **changes) -> httpx.Response:
    return httpx.post(f"{server.url}/environments", json=small_env(**changes), timeout=30)


def post_job(server, env_id: str | None = None) -> httpx.Response:
    body = {"planners": ["rg"], "grid": SMALL_GRID}
    body |= {"environment_id": env_id} if env_id else {"environment": small_env()}
    return httpx.post(f"{server.url}/jobs", json=body, timeout=30)


def test_deleted_file_refuses_writes_and_no_answered_write_is_lost(make_server, tmp_path):
    server = make_server(PLANLAB_WORKERS="1").start(timeout=START_TIMEOUT_S)
    database = server.data_dir / DATABASE
    env = post_environment(server, name="before")
    assert env.status_code == 201
    job = post_job(server, env.json()["id"])
    assert job.status_code == 202
    with server.client() as client:
        assert client.wait(job.json()["id"], timeout=120)["status"] == "succeeded"
    backup = tmp_path / "online.sqlite3"
    run = subprocess.run([sys.executable, "-m", "planlab.cli_service", "db", "backup", str(backup)],
                         env=server.environment, cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stderr  # taken while the API runs
    late = post_environment(server, name="after the backup")
    assert late.status_code == 201

    database.unlink()
    with ThreadPoolExecutor(8) as pool:  # a burst, as clients would: every one refused, none answered and lost
        burst = list(pool.map(lambda i: post_environment(server) if i % 2 else post_job(server), range(16)))
    for response in burst:
        assert_refused(response, str(database), "deleted")
    assert "deleted" in wait_until(lambda: database_state(server), "/readyz reports the deleted file", timeout=30)
    assert_refused(httpx.get(f"{server.url}/environments", timeout=30))  # reads too: 503, not 500
    assert not database.exists()  # no empty database created in its place
    server.stop()

    (rescued,) = server.data_dir.glob(DATABASE + ".rescued-*")
    assert_start_fails_with_one_line(server, str(database), str(rescued))
    assert db(server.data_dir, "restore", str(rescued)) == 0
    server.environment["PLANLAB_WORKERS"] = "0"  # the checks read only; no need to wait for a worker
    server.start(ready_status=503, timeout=START_TIMEOUT_S)
    with server.client() as client:
        stored = client.list_environments()
        assert sorted(item["name"] for item in stored["items"]) == ["after the backup", "before"]
        assert client.job(job.json()["id"])["status"] == "succeeded"
        assert client.result(job.json()["id"])["results"][0]["found"]
        assert client.jobs() and len(client.jobs()) == 1  # no refused write left a row

    # The online backup holds what was answered before it, and only that.
    restored = tmp_path / "restored"
    assert db(restored, "check", str(backup)) == 0
    assert db(restored, "restore", str(backup)) == 0
    store = Store(Settings(data_dir=restored).url)
    try:
        assert [item["name"] for item in store.list_environments()[0]] == ["before"]
        assert store.get_job(job.json()["id"])["status"] == "succeeded" and store.result(job.json()["id"])
    finally:
        store.close()


@pytest.mark.parametrize("where", ["middle", "header"])
def test_damaged_file_is_reported_refused_and_stops_the_next_start(make_server, where):
    # The header is looked at on every transaction; damaged pages only by the background check (or by SQLite
    # when it reads them): for the header, no background check that could find it first.
    interval = {"middle": "0.5", "header": "3600"}[where]
    server = make_server(PLANLAB_WORKERS="0", PLANLAB_DB_CHECK_INTERVAL_S=interval).start(
        ready_status=503, timeout=START_TIMEOUT_S)
    database = server.data_dir / DATABASE
    for index in range(40):  # pages of environments, so that the middle of the file is data
        assert post_environment(server, name=f"env-{index}").status_code == 201
    assert httpx.get(f"{server.url}/readyz", timeout=10).json()["database"] == "ok"
    checkpoint(database)
    pages = database.stat().st_size // PAGE
    assert pages >= 6, pages
    with database.open("r+b") as file:
        if where == "header":
            file.write(b"\xab" * 100)
        else:  # whole pages, from a third to two thirds of the file (the schema on page 1 stays)
            file.seek(pages // 3 * PAGE)
            file.write(b"\xab" * PAGE * (pages // 3))

    if where == "header":  # the next write is refused
        assert_refused(post_environment(server), str(database), "damaged")
    state = wait_until(lambda: database_state(server), "/readyz reports the damage", timeout=60)
    assert "damaged" in state and "restore a backup" in state
    assert_refused(post_environment(server), str(database), "damaged")
    assert_refused(httpx.get(f"{server.url}/environments", timeout=30), "damaged")
    server.stop()
    assert_start_fails_with_one_line(server, str(database), "damaged", "restore a backup")
    assert db(server.data_dir, "check") == 1


# -- the store alone, in this process: what the servers above rely on, each fault made exact


def test_deleted_sqlite_file_is_refused_and_what_it_held_is_saved(tmp_path):
    store = Store(Settings(data_dir=tmp_path).url)
    kept = store.create_environment(SMALL_ENV)
    (tmp_path / "planlab.sqlite3").unlink()
    with pytest.raises(DatabaseUnavailable, match="was deleted while the API ran") as refused:
        store.create_environment(SMALL_ENV)
    assert refused.value.code == "database_unavailable"
    with pytest.raises(DatabaseUnavailable):
        store.get_environment(kept["id"])  # sticky: reads too, until a restart
    store.close()
    assert not (tmp_path / "planlab.sqlite3").exists()  # no empty database in its place
    (rescued,) = tmp_path.glob("planlab.sqlite3.rescued-*")
    with sqlite3.connect(rescued) as copy:
        assert copy.execute("SELECT id FROM environments").fetchall() == [(kept["id"],)]
    copy.close()
    with pytest.raises(DatabaseUnavailable, match=str(rescued)):  # not a silent start on an empty database
        Store(Settings(data_dir=tmp_path).url)


def test_a_commit_into_a_file_deleted_meanwhile_is_not_answered(tmp_path):
    store = Store(Settings(data_dir=tmp_path).url)
    event.listen(store.engine, "commit", lambda connection: (tmp_path / "planlab.sqlite3").unlink(missing_ok=True))
    with pytest.raises(DatabaseUnavailable, match="deleted"):
        store.create_job("plan", {})
    store.close()


def test_answered_writes_commit_with_synchronous_full(tmp_path):
    store = Store(Settings(data_dir=tmp_path).url)
    levels = []
    event.listen(store.engine, "commit",
                 lambda connection: levels.append(connection.exec_driver_sql("PRAGMA synchronous").scalar()))
    job = store.create_job("plan", {})
    store.create_environment(SMALL_ENV)
    store.transition(job["id"], status="running")
    assert levels == [2, 2, 1]  # FULL for what a 201/202 answers, NORMAL for a job's own progress
    store.close()


def test_overwritten_header_refuses_the_next_write_even_from_a_warm_connection(tmp_path):
    store = Store(Settings(data_dir=tmp_path).url)
    for index in range(40):
        store.create_environment(SMALL_ENV | {"name": f"env-{index}"})
    checkpoint(tmp_path / DATABASE)
    store.list_environments()  # the pooled connection has page 1 cached: SQLite would not look at the file again
    with (tmp_path / DATABASE).open("r+b") as file:
        file.write(b"\xab" * 100)
    with pytest.raises(DatabaseUnavailable, match="header is overwritten"):
        store.create_environment(SMALL_ENV)
    store.close()


@pytest.mark.parametrize("offset", [0, 4 * 4096])
def test_damaged_sqlite_file_refuses_to_open_with_one_line(tmp_path, offset):
    store = Store(Settings(data_dir=tmp_path).url)
    for index in range(40):
        store.create_environment(SMALL_ENV | {"name": f"env-{index}"})
    store.close()  # the last connection checkpoints: the pages are in the file
    path = tmp_path / "planlab.sqlite3"
    with path.open("r+b") as file:
        file.seek(offset)
        file.write(b"\xab" * 4096 * 2)
    with pytest.raises(DatabaseUnavailable) as refused:
        Store(Settings(data_dir=tmp_path).url)
    message = refused.value.message
    assert str(path) in message and "damaged" in message and "restore a backup" in message and "\n" not in message


class Relay:
    """A TCP relay in front of PostgreSQL that can be cut as a stopped server is: every
    connection closed, new ones refused; then started again on the same port."""

    def __init__(self, upstream: tuple[str, int]):
        self.upstream = upstream
        self.port = free_port()
        self._sockets: list[socket.socket] = []
        self._lock = threading.Lock()
        self._running = threading.Event()
        self._listener: socket.socket | None = None

    def start(self) -> "Relay":
        listener = socket.socket()
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind(("127.0.0.1", self.port))
        listener.listen(64)
        listener.settimeout(0.2)
        self._listener = listener
        self._running.set()
        threading.Thread(target=self._accept, args=(listener,), daemon=True).start()
        return self

    def stop(self) -> None:
        self._running.clear()
        self._listener.close()
        with self._lock:
            cut, self._sockets = self._sockets, []
        for connection in cut:
            self._close(connection)

    def _accept(self, listener: socket.socket) -> None:
        while self._running.is_set():
            try:
                client, _ = listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            try:
                upstream = socket.create_connection(self.upstream, timeout=5)
            except OSError:
                client.close()
                continue
            client.settimeout(None)
            upstream.settimeout(None)
            with self._lock:
                self._sockets += [client, upstream]
            for source, target in ((client, upstream), (upstream, client)):
                threading.Thread(target=self._pump, args=(source, target), daemon=True).start()

    def _pump(self, source: socket.socket, target: socket.socket) -> None:
        try:
            while data := source.recv(65536):
                target.sendall(data)
        except OSError:
            pass
        self._close(source)
        self._close(target)

    @staticmethod
    def _close(connection: socket.socket) -> None:
        try:
            connection.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        connection.close()


@pytest.fixture
def postgres_schema(missing_service):
    """A URL of the test PostgreSQL in a schema of its own: skipped without PLANLAB_TEST_POSTGRES_URL,
    failed (not skipped) when it is set and the server is not usable."""
    url = os.environ.get("PLANLAB_TEST_POSTGRES_URL")
    if not url:
        missing_service("PLANLAB_TEST_POSTGRES_URL is not set (.ci/run starts one): no PostgreSQL to stop")
    schema = f"planlab_faults_{uuid.uuid4().hex[:8]}"
    admin = create_engine(Settings(database_url=url).url)
    try:
        with admin.begin() as connection:
            connection.execute(text(f"CREATE SCHEMA {schema}"))
    except Exception as error:
        admin.dispose()
        pytest.fail(f"PLANLAB_TEST_POSTGRES_URL is set but PostgreSQL is not usable: {error}")
    separator = "&" if "?" in url else "?"
    yield f"{url}{separator}options=-csearch_path%3D{schema}"
    with admin.begin() as connection:
        connection.execute(text(f"DROP SCHEMA {schema} CASCADE"))
    admin.dispose()


@pytest.mark.postgres
def test_postgres_stopped_is_503_and_recovers_without_a_restart(make_server, postgres_schema):
    parts = urlsplit(postgres_schema)
    relay = Relay((parts.hostname, parts.port or 5432)).start()
    server = make_server(PLANLAB_WORKERS="1")
    netloc = parts.netloc.rsplit("@", 1)[0] + "@" if "@" in parts.netloc else ""
    server.environment["DATABASE_URL"] = urlunsplit(parts._replace(netloc=f"{netloc}127.0.0.1:{relay.port}"))
    try:
        server.start(timeout=START_TIMEOUT_S)
        before = post_environment(server, name="before")
        assert before.status_code == 201

        relay.stop()
        assert_refused(post_environment(server), "unavailable")
        assert_refused(post_job(server), "unavailable")
        assert_refused(post_job(server, before.json()["id"]), "unavailable")
        assert wait_until(lambda: database_state(server), "/readyz reports PostgreSQL down", timeout=30)

        relay.start()
        wait_until(lambda: httpx.get(f"{server.url}/readyz", timeout=10).status_code == 200,
                   "/readyz ok again", timeout=60)
        after = post_environment(server, name="after")
        assert after.status_code == 201
        job = post_job(server, after.json()["id"])
        assert job.status_code == 202
        with server.client() as client:
            assert client.wait(job.json()["id"], timeout=120)["status"] == "succeeded"
            assert sorted(item["name"] for item in client.list_environments()["items"]) == ["after", "before"]
    finally:
        server.stop()
        relay.stop()
