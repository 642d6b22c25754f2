"""Configuration from the environment (twelve-factor): one frozen dataclass."""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..core.limits import DEFAULT_MAX_VOXELS

#: The C-space cache's byte budget by default: a laptop's disk takes it without notice.
DEFAULT_CACHE_MAX_BYTES = 2 * 1024**3
#: Seconds between two background integrity checks of the SQLite file (PRAGMA quick_check).
DEFAULT_DB_CHECK_INTERVAL_S = 30.0


def _float(name: str, default: float) -> float:
    value = os.environ.get(name)
    return float(value) if value not in (None, "") else default


def _int(name: str, default: int) -> int:
    value = os.environ.get(name)
    return int(value) if value not in (None, "") else default


@dataclass(frozen=True)
class Settings:
    """Every knob of the service; :meth:`from_env` reads the ``PLANLAB_*`` variables."""

    data_dir: Path = Path("data")
    database_url: str | None = None
    executor: str = "local"
    workers: int = field(default_factory=lambda: os.cpu_count() or 1)
    job_timeout_s: float = 300.0
    max_queued_jobs: int = 256
    max_body_bytes: int = 5 * 1024 * 1024
    max_vertices: int = 10_000
    max_voxels: int = DEFAULT_MAX_VOXELS
    max_queries: int = 1000
    api_token: str | None = None
    cors_origins: tuple[str, ...] = ()
    sync_wait_s: float = 120.0
    cache_max_bytes: int = DEFAULT_CACHE_MAX_BYTES
    #: How often the SQLite file gets its integrity check (``PRAGMA quick_check``) in the background; 0: never.
    db_check_interval_s: float = DEFAULT_DB_CHECK_INTERVAL_S

    @classmethod
    def from_env(cls, **overrides) -> "Settings":
        environ = os.environ
        settings = cls(
            data_dir=Path(environ.get("PLANLAB_DATA_DIR") or "data"),
            database_url=environ.get("DATABASE_URL") or None,
            executor=environ.get("PLANLAB_EXECUTOR") or "local",
            workers=_int("PLANLAB_WORKERS", os.cpu_count() or 1),
            job_timeout_s=_float("PLANLAB_JOB_TIMEOUT_S", 300.0),
            max_queued_jobs=_int("PLANLAB_MAX_QUEUED_JOBS", 256),
            max_body_bytes=_int("PLANLAB_MAX_BODY_BYTES", 5 * 1024 * 1024),
            max_voxels=_int("PLANLAB_MAX_VOXELS", DEFAULT_MAX_VOXELS),
            api_token=environ.get("PLANLAB_API_TOKEN") or None,
            cache_max_bytes=_int("PLANLAB_CACHE_MAX_BYTES", DEFAULT_CACHE_MAX_BYTES),
            cors_origins=tuple(o.strip() for o in environ.get("PLANLAB_CORS_ORIGINS", "").split(",") if o.strip()),
            db_check_interval_s=_float("PLANLAB_DB_CHECK_INTERVAL_S", DEFAULT_DB_CHECK_INTERVAL_S),
        )
        return replace(settings, **overrides)

    @property
    def url(self) -> str:
        """The database URL: ``DATABASE_URL``, else SQLite in the data directory."""
        if self.database_url:
            url = self.database_url
            # psycopg 3 is the driver planlab installs; plain postgresql:// would ask for psycopg2.
            if url.startswith("postgresql://") or url.startswith("postgres://"):
                url = "postgresql+psycopg://" + url.split("://", 1)[1]
            return url
        return f"sqlite:///{(self.data_dir / 'planlab.sqlite3').resolve()}"

    @property
    def cache_dir(self) -> Path:
        return self.data_dir / "cspace"
