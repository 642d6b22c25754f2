"""``planlab api`` and ``planlab serve``: the service's commands (added by planlab.cli).

* ``planlab api [--host H] [--port P]`` runs the REST API with its configured executor
  (``PLANLAB_EXECUTOR``, the local pool by default).
* ``planlab serve [--host H] [--port API_PORT] [--workbench-port P]`` runs what one
  machine needs: the API with its local pool, the environments of ``environments/``
  loaded into an empty database, and the workbench when ``planlab_workbench`` is
  installed (started as ``python -m planlab_workbench --api URL --port P``).

* ``planlab db backup FILE`` copies the configured database (``DATABASE_URL``, else
  ``$PLANLAB_DATA_DIR/planlab.sqlite3``) to FILE while the API runs: SQLite's online
  backup API, then an integrity check of the copy; for PostgreSQL it runs ``pg_dump``.
* ``planlab db check [FILE]`` checks a SQLite file (default: the configured database)
  with ``PRAGMA quick_check``; exit code 1 when it is damaged.
* ``planlab db restore FILE`` (the API stopped) replaces the SQLite database with a
  checked backup, keeping the old file aside; for PostgreSQL it runs ``pg_restore``.

A database that cannot be opened (damaged, unreachable) stops ``api`` and ``serve`` with
one line on stderr naming it and what to do, exit code 1.

Also runnable as ``python -m planlab.cli_service api|serve|db ...``.
"""

from __future__ import annotations

import argparse
import importlib.util
import logging
import os
import shutil
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000
DEFAULT_WORKBENCH_PORT = 8080


def add_subcommands(subparsers) -> None:
    api = subparsers.add_parser("api", help="run the REST API server")
    api.add_argument("--host", default=DEFAULT_HOST, help=f"address to listen on (default {DEFAULT_HOST})")
    api.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT})")
    api.set_defaults(func=run_api)

    serve = subparsers.add_parser("serve", help="run the API, its local worker pool and the workbench")
    serve.add_argument("--host", default=DEFAULT_HOST, help=f"address to listen on (default {DEFAULT_HOST})")
    serve.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"API port (default {DEFAULT_PORT})")
    serve.add_argument("--workbench-port", type=int, default=DEFAULT_WORKBENCH_PORT,
                       help=f"workbench port (default {DEFAULT_WORKBENCH_PORT})")
    serve.add_argument("--environments", type=Path, default=Path("environments"),
                       help="environment files loaded on first start (default ./environments)")
    serve.set_defaults(func=run_serve)

    database = subparsers.add_parser("db", help="back up, check or restore the database")
    actions = database.add_subparsers(dest="action", required=True)
    backup = actions.add_parser("backup", help="copy the database to FILE (online: the API may run)")
    backup.add_argument("file", type=Path, metavar="FILE")
    backup.set_defaults(func=run_db_backup)
    check = actions.add_parser("check", help="integrity check of a SQLite database (exit code 1: damaged)")
    check.add_argument("file", type=Path, nargs="?", metavar="FILE", help="default: the configured database")
    check.set_defaults(func=run_db_check)
    restore = actions.add_parser("restore", help="replace the database with the backup FILE (stop the API first)")
    restore.add_argument("file", type=Path, metavar="FILE")
    restore.set_defaults(func=run_db_restore)


def _serve_app(app, host: str, port: int, access_log: bool = True) -> int:
    import uvicorn

    uvicorn.run(app, host=host, port=port, log_level="info", timeout_graceful_shutdown=5, access_log=access_log)
    return 0


def _open_service(settings, command: str):
    """The service over its store, opened before the server starts; None (one line said why) when it cannot be."""
    from .service import Service
    from .service.store import DatabaseUnavailable

    try:
        return Service(settings)
    except DatabaseUnavailable as error:  # a damaged file, an unreachable server: one line, no traceback
        print(f"planlab {command}: {error.message}", file=sys.stderr)
        return None


def run_api(args) -> int:
    from .service import Settings

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        settings = Settings.from_env()
    except ValueError as error:
        print(f"planlab api: bad configuration: {error}", file=sys.stderr)
        return 2
    service = _open_service(settings, "api")
    if service is None:
        return 1
    from .api import create_app

    return _serve_app(create_app(settings, service=service), args.host, args.port)


def run_serve(args) -> int:
    from .service import Settings

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    settings = Settings.from_env(executor="local")
    service = _open_service(settings, "serve")
    if service is None:
        return 1
    from .api import create_app

    preload = args.environments if args.environments.is_dir() else None
    workbench = _start_workbench(f"http://{args.host}:{args.port}", args.workbench_port)
    try:
        # the workbench polls /healthz every second: keep the console for what matters
        return _serve_app(create_app(settings, service=service, preload=preload), args.host, args.port,
                          access_log=False)
    finally:
        if workbench is not None:
            workbench.terminate()
            workbench.wait(timeout=10)


