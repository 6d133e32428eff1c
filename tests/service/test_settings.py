"""Settings: DETOUR_* variables, nested Zenoh settings, lists, secrets, laziness."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from service.settings import Settings, get_settings


def test_defaults_are_safe() -> None:
    s = Settings()
    assert (s.host, s.port, s.workers) == ("127.0.0.1", 8000, 1)
    assert s.api_token is None and s.cors_origins == []
    assert s.max_body_bytes == 2_000_000
    assert s.zenoh.enabled is False and s.zenoh.mode == "peer"
    assert s.zenoh.listen == ["tcp/127.0.0.1:7447"] and s.zenoh.prefix == "detour"


def test_environment_variables_with_prefix_and_nesting(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DETOUR_PORT", "9001")
    monkeypatch.setenv("DETOUR_MAX_OBSTACLES", "50")
    monkeypatch.setenv("DETOUR_CORS_ORIGINS", "https://a.example, https://b.example")
    monkeypatch.setenv("DETOUR_ZENOH__MODE", "client")
    monkeypatch.setenv("DETOUR_ZENOH__CONNECT", '["tcp/127.0.0.1:7448"]')
    monkeypatch.setenv("DETOUR_ZENOH__LISTEN", "tcp/127.0.0.1:1,tcp/127.0.0.1:2")
    s = Settings()
    assert s.port == 9001 and s.max_obstacles == 50
    assert s.cors_origins == ["https://a.example", "https://b.example"]
    assert s.zenoh.mode == "client"
    assert s.zenoh.connect == ["tcp/127.0.0.1:7448"]
    assert s.zenoh.listen == ["tcp/127.0.0.1:1", "tcp/127.0.0.1:2"]


def test_arguments_override_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DETOUR_PORT", "9001")
    assert Settings(port=9002).port == 9002


def test_the_token_is_secret(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DETOUR_API_TOKEN", "hunter2")
    s = Settings()
    assert s.api_token is not None and s.api_token.get_secret_value() == "hunter2"
    assert "hunter2" not in repr(s) and "hunter2" not in str(s.model_dump())


def test_bad_values_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValidationError):
        Settings(port=70000)
    with pytest.raises(ValidationError):
        Settings(max_polygon_points=10**9)  # beyond the format's own cap
    monkeypatch.setenv("DETOUR_ZENOH__MODE", "router")
    with pytest.raises(ValidationError):
        Settings()


def test_get_settings_is_lazy_and_cached(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DETOUR_PORT", "9003")
    first = get_settings()
    monkeypatch.setenv("DETOUR_PORT", "9004")
    assert get_settings() is first and first.port == 9003
    get_settings.cache_clear()
    assert get_settings().port == 9004
