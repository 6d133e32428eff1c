"""The bare Zenoh replica that ``benchmarks/zenoh_rtt.py --bare`` measures beside Detour, as a floor.

    python -m benchmarks.bare_zenoh --listen tcp/127.0.0.1:7450 --answer ANSWER.json

What a Detour replica looks like on the wire (the liveliness token ``detour/replicas/<id>`` and the
queryables ``detour/replicas/<id>/plan`` and ``detour/plan``, so :class:`service.client.DetourClient`
talks to it exactly as to Detour) with no validation, no planning and no queue: each query is
answered on Zenoh's callback thread with the fixed bytes of ``--answer`` (the benchmark passes
Detour's own answer to the scenario, so both send the same bytes back). Peer mode on the one
``--listen`` endpoint given, multicast scouting and gossip off. Runs until SIGTERM or SIGINT.
"""

from __future__ import annotations

import argparse
import signal
import threading
from collections.abc import Sequence
from pathlib import Path

import zenoh

from service.zenoh_config import client_config
from service.zenoh_keys import Keys

__all__ = ["main"]

JSON = zenoh.Encoding.APPLICATION_JSON


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.bare_zenoh", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--listen", required=True, help="e.g. tcp/127.0.0.1:7450 (loopback only)")
    parser.add_argument("--answer", type=Path, required=True, help="the bytes every query is answered with")
    parser.add_argument("--prefix", default="detour")
    args = parser.parse_args(argv)
    if not args.listen.startswith(("tcp/127.0.0.1:", "tcp/[::1]:")):
        parser.error("--listen must be a loopback tcp endpoint")
    answer = args.answer.read_bytes()
    keys = Keys(args.prefix)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    # multicast scouting and gossip off, the one endpoint given (service.zenoh_config.SAFETY_KEYS)
    with zenoh.open(client_config([], mode="peer", listen=[args.listen])) as session:
        replica = str(session.zid())

        def on_query(query: zenoh.Query) -> None:
            with query:
                query.reply(
                    query.key_expr, answer, encoding=zenoh.Encoding.APPLICATION_JSON, attachment=replica
                )

        queryables = [
            session.declare_queryable(keys.replica_plan(replica), on_query, complete=True),
            session.declare_queryable(keys.plan, on_query, complete=True),
        ]
        token = session.liveliness().declare_token(keys.replica(replica))  # last: ready to answer
        print(f"bare Zenoh replica {replica} on {args.listen}", flush=True)
        stop.wait()
        token.undeclare()  # type: ignore[no-untyped-call]
        for queryable in queryables:
            queryable.undeclare()  # type: ignore[no-untyped-call]  # zenoh's stubs lack "-> None"
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