def _start_workbench(api_url: str, port: int) -> subprocess.Popen | None:
    """The workbench hook: start it beside the API once the package exists."""
    if importlib.util.find_spec("planlab_workbench") is None:
        logging.getLogger("planlab").info("planlab_workbench is not installed: serving the API only")
        return None
    return subprocess.Popen([sys.executable, "-m", "planlab_workbench", "--api", api_url, "--port", str(port)])


# -- planlab db ---------------------------------------------------------------

def _database() -> tuple[Path | None, str]:
    """The configured database: its SQLite file (None for PostgreSQL) and its URL."""
    from .service import Settings
    from .service.store import sqlite_path

    url = Settings.from_env().url
    return sqlite_path(url), url


def _postgres(url: str) -> tuple[str, dict[str, str]]:
    """A libpq URL for pg_dump / pg_restore without the password, and their environment (PGPASSWORD)."""
    parts = urlsplit(url.replace("postgresql+psycopg://", "postgresql://", 1))
    environment = dict(os.environ)
    netloc = parts.netloc
    if parts.password is not None:
        environment["PGPASSWORD"] = parts.password
        netloc = netloc.replace(f":{parts.password}@", "@", 1)
    return urlunsplit(parts._replace(netloc=netloc)), environment


def _run_postgres_tool(argv: list[str], environment: dict[str, str]) -> int:
    print(" ".join(argv))
    if shutil.which(argv[0]) is None:
        print(f"planlab db: {argv[0]} is not installed here: run the command above where it is", file=sys.stderr)
        return 1
    return subprocess.run(argv, env=environment).returncode


def _opened(url: str, command: str) -> bool:
    """Open the configured database as the API's start does (created empty on first use, migrated, checked)."""
    from .service.store import DatabaseUnavailable, Store

    try:
        Store(url).close()
    except DatabaseUnavailable as error:
        print(f"planlab db {command}: {error.message}", file=sys.stderr)
        return False
    return True


def _problem(path: Path) -> str | None:
    from .service.store import check_sqlite_file

    return check_sqlite_file(path)


def run_db_backup(args) -> int:
    path, url = _database()
    if path is None:
        plain, environment = _postgres(url)
        return _run_postgres_tool(["pg_dump", "--format=custom", "--file", str(args.file), plain], environment)
    if not path.is_file() and not _opened(url, "backup"):
        return 1
    partial = args.file.with_name(args.file.name + ".partial")
    partial.unlink(missing_ok=True)
    source = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30)
    target = sqlite3.connect(partial)
    try:
        source.backup(target)  # a consistent snapshot; writers of the running API are not blocked
    except sqlite3.DatabaseError as error:
        target.close()
        partial.unlink()
        print(f"planlab db backup: could not read {path} ({error}): it is damaged; use an older backup", file=sys.stderr)
        return 1
    finally:
        target.close()
        source.close()
    if problem := _problem(partial):
        partial.unlink()
        print(f"planlab db backup: the copy of {path} does not pass its check ({problem})", file=sys.stderr)
        return 1
    os.replace(partial, args.file)
    print(f"backed up {path} to {args.file} ({args.file.stat().st_size:,} bytes, quick_check ok)")
    return 0


def run_db_check(args) -> int:
    path, url = _database()
    if args.file is None and path is None:
        if not _opened(url, "check"):
            return 1
        print(f"{_postgres(url)[0]}: reachable (PostgreSQL checks its own pages: see amcheck)")
        return 0
    if args.file is None and not path.is_file() and not _opened(url, "check"):
        return 1
    target = args.file or path
    if problem := _problem(target):
        print(f"{target}: damaged: {problem}", file=sys.stderr)
        return 1
    print(f"{target}: ok")
    return 0


def run_db_restore(args) -> int:
    path, url = _database()
    if path is None:
        plain, environment = _postgres(url)
        return _run_postgres_tool(["pg_restore", "--clean", "--if-exists", "--dbname", plain, str(args.file)],
                                  environment)
    if problem := _problem(args.file):
        print(f"planlab db restore: {args.file} is not a good backup ({problem})", file=sys.stderr)
        return 1
    path.parent.mkdir(parents=True, exist_ok=True)
    incoming = path.with_name(path.name + ".restoring")
    incoming.unlink(missing_ok=True)
    source = sqlite3.connect(f"file:{args.file}?mode=ro", uri=True)
    target = sqlite3.connect(incoming)
    try:
        source.backup(target)
        target.execute("PRAGMA journal_mode=WAL")
    finally:
        target.close()
        source.close()
    kept = None
    if path.exists():
        kept = path.with_name(f"{path.name}.before-restore-{time.strftime('%Y%m%dT%H%M%S')}")
        os.replace(path, kept)
    for suffix in ("-wal", "-shm"):  # the old file's log would be replayed into the restored one
        path.with_name(path.name + suffix).unlink(missing_ok=True)
    os.replace(incoming, path)
    print(f"restored {path} from {args.file}" + (f"; the previous file is kept as {kept}" if kept else ""))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="planlab")
    add_subcommands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
