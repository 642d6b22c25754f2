"""The store: environments and jobs in SQLite (default, WAL) or PostgreSQL.

Every method is one transaction; rows leave the store as plain dicts, so nothing
outside this module touches a session.  Job transitions are conditional on the job
not having ended yet, so a late event of a worker never overwrites a cancellation.

A database that cannot serve is a :class:`DatabaseUnavailable` (the API answers 503
``database_unavailable`` with ``Retry-After``), never an internal error: PostgreSQL
unreachable (transient: the pool reconnects once it is back), or a SQLite file that was
deleted, replaced or damaged under the running service (sticky until a restart).  The
SQLite file is watched cheaply on every transaction (its inode and its header, a few
µs) and checked with ``PRAGMA quick_check`` at start-up and every
``PLANLAB_DB_CHECK_INTERVAL_S`` in the background, each check bounded in time.  A write
is answered only if its commit is durable: ``synchronous=FULL`` for the commits that
answer a write (WAL with ``NORMAL`` may lose the last commits on a power loss), and the
file's identity is checked again after the commit, so a commit that went into a
deleted file is refused instead of answered.  While the service runs it holds the file
open, so when it is deleted, what was committed is saved beside it (``.rescued-*``).
"""

from __future__ import annotations

import logging
import os
import sqlite3
import threading
import time
import uuid
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Iterator

from alembic import command
from alembic.config import Config
from sqlalchemy import create_engine, event, func, select, text, update
from sqlalchemy.engine import Engine
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from sqlalchemy.orm import Session, sessionmaker

from .errors import Conflict, NotFound, Unavailable
from .models import EnvironmentRow, JobResultRow, JobRow

log = logging.getLogger("planlab.store")

MIGRATIONS = Path(__file__).with_name("migrations")
TERMINAL = ("succeeded", "failed", "cancelled")
UNFINISHED = ("queued", "running")

SQLITE_PREFIX = "sqlite:///"
SQLITE_MAGIC = b"SQLite format 3\x00"
#: SQLite's primary result codes of a damaged file: SQLITE_CORRUPT and SQLITE_NOTADB.
SQLITE_DAMAGED_CODES = (11, 26)
#: Suffix of the copy saved when the database file is deleted under the running service.
RESCUED_SUFFIX = ".rescued-"
#: Time budgets of ``PRAGMA quick_check`` (s): at start-up (a large file may take a while), in the background.
STARTUP_CHECK_BUDGET_S = 60.0
BACKGROUND_CHECK_BUDGET_S = 5.0
#: How long a PostgreSQL connection attempt may take before the request is answered 503.
CONNECT_TIMEOUT_S = 5
RESTORE_HINT = "stop the API and restore a backup (planlab db restore BACKUP; docs/api.md, Backup and restore)"


class DatabaseUnavailable(Unavailable):
    """The database cannot serve now: unreachable, or its file deleted, replaced or damaged (503)."""

    code = "database_unavailable"


def sqlite_path(url: str) -> Path | None:
    """The file of a ``sqlite:///`` URL, None for another database."""
    return Path(url[len(SQLITE_PREFIX):]) if url.startswith(SQLITE_PREFIX) else None


def check_sqlite_file(path: Path, budget_s: float | None = None) -> str | None:
    """What ``PRAGMA quick_check`` finds wrong with a SQLite file, None if nothing.

    Raises TimeoutError when the check did not finish within ``budget_s`` seconds.
    The file is opened read-only: checking never changes it.
    """
    if not path.is_file():
        return f"{path} does not exist"
    try:
        connection = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=10)
    except sqlite3.Error as error:
        return str(error)
    deadline = None if budget_s is None else time.monotonic() + budget_s
    if deadline is not None:
        connection.set_progress_handler(lambda: time.monotonic() > deadline, 10_000)
    try:
        rows = [row[0] for row in connection.execute("PRAGMA quick_check(3)")]
    except sqlite3.OperationalError as error:
        if deadline is not None and time.monotonic() > deadline:
            raise TimeoutError(f"quick_check of {path} did not finish within {budget_s:g} s") from None
        return str(error)
    except sqlite3.DatabaseError as error:  # "file is not a database", "database disk image is malformed"
        return str(error)
    finally:
        connection.close()
    return None if rows == ["ok"] else " ".join(" ".join(rows).split())  # one line: the messages have newlines


