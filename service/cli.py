"""The ``detour`` command: ``plan``, ``compare`` and ``serve``.

``detour plan SCENARIO.json`` prints the very document ``POST /v1/plan`` would answer (it goes
through the same core), to stdout or to ``-o FILE``; on failure that document is the error document,
and one human line goes to stderr (while it plans, a progress line too, when stderr is a terminal:
:mod:`service.progress`). A fleet document (``robots`` instead of ``robot``, FORMAT.md "Fleets") is
answered as ``POST /v1/fleet/plan`` would (:mod:`service.fleet`). Exit status: 0 plan, 1
``no_path``, 2 bad input (``invalid``, ``start_blocked``, ``goal_blocked``, ``too_large``, an
unreadable file), 3 ``timeout``, 4 an internal error.

``detour compare SCENARIO.json`` plans with both planners and prints them side by side.

``detour serve`` runs uvicorn with the app factory; its flags override the ``DETOUR_*`` environment.
It serves Zenoh beside HTTP (peer mode, listening on ``tcp/127.0.0.1:7447``, multicast scouting and
gossip off) unless told ``--no-zenoh`` or ``DETOUR_ZENOH__ENABLED=false``; see ``docs/zenoh.md``.
"""

from __future__ import annotations

import argparse
import copy
import json
import logging
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pydantic_core
from pydantic import ValidationError

from schemas.fleet import is_fleet_document

from . import core, fleet
from .errors import CODES, InvalidRequest, MalformedBody, error_outcome
from .progress import progress
from .render_cli import CannotRender, add_cli, add_svg_option, write_plan_svg
from .settings import Settings, get_settings

__all__ = ["main", "build_parser", "plan_file", "exit_code", "EXIT_CODES"]

EXIT_INTERNAL = 4

EXIT_CODES = {
    code: info.exit_status for code, info in CODES.items() if info.exit_status not in (None, EXIT_INTERNAL)
}
"""Exit status by ``error.code`` (from :data:`service.errors.CODES`); 0 for a plan, 4 for
anything else (an internal error)."""


COMPARED = (("visibility", "exact"), ("direction", "box"))


def exit_code(document: dict[str, Any]) -> int:
    """The exit status for a response document."""
    error = document.get("error")
    if error is None:
        return 0
    return EXIT_CODES.get(str(error.get("code")), EXIT_INTERNAL)


def plan_file(
    path: Path,
    *,
    algorithm: str | None = None,
    envelope: str | None = None,
    time_budget_ms: int | None = None,
    settings: Settings | None = None,
) -> core.Outcome:
    """Plan the scenario file at ``path``; options given here replace the file's ``planner`` ones."""
    try:
        obj = pydantic_core.from_json(sys.stdin.buffer.read() if str(path) == "-" else path.read_bytes())
    except OSError as exc:
        return core.Outcome(*error_outcome(InvalidRequest(f"cannot read {path}: {exc.strerror or exc}")))
    except ValueError as exc:
        return core.Outcome(*error_outcome(MalformedBody(f"{path} is not valid JSON: {exc}")))
    if isinstance(obj, dict):
        options = obj.get("planner")
        options = dict(options) if isinstance(options, dict) else {}
        flags = {"algorithm": algorithm, "envelope": envelope, "time_budget_ms": time_budget_ms}
        options.update({k: v for k, v in flags.items() if v is not None})
        if options:
            obj["planner"] = options
    if is_fleet_document(obj):
        return fleet.handle_fleet_object(obj, settings=settings)
    return core.handle_plan_object(obj, settings=settings)


def _write(document: dict[str, Any], output: Path | None) -> None:
    text = core.dump_document(document, indent=2).decode() + "\n"
    if output is None:
        sys.stdout.write(text)
    else:
        output.write_text(text, encoding="utf-8")


