"""python -m server [serve] [--host H] [--port P] [--workers N] · python -m server schema
· python -m server worker (a Redis/RQ queue worker, with SHADEPLAY_REDIS_URL)
· python -m server tradeoff scene.json [--repeats N] [--knobs JSON] [--json]
· python -m server token add|list|revoke|import ... (bearer tokens: server/auth/cli.py)
· python -m server grade ASSIGNMENT SUBMISSIONS... (the instructor's grader: server/grader/cli.py)"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = argv.pop(0) if argv and argv[0] in ("serve", "schema", "worker", "tradeoff", "token", "grade") else "serve"
    if command == "tradeoff":
        from server.render.tradeoff_cli import tradeoff_main

        return tradeoff_main(argv)
    if command == "grade":
        from server.grader.cli import grade_main

        return grade_main(argv)
    if command == "token":
        from server.auth.cli import token_main

        return token_main(argv)
    if command == "schema":
        from server.api.meta import scene_json_schema

        print(json.dumps(scene_json_schema(), indent=2))
        return 0

    from server.config import Settings

    defaults = Settings()
    if command == "worker":
        # A queue worker for scale-out (SHADEPLAY_REDIS_URL): renders and grades jobs.
        if not defaults.redis_url:
            print("python -m server worker needs SHADEPLAY_REDIS_URL", file=sys.stderr)
            return 2
        from server.jobs.rq import ConfigurationError
        from server.render.queue_worker import work

        try:
            return work(defaults)
        except ConfigurationError as exc:
            print(f"python -m server worker: {exc}", file=sys.stderr)
            return 2
    parser = argparse.ArgumentParser(prog="python -m server", description="serve shadeplay")
    parser.add_argument("--host", default=defaults.host)
    parser.add_argument("--port", type=int, default=defaults.port)
    parser.add_argument("--workers", type=int, default=defaults.workers, help="render processes")
    args = parser.parse_args(argv)
    settings = defaults.model_copy(update={"host": args.host, "port": args.port, "workers": args.workers})

    from server.app import create_app

    serve(create_app(settings), settings)
    return 0


def serve(app, settings, parser: str = "httptools", loop: str = "uvloop") -> None:
    """Serve ``app`` on settings' host and port: uvicorn with httptools and uvloop, the
    fastest stack that keeps every behaviour (docs/benchmarks.md, "The HTTP stack";
    bench/http_stack.py passes the other parser and loop to compare).

    The service logs each request itself (JSON, with its request id): no uvicorn access log.
    Slow clients (server/http_timeouts.py): an idle keep-alive connection is closed after
    keep_alive_s, a request head not complete within header_timeout_s ends the connection,
    and a head over MAX_HEAD_BYTES is a JSON 431.  No limit_concurrency: it counts idle
    connections, so a crowd of them would get everyone else a 503."""
    import uvicorn

    from server.http_timeouts import MAX_HEAD_BYTES, http_protocol

    uvicorn.run(app, host=settings.host, port=settings.port, access_log=False, log_config=None, loop=loop,
                http=http_protocol(settings.header_timeout_s, parser), timeout_keep_alive=settings.keep_alive_s,
                h11_max_incomplete_event_size=MAX_HEAD_BYTES)


if __name__ == "__main__":
    sys.exit(main())