def _damaged(path: Path, problem: str) -> str:
    return f"the database file {path} is damaged ({problem}): {RESTORE_HINT}"


class _SQLiteFile:
    """The database file a SQLite store opened, held open and watched.

    Held open (a descriptor for the header, one idle connection), so that when the file
    is deleted the committed data can still be read and saved beside it.
    """

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists():
            try:
                problem = check_sqlite_file(path, STARTUP_CHECK_BUDGET_S)
            except TimeoutError as error:
                log.warning("%s; starting without a complete check", error)
                problem = None
            if problem:
                raise DatabaseUnavailable(_damaged(path, problem))
        else:
            rescued = sorted(path.parent.glob(path.name + RESCUED_SUFFIX + "*"))
            if rescued:
                raise DatabaseUnavailable(
                    f"the database file {path} is missing, but {rescued[-1]} holds what the API had when it was "
                    f"deleted: restore it (planlab db restore {rescued[-1]}), or remove it to start with an empty "
                    "database")
            created = sqlite3.connect(f"file:{path}?mode=rwc", uri=True)
            created.execute("PRAGMA journal_mode=WAL")  # a property of the file: set once, not per connection
            created.close()
        self.uri = f"file:{path}?mode=rw"  # never create: a deleted file stays missing, not an empty new one
        self.descriptor = os.open(path, os.O_RDONLY)
        stat = os.fstat(self.descriptor)
        self.identity = (stat.st_dev, stat.st_ino)
        self.anchor = sqlite3.connect(self.uri, uri=True, check_same_thread=False)
        # A first read opens the write-ahead log and its index, which SQLite cannot open by name once the
        # file is deleted: from now on this connection reads the committed data whatever happens to the path.
        self.anchor.execute("SELECT count(*) FROM sqlite_master").fetchall()

    def problem(self) -> tuple[str, str] | None:
        """``("gone" | "damaged", what)`` when the file is not the one opened or not a database any more."""
        try:
            stat = os.stat(self.path)
        except FileNotFoundError:
            return "gone", f"the database file {self.path} was deleted while the API ran"
        if (stat.st_dev, stat.st_ino) != self.identity:
            return "gone", f"the database file {self.path} was replaced by another file while the API ran"
        header = os.pread(self.descriptor, len(SQLITE_MAGIC), 0)
        if header and header != SQLITE_MAGIC:  # empty until the first checkpoint writes page 1
            return "damaged", "its header is overwritten"
        return None

    def rescue(self) -> Path | None:
        """Save what the held connection still reads (the deleted file) beside the path; the copy, or None."""
        target = self.path.with_name(f"{self.path.name}{RESCUED_SUFFIX}{time.strftime('%Y%m%dT%H%M%S')}")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            copy = sqlite3.connect(target)
            try:
                self.anchor.backup(copy)
            finally:
                copy.close()
        except (OSError, sqlite3.Error):
            log.exception("could not save the deleted database to %s", target)
            return None
        return target

    def close(self) -> None:
        self.anchor.close()
        os.close(self.descriptor)  # last: closing a descriptor drops the process's locks on the file


def now() -> datetime:
    return datetime.now(timezone.utc)


def new_id() -> str:
    return uuid.uuid4().hex


def iso(moment: datetime | None) -> str | None:
    if moment is None:
        return None
    if moment.tzinfo is None:  # SQLite hands back naive datetimes; they were stored in UTC
        moment = moment.replace(tzinfo=timezone.utc)
    return moment.isoformat()


