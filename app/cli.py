"""The ``ur5`` command: ``ur5 serve`` starts the dashboard, API and 3D scene."""

from __future__ import annotations

import argparse
import os
import sys

from .config import get_settings
from .logging import log_config

_GRACEFUL_SHUTDOWN = 2.0  # [s] for open connections (event streams) after SIGTERM


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    if args.host is not None:
        os.environ["UR5_HOST"] = args.host
    if args.port is not None:
        os.environ["UR5_PORT"] = str(args.port)
    if args.scene_port is not None:
        os.environ["UR5_SCENE_PORT"] = str(args.scene_port)
    get_settings.cache_clear()
    settings = get_settings()

    from .main import create_app

    app = create_app(settings)
    shown = "127.0.0.1" if settings.host in ("0.0.0.0", "::") else settings.host
    sys.stdout.write(
        f"UR5 Studio\n  dashboard and API: http://{shown}:{settings.port}\n"
        f"  API docs:          http://{shown}:{settings.port}/docs\n"
        f"  3D scene:          http://{shown}:{settings.scene_port}\n"
        "Press Ctrl-C to stop.\n"
    )
    sys.stdout.flush()
    uvicorn.run(
        app,
        host=settings.host,
        port=settings.port,
        log_config=log_config(settings.log_level, settings.log_format),
        log_level=settings.log_level,
        access_log=False,  # app.logging.AccessLogMiddleware writes one line per request
        # On SIGTERM, open event streams get this long before they are cut; then the
        # lifespan marks in-flight runs interrupted and stops the workers and the scene.
        timeout_graceful_shutdown=_GRACEFUL_SHUTDOWN,
    )
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from ur5core.reproduce import main as reproduce

    return reproduce(args.out)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ur5`` console script."""
    parser = argparse.ArgumentParser(prog="ur5", description="UR5 Studio")
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="start the dashboard, REST API and 3D scene")
    serve.add_argument("--host", default=None, help="bind address (UR5_HOST, 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="API port (UR5_PORT, 8000)")
    serve.add_argument(
        "--scene-port", type=int, default=None, help="3D scene port (UR5_SCENE_PORT, 8080)"
    )
    serve.set_defaults(func=_serve)
    repro = sub.add_parser(
        "reproduce", help="run the report's experiments and write docs/reproduction.md"
    )
    repro.add_argument("--out", default="docs/reproduction.md", help="output Markdown file")
    repro.set_defaults(func=_reproduce)
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
