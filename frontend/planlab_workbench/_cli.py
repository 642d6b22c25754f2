"""``planlab workbench --api URL [--host H] [--port P]``."""

from __future__ import annotations

import argparse
import os
import time

from ._app import Workbench


def run(api_url: str, host: str = "127.0.0.1", port: int = 8080) -> None:
    """Serve the workbench for the API at ``api_url`` until interrupted (blocking)."""
    bench = Workbench(api_url, host=host, port=port, token=os.environ.get("PLANLAB_API_TOKEN"))
    bench.start()
    print(f"planlab workbench: {bench.url}  (API {api_url})", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        bench.stop()


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    parser = parser or argparse.ArgumentParser(prog="planlab workbench",
                                               description="Serve the viser workbench for a planlab API.")
    parser.add_argument("--api", default=os.environ.get("PLANLAB_API_URL", "http://127.0.0.1:8000"),
                        help="base URL of the planlab API (default: $PLANLAB_API_URL or http://127.0.0.1:8000)")
    parser.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8080, help="port of the page (a busy port becomes the next free one)")
    return parser


def cli_main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    run(args.api, host=args.host, port=args.port)
    return 0
