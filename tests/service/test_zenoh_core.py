"""The Zenoh transport without a network: the pure step, keys, rendezvous, configuration, flags."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service import cli, core
from service.app import create_app
from service.errors import Overloaded, error_outcome
from service.replicas import owner_of, rendezvous_order
from service.settings import Settings, ZenohSettings
from service.zenoh_adapter import BUSY_MESSAGE, answer, refusal
from service.zenoh_config import build_config, describe, ephemeral_endpoint
from service.zenoh_keys import Keys
from tests.layering import imported_packages
from tests.scenarios import load_document

from .helpers import PLANNING_HEADERS, assert_error, error_body
from .test_core import SMALL

LOOPBACK_PREFIXES = ("tcp/127.", "tcp/[::1]")


@pytest.fixture(scope="module")
def http() -> Iterator[TestClient]:
    """HTTP's answers to compare with (an app without Zenoh)."""
    with TestClient(create_app(Settings())) as client:
        yield client


# --- the pure bytes -> bytes step --------------------------------------------------------------


def test_answer_is_the_core_step_with_reply_or_reply_err() -> None:
    settings = Settings()
    payload = json.dumps({**load_document("paper-static"), "request_id": "a"}).encode()
    core.handle_plan_bytes(payload, settings=settings)  # the map's memo warm: the same stats after
    result = answer(payload, settings=settings)
    assert result.ok and result.status == 200
    document = json.loads(result.body)
    assert document["status"] == "ok" and document["request_id"] == "a"
    status, body = core.handle_plan_bytes(payload, settings=settings)
    expected = json.loads(body)
    assert {**document, "compute_ms": 0} == {**expected, "compute_ms": 0}


def test_a_point_robot_is_planned_over_the_message_path_too() -> None:
    from .test_http import POINT_ROBOT

    result = answer(json.dumps(POINT_ROBOT).encode(), settings=Settings())
    assert result.ok and result.status == 200
    assert json.loads(result.body)["status"] == "ok"


def test_no_path_is_a_normal_reply() -> None:
    result = answer(json.dumps(load_document("edge-goal-walled")).encode(), settings=Settings())
    assert result.ok and result.status == 200
    assert json.loads(result.body)["status"] == "no_path"


@pytest.mark.parametrize(
    ("payload", "status", "code", "field"),
    [
        (b"{", 422, "invalid", None),
        (b"", 422, "invalid", None),
        (json.dumps({**SMALL, "robot": {"radius": -1, "speed": 1}}).encode(), 422, "invalid", "robot.radius"),
        (json.dumps(load_document("edge-start-blocked")).encode(), 422, "start_blocked", "start"),
    ],
)
def test_errors_are_reply_err_with_the_http_status(
    payload: bytes, status: int, code: str, field: str | None
) -> None:
    result = answer(payload, settings=Settings())
    assert not result.ok and result.status == status
    document = json.loads(result.body)
    assert_error(document, code, obstacle=document["error"]["obstacle"], field=field)


JUNK: list[bytes] = [
    b"{nope",
    b"",
    b" ",
    b"[1,",
    b"\xff\xfe{}",
    b"\xef\xbb\xbf{}",
    b'{"a": 1} trailing',
    b"[" * 100_000,
    b'{"a": ' * 50_000 + b"1" + b"}" * 50_000,
    b'"just a string"',
    b"null",
    b"[1, 2, 3]",
    b'{"a": "\\ud800"}',
    b'{"robot": {"radius": NaN, "speed": 1}, "start": [0, 0], "goal": [1, 1]}',
    b'{"robot": {"radius": 1, "speed": 1}, "start": [1e999, 0], "goal": [1, 1]}',
    b'{"robot": {"radius": 1, "speed": 1}, "start": [' + b"9" * 500 + b', 0], "goal": [1, 1]}',
    b'{"robot": "x", "start": [0, 0], "goal": [1, 1]}',
    b'{"robot": {"radius": 1, "speed": 1}, "start": [0, 0], "goal": [1, 1], "obstacles": [5]}',
    b'{"robot": {"radius": 1, "speed": 1}, "start": [0, 0], "goal": [1, 1], "request_id": 5}',
    json.dumps({**SMALL, "colour": "red", "request_id": "c"}).encode(),
    json.dumps({**SMALL, "start": [0, "one"]}).encode(),
    json.dumps({**SMALL, "planner": {"time_budget_ms": 10**7}}).encode(),
    json.dumps(
        {
            **SMALL,
            "obstacles": [
                {"id": "r", "shape": {"type": "polygon", "points": [[5, 5], [6, 5], [6, 6], [5, 5]]}}
            ],
        }
    ).encode(),
]