def make_engine(url: str) -> Engine:
    """An engine for a PostgreSQL URL, or for the ``file:`` URI of an existing SQLite file."""
    if url.startswith("file:"):
        # A pool as large as the API's thread pool: connections are reused, not opened per request.
        engine = create_engine(f"sqlite:///{url}&uri=true", connect_args={"check_same_thread": False, "timeout": 30},
                               pool_size=40, max_overflow=10)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(connection, record) -> None:
            cursor = connection.cursor()
            cursor.execute("PRAGMA synchronous=NORMAL")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.close()
            record.info["synchronous"] = "NORMAL"

        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=20,
                         connect_args={"connect_timeout": CONNECT_TIMEOUT_S})


def migrate(engine: Engine) -> None:
    """Bring the schema to the newest Alembic revision."""
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    with engine.begin() as connection:
        config.attributes["connection"] = connection
        command.upgrade(config, "head")


def environment_json(row: EnvironmentRow) -> dict:
    return {
        "id": row.id,
        "revision": row.revision,
        "name": row.name,
        "created_at": iso(row.created_at),
        "updated_at": iso(row.updated_at),
        "environment": row.document,
    }


def job_json(row: JobRow) -> dict:
    return {
        "id": row.id,
        "kind": row.kind,
        "status": row.status,
        "progress": row.progress,
        "message": row.message,
        "created_at": iso(row.created_at),
        "started_at": iso(row.started_at),
        "finished_at": iso(row.finished_at),
        "timings_ms": row.timings or {},
        "error": row.error,
        "environment_id": row.environment_id,
        "environment_revision": row.environment_revision,
    }


