"""The store: environments and jobs in SQLite (default, WAL) or PostgreSQL.

Every method is one transaction; rows leave the store as plain dicts, so nothing
outside this module touches a session.  Job transitions are conditional on the job
not having ended yet, so a late event of a worker never overwrites a cancellation.
"""

from __future__ import annotations

import uuid
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable

from alembic import command
from alembic.config import Config
from sqlalchemy import create_engine, event, func, select, text, update
from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session, sessionmaker

from .errors import Conflict, NotFound
from .models import EnvironmentRow, JobResultRow, JobRow

MIGRATIONS = Path(__file__).with_name("migrations")
TERMINAL = ("succeeded", "failed", "cancelled")
UNFINISHED = ("queued", "running")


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
    if url.startswith("sqlite"):
        # A pool as large as the API's thread pool: connections are reused, not opened per request.
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30},
                               pool_size=40, max_overflow=10)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(connection, _record) -> None:
            cursor = connection.cursor()
            cursor.execute("PRAGMA synchronous=NORMAL")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.close()

        with engine.connect() as connection:  # WAL is a property of the file: set once, not per connection
            connection.exec_driver_sql("PRAGMA journal_mode=WAL")
        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=20)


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
    def __init__(self, url: str):
        if url.startswith("sqlite:///"):
            Path(url[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
        self.engine = make_engine(url)
        self._session = sessionmaker(self.engine, expire_on_commit=False)
        migrate(self.engine)

    def close(self) -> None:
        self.engine.dispose()

    def ping(self) -> None:
        with self.engine.connect() as connection:
            connection.execute(text("SELECT 1"))

    def session(self) -> Session:
        return self._session()

    # -- environments ---------------------------------------------------------

    def create_environment(self, document: dict, env_id: str | None = None) -> dict:
        moment = now()
        row = EnvironmentRow(id=env_id or new_id(), name=document.get("name", "unnamed")[:200], revision=1,
                             document=document, created_at=moment, updated_at=moment)
        with self.session() as session, session.begin():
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
        with self.session() as session:
            return environment_json(self._row(session, EnvironmentRow, env_id))

    def list_environments(self, offset: int = 0, limit: int = 50) -> tuple[list[dict], int]:
        with self.session() as session:
            total = session.scalar(select(func.count()).select_from(EnvironmentRow))
            rows = session.scalars(
                select(EnvironmentRow).order_by(EnvironmentRow.created_at, EnvironmentRow.id).offset(offset).limit(limit)
            )
            return [environment_json(row) for row in rows], int(total or 0)

    def count_environments(self) -> int:
        with self.session() as session:
            return int(session.scalar(select(func.count()).select_from(EnvironmentRow)) or 0)

    def update_environment(self, env_id: str, document: dict, if_match: int | None = None) -> dict:
        with self.session() as session, session.begin():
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
        with self.session() as session, session.begin():
            session.delete(self._row(session, EnvironmentRow, env_id))

    # -- jobs -----------------------------------------------------------------

    def create_job(self, kind: str, request: dict, environment_id: str | None = None,
                   environment_revision: int | None = None) -> dict:
        row = JobRow(id=new_id(), kind=kind, status="queued", progress=0.0, message="queued",
                     environment_id=environment_id, environment_revision=environment_revision,
                     request=request, error=None, timings={}, attempts=1, created_at=now())
        with self.session() as session, session.begin():
            session.add(row)
        return job_json(row)

    def get_job(self, job_id: str) -> dict:
        with self.session() as session:
            return job_json(self._row(session, JobRow, job_id))

    def job_request(self, job_id: str) -> dict:
        with self.session() as session:
            return self._row(session, JobRow, job_id).request

    def list_jobs(self, status: str | None = None, environment_id: str | None = None,
                  offset: int = 0, limit: int = 100) -> tuple[list[dict], int]:
        query = select(JobRow)
        if status:
            query = query.where(JobRow.status == status)
        if environment_id:
            query = query.where(JobRow.environment_id == environment_id)
        with self.session() as session:
            total = session.scalar(select(func.count()).select_from(query.subquery()))
            rows = session.scalars(query.order_by(JobRow.created_at.desc(), JobRow.id).offset(offset).limit(limit))
            return [job_json(row) for row in rows], int(total or 0)

    def unfinished_jobs(self) -> list[dict]:
        with self.session() as session:
            rows = session.scalars(select(JobRow).where(JobRow.status.in_(UNFINISHED)).order_by(JobRow.created_at))
            return [job_json(row) | {"attempts": row.attempts} for row in rows]

    def transition(self, job_id: str, *, only_from: Iterable[str] = UNFINISHED, **values: Any) -> bool:
        """Set ``values`` on the job if its status is in ``only_from``; True if it was."""
        with self.session() as session, session.begin():
            result = session.execute(
                update(JobRow).where(JobRow.id == job_id, JobRow.status.in_(list(only_from))).values(**values)
            )
            return result.rowcount == 1

    def requeue(self, job_id: str) -> None:
        with self.session() as session, session.begin():
            session.execute(
                update(JobRow).where(JobRow.id == job_id)
                .values(status="queued", progress=0.0, message="resubmitted after a restart", started_at=None,
                        attempts=JobRow.attempts + 1)
            )

    def finish(self, job_id: str, document: dict, timings: dict, message: str = "done",
               finished_at: datetime | None = None) -> bool:
        """Store the result and mark the job succeeded, unless it already ended."""
        with self.session() as session, session.begin():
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
        with self.session() as session:
            row = session.get(JobResultRow, job_id)
            return row.document if row else None
