"""Service settings: one pydantic-settings model, read from ``DETOUR_*`` environment variables.

Built lazily by :func:`get_settings` (never at import time, so tests and the CLI can change the
environment first), and overridable: :func:`service.app.create_app` takes a ``Settings``; the CLI's
``detour serve`` flags override the environment (they are written back into it so that uvicorn's
worker processes, which build their own app, see them too).

Names: ``DETOUR_PORT=9000``, ``DETOUR_API_TOKEN=...``, ``DETOUR_CORS_ORIGINS=https://a,https://b``
(commas or a JSON list), nested Zenoh settings with a double underscore: ``DETOUR_ZENOH__MODE=client``.
The two Zenoh endpoint lists also answer to the single-underscore names the Zenoh issue gives them,
``DETOUR_ZENOH_LISTEN`` and ``DETOUR_ZENOH_CONNECT`` (the double-underscore names win when both are
set).
"""

from __future__ import annotations

import json
import os
import re
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, SecretStr, field_validator
from pydantic.fields import FieldInfo
from pydantic_settings import BaseSettings, NoDecode, PydanticBaseSettingsSource, SettingsConfigDict

from schemas.environment import DEFAULT_LIMITS, MAX_BATCH

__all__ = ["Settings", "ZenohSettings", "get_settings"]

LogLevel = Literal["critical", "error", "warning", "info", "debug"]

# Lists from the environment: "a,b" or a JSON list; NoDecode stops pydantic-settings from insisting
# on JSON.
CommaList = Annotated[list[str], NoDecode]


def _split(value: Any) -> Any:
    if isinstance(value, str):
        text = value.strip()
        if text.startswith("["):
            return json.loads(text)
        return [item.strip() for item in text.split(",") if item.strip()]
    return value


# One or more key-expression chunks without wildcards or special characters: the prefix is joined
# with fixed suffixes ("<prefix>/plan", ...), so it must itself be a plain, canonical key.
_PREFIX = re.compile(r"[A-Za-z0-9_.\-]+(/[A-Za-z0-9_.\-]+)*")