def _summary(document: dict[str, Any]) -> str:
    error = document.get("error")
    if error is None and "robots" in document:
        return (
            f"fleet plan of {len(document['robots'])} robots: makespan {document['makespan']:.3f} s, "
            f"sum of arrivals {document['sum_of_arrivals']:.3f} s, {document['compute_ms']:.2f} ms"
        )
    if error is None:
        return (
            f"plan ({document['algorithm']}, {document['envelope']}): {document['length']:.3f} m, "
            f"arrival {document['duration']:.3f} s, {len(document['waits'])} waits, "
            f"{document['compute_ms']:.2f} ms"
        )
    obstacle = f" (obstacle {error['obstacle']!r})" if error.get("obstacle") else ""
    robot = f" (robot {error['robot']!r})" if error.get("robot") else ""
    return f"{error['code']}: {error['message']}{robot}{obstacle}"


def _cmd_plan(args: argparse.Namespace) -> int:
    with progress(f"planning {args.scenario}"):
        outcome = plan_file(
            args.scenario,
            algorithm=args.algorithm,
            envelope=args.envelope,
            time_budget_ms=args.time_budget_ms,
        )
    try:
        _write(outcome.document, args.output)
    except OSError as exc:
        print(f"detour: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    if args.svg is not None:
        try:
            write_plan_svg(args.scenario, outcome.document, args.svg)
        except CannotRender as exc:
            print(f"detour: {exc}", file=sys.stderr)
            return 2
    code = exit_code(outcome.document)
    if code != 0:
        print(f"detour: {_summary(outcome.document)}", file=sys.stderr)
    elif args.output is not None:
        print(f"detour: {_summary(outcome.document)} -> {args.output}", file=sys.stderr)
    return code


def compare_rows(path: Path, *, time_budget_ms: int | None = None) -> list[tuple[str, str, dict[str, Any]]]:
    """``(algorithm, envelope, document)`` for each planner of :data:`COMPARED`."""
    return [
        (
            algorithm,
            envelope,
            plan_file(path, algorithm=algorithm, envelope=envelope, time_budget_ms=time_budget_ms).document,
        )
        for algorithm, envelope in COMPARED
    ]


def format_comparison(rows: Sequence[tuple[str, str, dict[str, Any]]]) -> str:
    """The rows as a text table: length, arrival, waits and compute time per planner."""
    header = ("planner", "envelope", "status", "length m", "arrival s", "waits", "compute ms")
    table = [header]
    for algorithm, envelope, doc in rows:
        if doc.get("error") is None:
            table.append(
                (
                    algorithm,
                    envelope,
                    "ok",
                    f"{doc['length']:.3f}",
                    f"{doc['duration']:.3f}",
                    str(len(doc["waits"])),
                    f"{doc['compute_ms']:.2f}",
                )
            )
        else:
            table.append((algorithm, envelope, str(doc["error"]["code"]), "-", "-", "-", "-"))
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    lines = []
    for row in table:
        cells = [
            c.ljust(w) if i < 3 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths, strict=True))
        ]
        lines.append("  ".join(cells).rstrip())
    return "\n".join(lines)


def _cmd_compare(args: argparse.Namespace) -> int:
    with progress(f"planning {args.scenario} with each planner"):
        rows = compare_rows(args.scenario, time_budget_ms=args.time_budget_ms)
    print(format_comparison(rows))
    for algorithm, _, doc in rows:
        if doc.get("error") is not None:
            print(f"detour: {algorithm}: {_summary(doc)}", file=sys.stderr)
    return max(exit_code(doc) for _, _, doc in rows)


def _log_config(level: str, log_format: str = "text") -> dict[str, Any]:
    """uvicorn's logging config, plus the service's and planner's loggers on the same handler.

    ``log_format="json"`` writes every record (uvicorn's too) as one JSON object with
    python-json-logger; the request log's ``extra`` fields (method, path, status, duration_ms,
    compute_ms) become keys of their own.
    """
    import uvicorn.config

    config: dict[str, Any] = copy.deepcopy(uvicorn.config.LOGGING_CONFIG)
    for name in ("service", "planner"):
        config["loggers"][name] = {"handlers": ["default"], "level": level.upper(), "propagate": False}
    if log_format == "json":
        config["formatters"]["json"] = {
            "()": "pythonjsonlogger.json.JsonFormatter",
            "fmt": "%(asctime)s %(levelname)s %(name)s %(message)s",
        }
        for handler in config["handlers"].values():
            handler["formatter"] = "json"
    return config


