"""Helpers of the Zenoh tests: replicas and sessions on free loopback ports, one-reply queries.

Every session here has multicast scouting and gossip off and explicit ``tcp/127.0.0.1`` endpoints
(:func:`service.zenoh_config.client_config`, or the adapter's own defaults with a free port).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import zenoh

from service.process import free_port
from service.settings import Settings, ZenohSettings
from service.zenoh_adapter import ZenohAdapter
from service.zenoh_config import client_config

__all__ = ["Reply", "endpoint", "get_one", "peer", "replica", "zenoh_settings"]


def endpoint(port: int) -> str:
    return f"tcp/127.0.0.1:{port}"


def zenoh_settings(*, connect: tuple[str, ...] = (), **zenoh_fields: Any) -> tuple[Settings, str]:
    """Settings with Zenoh on (a free listen port unless given) and that listen endpoint."""
    listen = zenoh_fields.pop("listen", None) or [endpoint(free_port())]
    service_fields = {k: zenoh_fields.pop(k) for k in list(zenoh_fields) if k in Settings.model_fields}
    z = ZenohSettings(enabled=True, listen=listen, connect=list(connect), **zenoh_fields)
    return Settings(zenoh=z, **service_fields), listen[0]


@contextmanager
def replica(*, connect: tuple[str, ...] = (), **fields: Any) -> Iterator[tuple[ZenohAdapter, str]]:
    """A started in-process replica (closed afterwards) and its listen endpoint."""
    settings, listen = zenoh_settings(connect=connect, **fields)
    adapter = ZenohAdapter(settings)
    adapter.start()
    try:
        yield adapter, listen
    finally:
        adapter.close()


@contextmanager
def peer(*endpoints: str, mode: str = "peer") -> Iterator[zenoh.Session]:
    """A Zenoh session connected to ``endpoints`` only (listening nowhere), closed afterwards."""
    session = zenoh.open(client_config(list(endpoints), mode=mode))
    try:
        yield session
    finally:
        session.close()


@dataclass(frozen=True)
class Reply:
    """The one reply of a query: normal (``ok``) or ``reply_err``, its document and metadata."""

    ok: bool
    document: dict[str, Any]
    encoding: str
    attachment: str | None
    key: str | None


def get_one(session: zenoh.Session, key: str, payload: bytes, *, timeout: float = 10.0) -> Reply:
    """Query ``key`` and return its single reply (asserting there is exactly one)."""
    replies = list(session.get(key, payload=payload, timeout=timeout))
    assert len(replies) == 1, [str(r.err.payload.to_string()) if r.err else r.ok for r in replies]
    reply = replies[0]
    if reply.ok is not None:
        sample = reply.ok
        attachment = sample.attachment.to_string() if sample.attachment is not None else None
        return Reply(
            True,
            json.loads(sample.payload.to_bytes()),
            str(sample.encoding),
            attachment,
            str(sample.key_expr),
        )
    assert reply.err is not None
    return Reply(False, json.loads(reply.err.payload.to_bytes()), str(reply.err.encoding), None, None)