class ZenohSettings(BaseModel):
    """The Zenoh transport (:mod:`service.zenoh_adapter`).

    ``enabled`` is off for an app built in a program or a test (no socket opened unasked);
    ``detour serve`` turns it on unless told ``--no-zenoh`` or ``DETOUR_ZENOH__ENABLED=false``.
    ``listen``, ``connect`` and ``mode`` left at their defaults give way to a ``config_file`` that
    sets them; see :func:`service.zenoh_config.build_config` for the whole rule.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    enabled: bool = False
    mode: Literal["peer", "client"] = "peer"
    listen: CommaList = Field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    connect: CommaList = Field(default_factory=list)
    prefix: str = Field("detour", min_length=1, description="key expression prefix of the queryables")
    config_file: Path | None = None
    threads: int = Field(
        2,
        ge=1,
        le=64,
        description="threads that plan the Zenoh requests not small enough to answer on Zenoh's own "
        "threads (see inline_max_obstacles)",
    )
    queue_size: int = Field(
        64, ge=1, le=100_000, description="Zenoh requests waiting for a thread; beyond: 'overloaded'"
    )

    _lists = field_validator("listen", "connect", mode="before")(_split)

    @field_validator("prefix")
    @classmethod
    def _plain_key(cls, value: str) -> str:
        if not _PREFIX.fullmatch(value):
            raise ValueError("must be a plain key expression such as 'detour' or 'site/detour'")
        return value


class _ZenohEndpointAliases(PydanticBaseSettingsSource):
    """``DETOUR_ZENOH_LISTEN`` / ``_CONNECT`` / ``_CONFIG``: the short names of the Zenoh issues.

    Ranked below the regular environment source, so ``DETOUR_ZENOH__LISTEN`` wins over its alias.
    """

    ALIASES = {
        "DETOUR_ZENOH_LISTEN": "listen",
        "DETOUR_ZENOH_CONNECT": "connect",
        "DETOUR_ZENOH_CONFIG": "config_file",
    }

    def get_field_value(self, field: FieldInfo, field_name: str) -> tuple[Any, str, bool]:
        return None, field_name, False  # unused: __call__ reads the two variables itself

    def __call__(self) -> dict[str, Any]:
        found = {key: os.environ[name] for name, key in self.ALIASES.items() if os.environ.get(name)}
        return {"zenoh": found} if found else {}


class Settings(BaseSettings):
    """Everything the service can be told. Defaults are safe: loopback only, no CORS, no token."""

    model_config = SettingsConfigDict(
        env_prefix="DETOUR_",
        env_nested_delimiter="__",
        extra="forbid",
        frozen=True,
    )

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    workers: int = Field(1, ge=1, le=64)
    log_level: LogLevel = "info"
    log_format: Literal["text", "json"] = Field(
        "text", description="'json': one JSON object per record, the request log's fields as keys"
    )
    api_token: SecretStr | None = Field(
        None, description="when set, every /v1 route needs 'Authorization: Bearer <token>'"
    )
    cors_origins: CommaList = Field(default_factory=list)

    max_body_bytes: int = Field(2_000_000, ge=1)
    max_header_bytes: int = Field(
        16_384, ge=1024, description="request line and headers at most; beyond, 431 (detour serve)"
    )
    header_timeout_s: float = Field(
        10.0, gt=0, description="a request's head must arrive within this; else 408 (detour serve)"
    )
    body_timeout_s: float = Field(
        30.0, gt=0, description="a request's body must arrive within this; else 408"
    )
    keep_alive_timeout_s: float = Field(
        5.0, gt=0, description="an idle keep-alive connection is closed after this (detour serve)"
    )
    max_obstacles: int = Field(10_000, ge=0, le=DEFAULT_LIMITS.max_obstacles)
    max_polygon_points: int = Field(10_000, ge=3, le=DEFAULT_LIMITS.max_polygon_points)
    max_batch: int = Field(
        100, ge=1, le=MAX_BATCH, description="items of one batch at most; more is 413 'too_large'"
    )
    max_batch_budget_ms: int = Field(
        10_000,
        ge=1,
        description="one overall time budget per batch; items it does not reach are 'timeout'",
    )
    default_time_budget_ms: int = Field(1_000, ge=1, description="when a request names none")
    max_time_budget_ms: int = Field(10_000, ge=1, description="the most a request may ask for")
    max_in_flight: int = Field(
        512, ge=1, description="per process; beyond it requests get 503 'overloaded' at once"
    )
    inline_max_obstacles: int = Field(
        32,
        ge=0,
        le=1_000,
        description="a static visibility request with at most this many obstacles (16 polygon points "
        "each on average) plans where it was received — HTTP's event loop, Zenoh's callback thread — "
        "without a hop to a planning thread (0: every plan on the planning threads)",
    )
    planning_threads: int = Field(
        4,
        ge=1,
        le=256,
        description="plans run at once per process; the rest queue (their budget not yet running)",
    )

    prepared_maps: int = Field(
        32, ge=0, le=10_000, description="prepared static maps kept for requests that share them (0: off)"
    )
    prepared_maps_bytes: int = Field(
        256 * 2**20,
        ge=0,
        description="bytes of prepared maps kept at most (an estimate per map); the least recently "
        "used go first, and a larger map is not kept",
    )
    examples_dir: Path | None = Field(
        None, description="scenario files shown as request examples in /docs; default: the bundled ones"
    )
    zenoh: ZenohSettings = Field(default_factory=ZenohSettings)

    _lists = field_validator("cors_origins", mode="before")(_split)

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        aliases = _ZenohEndpointAliases(settings_cls)
        return init_settings, env_settings, aliases, dotenv_settings, file_secret_settings


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read from the environment on first use (``cache_clear()`` to re-read)."""
    return Settings()