@contextmanager
def _multiprocess_metrics(workers: int) -> Iterator[None]:
    """With several workers, a shared directory for their metrics (see :mod:`service.metrics`)."""
    if workers == 1 or os.environ.get("PROMETHEUS_MULTIPROC_DIR"):
        yield
        return
    with tempfile.TemporaryDirectory(prefix="detour-metrics-") as folder:
        os.environ["PROMETHEUS_MULTIPROC_DIR"] = folder
        try:
            yield
        finally:
            del os.environ["PROMETHEUS_MULTIPROC_DIR"]


def _zenoh_environment(args: argparse.Namespace) -> None:
    """Write the Zenoh flags into ``DETOUR_ZENOH__*``; ``serve`` enables Zenoh unless told not to."""
    if args.zenoh is not None:
        os.environ["DETOUR_ZENOH__ENABLED"] = "true" if args.zenoh else "false"
    else:
        os.environ.setdefault("DETOUR_ZENOH__ENABLED", "true")
    lists = {"LISTEN": args.zenoh_listen, "CONNECT": args.zenoh_connect}
    for name, endpoints in lists.items():
        if endpoints:
            os.environ[f"DETOUR_ZENOH__{name}"] = json.dumps(endpoints)
    values = {"MODE": args.zenoh_mode, "PREFIX": args.zenoh_prefix, "CONFIG_FILE": args.zenoh_config}
    for name, value in values.items():
        if value is not None:
            os.environ[f"DETOUR_ZENOH__{name}"] = str(value.resolve() if isinstance(value, Path) else value)


def _balance_accepts() -> None:
    """Have each worker take one new connection at a time from the socket all workers share.

    uvicorn's workers accept on one listening socket, and an event loop takes every connection
    waiting when it wakes: 64 keep-alive clients connecting at once were split 57 to 7 between
    two workers, one worker saturated and the other idle (p99 160 ms). libuv (uvloop, the loop
    uvicorn runs) accepts one connection per wake-up when ``UV_TCP_SINGLE_ACCEPT`` is set, leaving
    the next to whichever worker is free: 41 to 23, 38 to 26, 31 to 33 in the same session (once
    7 to 57: an even split becomes likely, not certain). Inherited by the worker processes; a
    value the operator set is kept.
    """
    os.environ.setdefault("UV_TCP_SINGLE_ACCEPT", "1")


def _cmd_serve(args: argparse.Namespace) -> int:
    # Flags become DETOUR_* variables: uvicorn's worker processes build their own app from the
    # environment, so that is the one way to hand them the same settings.
    flags = {"host": args.host, "port": args.port, "workers": args.workers, "log_level": args.log_level}
    for name, value in flags.items():
        if value is not None:
            os.environ[f"DETOUR_{name.upper()}"] = str(value)
    _zenoh_environment(args)
    get_settings.cache_clear()
    try:
        settings = get_settings()
    except ValidationError as exc:
        print(f"detour: invalid settings: {exc}", file=sys.stderr)
        return 2
    import uvicorn

    if settings.workers > 1:
        _balance_accepts()
    with _multiprocess_metrics(settings.workers):
        uvicorn.run(
            "service.app:serve_app",
            factory=True,
            host=settings.host,
            port=settings.port,
            workers=settings.workers,
            log_level=settings.log_level,
            log_config=_log_config(settings.log_level, settings.log_format),
            access_log=False,  # the service logs each request itself, with the plan's compute time
            server_header=False,
            # head size and read time limits (service.protocol); the body's are the middleware's
            http="service.protocol:GuardedHttpToolsProtocol",
            # annotated int, but a float works: it becomes a loop.call_later delay
            timeout_keep_alive=settings.keep_alive_timeout_s,  # type: ignore[arg-type]
            h11_max_incomplete_event_size=settings.max_header_bytes,  # should h11 ever be chosen
        )
    return 0