class Store:
    """Raises DatabaseUnavailable when the database cannot be opened: unreachable, or a damaged SQLite file."""

    def __init__(self, url: str):
        path = sqlite_path(url)
        self._file = _SQLiteFile(path) if path else None
        #: Why this store refuses everything until a restart (its file deleted, replaced or damaged).
        self._fault: str | None = None
        self._fault_lock = threading.Lock()
        self._closing = threading.Event()
        self.engine = make_engine(self._file.uri if self._file else url)
        self._session = sessionmaker(self.engine, expire_on_commit=False)
        try:
            with self._translated():
                migrate(self.engine)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        self._closing.set()
        self.engine.dispose()
        if self._file is not None:
            self._file.close()

    def ping(self) -> None:
        with self._read() as session:
            session.execute(text("SELECT 1"))

    def session(self) -> Session:
        return self._session()

    # -- faults ---------------------------------------------------------------

    def start_checks(self, interval_s: float) -> None:
        """Run the integrity check of a SQLite file every ``interval_s`` seconds in a background thread."""
        if self._file is None or interval_s <= 0:
            return

        def run() -> None:
            while not self._closing.wait(interval_s):
                self.check_integrity(BACKGROUND_CHECK_BUDGET_S)

        threading.Thread(target=run, name="planlab-db-check", daemon=True).start()

    def check_integrity(self, budget_s: float | None = None) -> None:
        """``PRAGMA quick_check`` of a SQLite file (bounded by ``budget_s``); a damaged file becomes the fault."""
        if self._file is None or self._fault is not None:
            return
        try:
            self._check()
            problem = check_sqlite_file(self._file.path, budget_s)
        except DatabaseUnavailable:
            return
        except TimeoutError as error:
            log.warning("%s; the next check tries again", error)
            return
        if problem:
            self._fail("damaged", problem)

    def _fail(self, kind: str, problem: str) -> DatabaseUnavailable:
        """Refuse everything from now on; the first to see a deleted or replaced file saves its data."""
        with self._fault_lock:
            if self._fault is None:
                if kind == "damaged":
                    self._fault = _damaged(self._file.path, problem)
                else:
                    rescued = self._file.rescue()
                    saved = (f"what it held was saved to {rescued}: stop the API and restore that file "
                             f"(planlab db restore {rescued})" if rescued else f"its data could not be saved: {RESTORE_HINT}")
                    self._fault = f"{problem}; writes are refused until a restart; {saved}"
                log.error("%s", self._fault)
        return DatabaseUnavailable(self._fault)

    def _check(self) -> None:
        """Refuse (DatabaseUnavailable) when the store is known bad or its file is not the one it opened."""
        if self._fault is not None:
            raise DatabaseUnavailable(self._fault)
        if self._file is not None and (found := self._file.problem()):
            raise self._fail(*found)

    def _refusal(self, error: DBAPIError) -> DatabaseUnavailable | None:
        """The error as a refusal when the database cannot serve, None when it is a bug (an internal error)."""
        code = getattr(error.orig, "sqlite_errorcode", None)
        if code is not None and code & 0xFF in SQLITE_DAMAGED_CODES:
            return self._fail("damaged", str(error.orig))
        if isinstance(error, (OperationalError, InterfaceError)) or error.connection_invalidated:
            if self._file is not None and (found := self._file.problem()):
                return self._fail(*found)
            lines = str(error.orig).strip().splitlines()
            reason = lines[0] if lines else type(error.orig).__name__
            return DatabaseUnavailable(f"the database is unavailable ({reason}); retry later")
        return None

    @contextmanager
    def _translated(self) -> Iterator[None]:
        try:
            yield
        except DBAPIError as error:
            refusal = self._refusal(error)
            if refusal is None:
                raise
            raise refusal from error
        except PoolTimeout as error:
            raise DatabaseUnavailable(f"no database connection became free in time ({error}); retry later") from error

    @contextmanager
    def _read(self) -> Iterator[Session]:
        self._check()
        with self._translated(), self._session() as session:
            yield session

    @contextmanager
    def _write(self, durable: bool = True) -> Iterator[Session]:
        """One write transaction; ``durable``: its commit answers a request, so it must survive a power loss."""
        self._check()
        with self._translated(), self._session() as session, session.begin():
            if self._file is not None:
                self._synchronous(session, "FULL" if durable else "NORMAL")
            yield session
        self._check()  # the commit went into the file this store watches, or the write is not answered

    @staticmethod
    def _synchronous(session: Session, level: str) -> None:
        # A per-connection setting that cannot change inside a transaction: set before the first statement.
        connection = session.connection()
        if connection.info.get("synchronous") != level:
            connection.exec_driver_sql(f"PRAGMA synchronous={level}")
            connection.info["synchronous"] = level

    # -- environments ---------------------------------------------------------

    def create_environment(self, document: dict, env_id: str | None = None) -> dict:
        moment = now()
        row = EnvironmentRow(id=env_id or new_id(), name=document.get("name", "unnamed")[:200], revision=1,
                             document=document, created_at=moment, updated_at=moment)
        with self._write() as session:
            session.add(row)
        return environment_json(row)

    @staticmethod
    def _row(session, model, row_id: str, *, with_for_update: bool = False):
        """The row, or NotFound naming the kind of thing and its id field."""
        row = session.get(model, row_id, with_for_update=with_for_update)
        if row is None:
            what, field = ("environment", "environment_id") if model is EnvironmentRow else ("job", "job_id")
            raise NotFound(f"no {what} {row_id!r}", field)
        return row

    def get_environment(self, env_id: str) -> dict:
        with self._read() as session:
            return environment_json(self._row(session, EnvironmentRow, env_id))

    def list_environments(self, offset: int = 0, limit: int = 50) -> tuple[list[dict], int]:
        with self._read() as session:
            total = session.scalar(select(func.count()).select_from(EnvironmentRow))
            rows = session.scalars(
                select(EnvironmentRow).order_by(EnvironmentRow.created_at, EnvironmentRow.id).offset(offset).limit(limit)
            )
            return [environment_json(row) for row in rows], int(total or 0)

    def count_environments(self) -> int:
        with self._read() as session:
            return int(session.scalar(select(func.count()).select_from(EnvironmentRow)) or 0)

    def update_environment(self, env_id: str, document: dict, if_match: int | None = None) -> dict:
        with self._write() as session:
            row = self._row(session, EnvironmentRow, env_id, with_for_update=True)
            if if_match is not None and if_match != row.revision:
                raise Conflict(f"environment {env_id!r} is at revision {row.revision}, not {if_match}", "If-Match")
            # Compare-and-set on the revision: two concurrent writers cannot both win.
            result = session.execute(
                update(EnvironmentRow)
                .where(EnvironmentRow.id == env_id, EnvironmentRow.revision == row.revision)
                .values(document=document, name=document.get("name", "unnamed")[:200],
                        revision=row.revision + 1, updated_at=now())
            )
            if result.rowcount != 1:
                raise Conflict(f"environment {env_id!r} was changed concurrently", "If-Match")
        return self.get_environment(env_id)

    def delete_environment(self, env_id: str) -> None:
        with self._write() as session:
            session.delete(self._row(session, EnvironmentRow, env_id))

    # -- jobs -----------------------------------------------------------------

    def create_job(self, kind: str, request: dict, environment_id: str | None = None,
                   environment_revision: int | None = None) -> dict:
        row = JobRow(id=new_id(), kind=kind, status="queued", progress=0.0, message="queued",
                     environment_id=environment_id, environment_revision=environment_revision,
                     request=request, error=None, timings={}, attempts=1, created_at=now())
        with self._write() as session:
            session.add(row)
        return job_json(row)

    def get_job(self, job_id: str) -> dict:
        with self._read() as session:
            return job_json(self._row(session, JobRow, job_id))

    def job_request(self, job_id: str) -> dict:
        with self._read() as session:
            return self._row(session, JobRow, job_id).request

    def list_jobs(self, status: str | None = None, environment_id: str | None = None,
                  offset: int = 0, limit: int = 100) -> tuple[list[dict], int]:
        query = select(JobRow)
        if status:
            query = query.where(JobRow.status == status)
        if environment_id:
            query = query.where(JobRow.environment_id == environment_id)
        with self._read() as session:
            total = session.scalar(select(func.count()).select_from(query.subquery()))
            rows = session.scalars(query.order_by(JobRow.created_at.desc(), JobRow.id).offset(offset).limit(limit))
            return [job_json(row) for row in rows], int(total or 0)

    def unfinished_jobs(self) -> list[dict]:
        with self._read() as session:
            rows = session.scalars(select(JobRow).where(JobRow.status.in_(UNFINISHED)).order_by(JobRow.created_at))
            return [job_json(row) | {"attempts": row.attempts} for row in rows]

    def transition(self, job_id: str, *, only_from: Iterable[str] = UNFINISHED, **values: Any) -> bool:
        """Set ``values`` on the job if its status is in ``only_from``; True if it was."""
        with self._write(durable=False) as session:
            result = session.execute(
                update(JobRow).where(JobRow.id == job_id, JobRow.status.in_(list(only_from))).values(**values)
            )
            return result.rowcount == 1

    def requeue(self, job_id: str) -> None:
        with self._write(durable=False) as session:
            session.execute(
                update(JobRow).where(JobRow.id == job_id)
                .values(status="queued", progress=0.0, message="resubmitted after a restart", started_at=None,
                        attempts=JobRow.attempts + 1)
            )

    def finish(self, job_id: str, document: dict, timings: dict, message: str = "done",
               finished_at: datetime | None = None) -> bool:
        """Store the result and mark the job succeeded, unless it already ended."""
        with self._write(durable=False) as session:
            result = session.execute(
                update(JobRow).where(JobRow.id == job_id, JobRow.status.in_(UNFINISHED))
                .values(status="succeeded", progress=1.0, message=message, timings=timings,
                        finished_at=finished_at or now())
            )
            if result.rowcount != 1:
                return False
            session.merge(JobResultRow(job_id=job_id, document=document))
            return True

    def result(self, job_id: str) -> dict | None:
        with self._read() as session:
            row = session.get(JobResultRow, job_id)
            return row.document if row else None
