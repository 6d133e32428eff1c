"""The Zenoh session of a replica: its effective configuration, and opening it beside other workers.

Why a module of its own: the configuration is a security boundary (which sockets the service opens,
whether it announces itself on the LAN), so it is built in one place, by one rule, and tested.

The rule (:func:`build_config`), key by key:

* **Safety keys** — ``scouting/multicast/enabled`` and ``scouting/gossip/enabled`` are ``false``
  unless the JSON5 ``config_file`` sets them itself. Zenoh's own defaults are ``true`` for both:
  a peer would announce itself by UDP multicast to the whole LAN and learn (and then dial) every
  address its neighbours gossip about. Detour only ever talks to the endpoints it is given.
* **mode, listen, connect** — the value from :class:`~service.settings.ZenohSettings` when it was
  given (a flag or a ``DETOUR_ZENOH__*`` variable); else the config file's, when the file sets it;
  else Detour's default: peer mode, listen ``tcp/127.0.0.1:7447`` (nothing in client mode, which
  cannot listen), connect nowhere. Zenoh's own default listen endpoint, ``tcp/[::]:0``, would
  accept connections on every interface, so it never survives.
* **everything else** — the config file's, else Zenoh's defaults.

Several uvicorn workers start the same app, so they all try to listen on the same endpoint; only
the first can. :func:`open_session` lets a peer of a multi-worker server that finds its listen
endpoint in use listen on an ephemeral port of the same host instead and *connect* to the endpoint
it could not take, so every worker joins the same Zenoh network as one more replica (see
``docs/zenoh.md`` for what that means for robots in peer mode).
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import zenoh

if TYPE_CHECKING:
    from .settings import ZenohSettings

__all__ = [
    "SAFETY_KEYS",
    "OpenedSession",
    "build_config",
    "client_config",
    "describe",
    "ephemeral_endpoint",
    "open_session",
]

logger = logging.getLogger(__name__)

SAFETY_KEYS: dict[str, Any] = {
    "scouting/multicast/enabled": False,
    "scouting/gossip/enabled": False,
}
"""Applied to every configuration Detour builds, unless a config file sets the key explicitly."""

# "tcp/127.0.0.1:7447", "tcp/[::1]:7447", "udp/host:7447#iface=lo" (metadata after # or ?)
_ENDPOINT = re.compile(r"(?P<proto>[a-z0-9]+)/(?P<host>\[[^\]]*\]|[^:/\[\]]+):(?P<port>\d+)(?P<rest>[#?].*)?")
_UNSPECIFIED = {"0.0.0.0": "127.0.0.1", "[::]": "[::1]"}


def _get(config: zenoh.Config, key: str) -> Any:
    """A key's value as a Python value (``None`` where it is unset)."""
    return json.loads(config.get_json(key))


def _put(config: zenoh.Config, key: str, value: Any) -> None:
    config.insert_json5(key, json.dumps(value))


def _endpoints(config: zenoh.Config, key: str, mode: str) -> list[str]:
    """``listen/endpoints`` or ``connect/endpoints`` as a list (they may be given per mode)."""
    value = _get(config, key)
    if isinstance(value, dict):
        value = value.get(mode) or []
    return [str(v) for v in value or []]


def build_config(
    settings: ZenohSettings,
    *,
    listen: Sequence[str] | None = None,
    connect: Sequence[str] | None = None,
) -> zenoh.Config:
    """The effective Zenoh configuration for ``settings`` (the rule is in the module docstring).

    ``listen``/``connect``, when given, replace whatever the settings and the file say (used by
    :func:`open_session` for a worker whose listen endpoint is taken).

    Raises
    ------
    zenoh.ZError
        If the config file cannot be read or a value is not valid for Zenoh.
    ValueError
        For client mode without any endpoint to connect to (with multicast scouting off a client
        would find nothing).
    """
    given = settings.model_fields_set
    config = zenoh.Config.from_file(settings.config_file) if settings.config_file else zenoh.Config()
    pristine = zenoh.Config()
    for key, value in SAFETY_KEYS.items():
        if _get(config, key) is None:
            _put(config, key, value)
    if "mode" in given or _get(config, "mode") is None:
        _put(config, "mode", settings.mode)
    mode = str(_get(config, "mode"))

    def from_file(key: str) -> bool:
        return bool(_get(config, key) != _get(pristine, key))

    if listen is not None:
        _put(config, "listen/endpoints", list(listen))
    elif "listen" in given:
        _put(config, "listen/endpoints", list(settings.listen))
    elif not from_file("listen/endpoints"):
        _put(config, "listen/endpoints", list(settings.listen) if mode == "peer" else [])
    if connect is not None:
        _put(config, "connect/endpoints", list(connect))
    elif "connect" in given or not from_file("connect/endpoints"):
        _put(config, "connect/endpoints", list(settings.connect))
    if mode == "client" and not _endpoints(config, "connect/endpoints", mode):
        raise ValueError("Zenoh client mode needs an endpoint to connect to (--zenoh-connect)")
    return config