def _exit_codes_text() -> str:
    """The exit statuses, for ``--help`` (from :data:`EXIT_CODES`, so the two never disagree)."""
    by_status: dict[int, list[str]] = {0: ["a plan"]}
    for code, status in EXIT_CODES.items():
        by_status.setdefault(status, []).append(code)
    by_status.setdefault(2, []).append("an unreadable file or bad arguments")
    by_status[EXIT_INTERNAL] = ["an internal error"]
    lines = [f"  {status}  {', '.join(what)}" for status, what in sorted(by_status.items())]
    return "exit status (detour plan):\n" + "\n".join(lines)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("detour")
    except PackageNotFoundError:
        return "0"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``detour``."""
    parser = argparse.ArgumentParser(
        prog="detour",
        description="Path planning for disc robots.",
        epilog=_exit_codes_text(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"detour {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    plan = commands.add_parser(
        "plan",
        help="plan one scenario file and print the plan document",
        epilog=_exit_codes_text(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    plan.add_argument("scenario", type=Path, metavar="SCENARIO.json", help="the scenario file; - reads stdin")
    plan.add_argument(
        "--algorithm",
        choices=("visibility", "direction"),
        help="default: the file's planner.algorithm, else visibility",
    )
    plan.add_argument(
        "--envelope",
        choices=("exact", "box"),
        help="default: the file's planner.envelope, else the algorithm's (exact for visibility, box "
        "for direction, which takes box only)",
    )
    plan.add_argument(
        "--time-budget-ms",
        type=int,
        metavar="N",
        help="default: the file's planner.time_budget_ms, else DETOUR_DEFAULT_TIME_BUDGET_MS (1000)",
    )
    plan.add_argument(
        "-o", "--output", type=Path, metavar="FILE", help="write the document here, not to stdout"
    )
    add_svg_option(plan)
    plan.set_defaults(run=_cmd_plan)
    add_cli(commands)

    compare = commands.add_parser("compare", help="plan with both planners and compare them")
    compare.add_argument("scenario", type=Path, metavar="SCENARIO.json")
    compare.add_argument("--time-budget-ms", type=int, metavar="N")
    compare.set_defaults(run=_cmd_compare)

    serve = commands.add_parser("serve", help="run the HTTP service (flags override DETOUR_* variables)")
    serve.add_argument("--host", help="default 127.0.0.1 (loopback only)")
    serve.add_argument("--port", type=int, help="default 8000")
    serve.add_argument("--workers", type=int, help="worker processes, default 1")
    serve.add_argument("--log-level", choices=("critical", "error", "warning", "info", "debug"))
    zenoh = serve.add_argument_group(
        "Zenoh", "the Zenoh transport, on by default (multicast scouting and gossip stay off)"
    )
    zenoh.add_argument(
        "--zenoh", action=argparse.BooleanOptionalAction, default=None, help="serve Zenoh (default: yes)"
    )
    zenoh.add_argument("--zenoh-mode", choices=("peer", "client"), help="default peer")
    zenoh.add_argument(
        "--zenoh-listen",
        action="append",
        metavar="ENDPOINT",
        help="repeatable; default tcp/127.0.0.1:7447 (env DETOUR_ZENOH_LISTEN)",
    )
    zenoh.add_argument(
        "--zenoh-connect",
        action="append",
        metavar="ENDPOINT",
        help="repeatable, e.g. tcp/127.0.0.1:7448 or a router (env DETOUR_ZENOH_CONNECT)",
    )
    zenoh.add_argument("--zenoh-prefix", metavar="KEY", help="key expression prefix, default detour")
    zenoh.add_argument(
        "--zenoh-config", type=Path, metavar="FILE", help="a Zenoh JSON5 config file for everything else"
    )
    serve.set_defaults(run=_cmd_serve)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``detour`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "algorithm", None) == "direction" and getattr(args, "envelope", None) == "exact":
        parser.error("--algorithm direction works on the paper's box envelopes only: drop --envelope exact")
    if args.command != "serve":
        logging.basicConfig(level=logging.WARNING, format="detour: %(levelname)s: %(name)s: %(message)s")
    status: int = args.run(args)
    return status