@pytest.mark.parametrize("payload", JUNK, ids=range(len(JUNK)))
def test_the_message_path_words_every_failure_as_http_does(http: TestClient, payload: bytes) -> None:
    """Even the messages match: a body the fast parser refuses is parsed again as FastAPI does."""
    result = answer(payload, settings=Settings())
    response = http.post("/v1/plan", content=payload, headers=PLANNING_HEADERS)
    assert (result.status, json.loads(result.body)) == (response.status_code, response.json())
    assert not result.ok


def test_a_refusal_is_overloaded_and_echoes_the_request_id() -> None:
    result = refusal(json.dumps({**SMALL, "request_id": "r7"}).encode())
    assert (result.ok, result.status) == (False, 503)
    assert json.loads(result.body) == error_body("overloaded", BUSY_MESSAGE, request_id="r7")
    status, document = error_outcome(Overloaded(BUSY_MESSAGE))
    assert json.loads(refusal(b"{junk").body) == document and status == 503


# --- keys and rendezvous -----------------------------------------------------------------------


def test_keys() -> None:
    keys = Keys("site/detour")
    assert keys.plan == "site/detour/plan"
    assert keys.replica_plan("z1") == "site/detour/replicas/z1/plan"
    assert keys.replica_of("site/detour/replicas/z1") == "z1"
    assert keys.replica_of("site/detour/replicas/z1/plan") is None
    assert keys.robot_of("site/detour/robots/r-2/request") == "r-2"
    assert keys.robot_of("site/detour/robots/r-2/plan") is None
    assert keys.robot_of("other/robots/r-2/request") is None
    assert keys.robot_plan("r-2") == "site/detour/robots/r-2/plan"


def test_rendezvous_is_deterministic_balanced_and_moves_only_the_dead_ones_keys() -> None:
    replicas = ["a1", "b2", "c3"]
    robots = [f"robot-{i}" for i in range(3000)]
    owners = {r: owner_of(r, replicas) for r in robots}
    assert owners == {r: owner_of(r, list(reversed(replicas))) for r in robots}  # order-free
    share = Counter(owners.values())
    assert all(800 < n < 1200 for n in share.values()), share
    survivors = ["a1", "c3"]
    for robot in robots:
        after = owner_of(robot, survivors)
        if owners[robot] != "b2":
            assert after == owners[robot]  # nobody else's robots move
        else:
            assert after == rendezvous_order(robot, replicas)[1]  # to the next in its order
    assert owner_of("x", []) is None


def test_hashes_agree_across_processes() -> None:
    """Rendezvous must not use Python's per-process randomised hash."""
    code = "from service.replicas import owner_of; print(owner_of('robot-7', ['a', 'b', 'c', 'd']))"
    outs = {
        subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, "PYTHONHASHSEED": seed},
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        for seed in ("1", "2")
    }
    assert outs == {owner_of("robot-7", ["a", "b", "c", "d"]) + "\n"}


# --- the effective configuration ----------------------------------------------------------------


def test_the_default_configuration_stays_on_loopback_and_announces_nothing() -> None:
    network = describe(build_config(Settings().zenoh))
    assert network == {
        "mode": "peer",
        "listen": ["tcp/127.0.0.1:7447"],
        "connect": [],
        "multicast_scouting": False,
        "gossip": False,
    }
    assert all(e.startswith(LOOPBACK_PREFIXES) for e in network["listen"] + network["connect"])


def test_the_default_of_detour_serve_is_the_same(monkeypatch: pytest.MonkeyPatch) -> None:
    import uvicorn

    monkeypatch.setattr(uvicorn, "run", lambda *args, **kwargs: None)
    assert cli.main(["serve"]) == 0
    settings = Settings()  # what a worker reads from the environment the CLI wrote
    assert settings.zenoh.enabled is True
    assert describe(build_config(settings.zenoh)) == describe(build_config(ZenohSettings()))


def test_client_mode_listens_nowhere_and_needs_an_endpoint() -> None:
    network = describe(build_config(ZenohSettings(mode="client", connect=["tcp/127.0.0.1:7448"])))
    assert network["listen"] == [] and network["connect"] == ["tcp/127.0.0.1:7448"]
    assert network["multicast_scouting"] is False and network["gossip"] is False
    with pytest.raises(ValueError, match="connect"):
        build_config(ZenohSettings(mode="client"))


