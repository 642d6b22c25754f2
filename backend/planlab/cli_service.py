"""``planlab api`` and ``planlab serve``: the service's commands (added by planlab.cli).

* ``planlab api [--host H] [--port P]`` runs the REST API with its configured executor
  (``PLANLAB_EXECUTOR``, the local pool by default).
* ``planlab serve [--host H] [--port API_PORT] [--workbench-port P]`` runs what one
  machine needs: the API with its local pool, the environments of ``environments/``
  loaded into an empty database, and the workbench when ``planlab_workbench`` is
  installed (started as ``python -m planlab_workbench --api URL --port P``).

Also runnable as ``python -m planlab.cli_service api|serve ...``.
"""

from __future__ import annotations

import argparse
import importlib.util
import logging
import subprocess
import sys
from pathlib import Path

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


def _serve_app(app, host: str, port: int, access_log: bool = True) -> int:
    import uvicorn

    uvicorn.run(app, host=host, port=port, log_level="info", timeout_graceful_shutdown=5, access_log=access_log)
    return 0


def run_api(args) -> int:
    from .api import create_app
    from .service import Settings

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        settings = Settings.from_env()
    except ValueError as error:
        print(f"planlab api: bad configuration: {error}", file=sys.stderr)
        return 2
    return _serve_app(create_app(settings), args.host, args.port)


def run_serve(args) -> int:
    from .api import create_app
    from .service import Settings

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    settings = Settings.from_env(executor="local")
    preload = args.environments if args.environments.is_dir() else None
    workbench = _start_workbench(f"http://{args.host}:{args.port}", args.workbench_port)
    try:
        # the workbench polls /healthz every second: keep the console for what matters
        return _serve_app(create_app(settings, preload=preload), args.host, args.port, access_log=False)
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="planlab")
    add_subcommands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