def client_config(
    connect: Sequence[str],
    *,
    mode: str = "peer",
    listen: Sequence[str] = (),
    credentials: tuple[str, str] | None = None,
) -> zenoh.Config:
    """A configuration for a robot-side or test session: explicit endpoints only, no scouting.

    ``credentials`` (user, password) authenticate the session to a replica whose Zenoh config file
    requires Zenoh's user/password authentication (``transport/auth/usrpwd``; see ``docs/zenoh.md``).
    """
    config = zenoh.Config()
    for key, value in SAFETY_KEYS.items():
        _put(config, key, value)
    _put(config, "mode", mode)
    _put(config, "listen/endpoints", list(listen))
    _put(config, "connect/endpoints", list(connect))
    if credentials is not None:
        _put(config, "transport/auth/usrpwd/user", credentials[0])
        _put(config, "transport/auth/usrpwd/password", credentials[1])
    return config


def describe(config: zenoh.Config) -> dict[str, Any]:
    """The parts of ``config`` that decide what goes on the network (for logs and tests)."""
    mode = str(_get(config, "mode"))
    return {
        "mode": mode,
        "listen": _endpoints(config, "listen/endpoints", mode),
        "connect": _endpoints(config, "connect/endpoints", mode),
        "multicast_scouting": _get(config, "scouting/multicast/enabled"),
        "gossip": _get(config, "scouting/gossip/enabled"),
    }


def ephemeral_endpoint(endpoint: str) -> str | None:
    """``endpoint`` with port 0 (any free port of the same host), or ``None`` if it has no port."""
    match = _ENDPOINT.fullmatch(endpoint)
    if match is None:
        return None
    return f"{match['proto']}/{match['host']}:0{match['rest'] or ''}"


def _dialable(endpoint: str) -> str:
    """An endpoint to connect to for a listen endpoint (a wildcard host means this machine)."""
    match = _ENDPOINT.fullmatch(endpoint)
    if match is None or match["host"] not in _UNSPECIFIED:
        return endpoint
    return f"{match['proto']}/{_UNSPECIFIED[match['host']]}:{match['port']}{match['rest'] or ''}"


def _address_in_use(exc: BaseException) -> bool:
    text = str(exc).lower()
    return "address already in use" in text or "address in use" in text


@dataclass(frozen=True, slots=True)
class OpenedSession:
    """A session and the network part of the configuration it was opened with."""

    session: zenoh.Session
    config: dict[str, Any]
    shared_listen: bool
    """True when another process held the listen endpoint, so this one listens on an ephemeral
    port and connects to it (a second uvicorn worker)."""


def open_session(settings: ZenohSettings, *, share_taken_listen: bool = False) -> OpenedSession:
    """Open the replica's session.

    With ``share_taken_listen`` (several workers share the settings), a peer whose listen endpoint
    is taken listens on an ephemeral port and connects to the taken endpoint instead. Without it a
    taken endpoint is an error: a lone process must not come up unreachable where it was told to be.

    Raises whatever :func:`build_config` raises, and :class:`zenoh.ZError` when Zenoh cannot open
    the session (a listen endpoint taken, a bad address...).
    """
    config = build_config(settings)
    network = describe(config)
    try:
        return OpenedSession(zenoh.open(config), network, shared_listen=False)
    except zenoh.ZError as exc:
        shareable = share_taken_listen and network["mode"] == "peer" and network["listen"]
        if not shareable or not _address_in_use(exc):
            raise
        taken = network["listen"]
    listen = [e for e in (ephemeral_endpoint(t) for t in taken) if e is not None]
    connect = list(dict.fromkeys([*network["connect"], *(_dialable(t) for t in taken)]))
    config = build_config(settings, listen=listen, connect=connect)
    session = zenoh.open(config)
    logger.info(
        "Zenoh listen endpoint %s is taken (another worker?): listening on %s and connecting to it",
        ", ".join(taken),
        ", ".join(listen) or "nothing",
    )
    return OpenedSession(session, describe(config), shared_listen=True)