def test_a_config_file_sets_the_rest_and_the_safety_keys_stay(tmp_path: Path) -> None:
    quiet = tmp_path / "quiet.json5"
    quiet.write_text(
        "{\n  // nothing about scouting: Detour's safety keys apply\n"
        '  listen: { endpoints: ["tcp/127.0.0.1:17447"] },\n'
        "  transport: { unicast: { max_sessions: 50 } },\n}\n"
    )
    config = build_config(ZenohSettings(config_file=quiet))
    network = describe(config)
    assert network["listen"] == ["tcp/127.0.0.1:17447"]  # the file's: none was given
    assert network["multicast_scouting"] is False and network["gossip"] is False
    assert json.loads(config.get_json("transport/unicast/max_sessions")) == 50
    given = build_config(ZenohSettings(config_file=quiet, listen=["tcp/127.0.0.1:17448"]))
    assert describe(given)["listen"] == ["tcp/127.0.0.1:17448"]  # a given value wins over the file


def test_ephemeral_endpoints() -> None:
    assert ephemeral_endpoint("tcp/127.0.0.1:7447") == "tcp/127.0.0.1:0"
    assert ephemeral_endpoint("tcp/[::1]:7447") == "tcp/[::1]:0"
    assert ephemeral_endpoint("tcp/127.0.0.1:7447#iface=lo") == "tcp/127.0.0.1:0#iface=lo"
    assert ephemeral_endpoint("unixsock-stream//tmp/z.sock") is None


# --- settings and flags --------------------------------------------------------------------------


def test_endpoint_variables_with_the_issues_names(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DETOUR_ZENOH_LISTEN", "tcp/127.0.0.1:1,tcp/127.0.0.1:2")
    monkeypatch.setenv("DETOUR_ZENOH_CONNECT", "tcp/127.0.0.1:3")
    s = Settings()
    assert s.zenoh.listen == ["tcp/127.0.0.1:1", "tcp/127.0.0.1:2"]
    assert s.zenoh.connect == ["tcp/127.0.0.1:3"]
    monkeypatch.setenv("DETOUR_ZENOH__CONNECT", "tcp/127.0.0.1:4")
    assert Settings().zenoh.connect == ["tcp/127.0.0.1:4"]  # the nested name wins


@pytest.mark.parametrize("prefix", ["a/*", "a//b", "/a", "a/", "a$b", "a?b", "a#b"])
def test_a_prefix_must_be_a_plain_key(prefix: str) -> None:
    with pytest.raises(ValueError):
        ZenohSettings(prefix=prefix)


def test_serve_writes_the_zenoh_flags_for_the_workers(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uvicorn

    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(uvicorn, "run", lambda app, **kwargs: calls.append(kwargs))
    config = tmp_path / "z.json5"
    config.write_text("{}")
    argv = [
        "serve",
        "--zenoh-mode",
        "client",
        "--zenoh-connect",
        "tcp/127.0.0.1:7001",
        "--zenoh-connect",
        "tcp/127.0.0.1:7002",
        "--zenoh-listen",
        "tcp/127.0.0.1:7003",
        "--zenoh-prefix",
        "site/detour",
        "--zenoh-config",
        str(config),
    ]
    assert cli.main(argv) == 0 and calls
    z = Settings().zenoh
    assert (z.enabled, z.mode, z.prefix, z.config_file) == (True, "client", "site/detour", config.resolve())
    assert z.connect == ["tcp/127.0.0.1:7001", "tcp/127.0.0.1:7002"]
    assert z.listen == ["tcp/127.0.0.1:7003"]
    assert cli.main(["serve", "--no-zenoh"]) == 0
    assert Settings().zenoh.enabled is False


def test_serve_respects_zenoh_disabled_in_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    import uvicorn

    monkeypatch.setattr(uvicorn, "run", lambda *args, **kwargs: None)
    monkeypatch.setenv("DETOUR_ZENOH__ENABLED", "false")
    assert cli.main(["serve"]) == 0
    assert Settings().zenoh.enabled is False


def test_the_robot_client_imports_no_planner_numpy_or_web_framework() -> None:
    """It answers the wire models (pydantic), nothing heavier: a robot need not carry the planner."""
    among = ["planner", "numpy", "shapely", "fastapi", "starlette", "uvicorn", "prometheus_client"]
    assert imported_packages(["service.client", "service.http_client"], among) == set()
