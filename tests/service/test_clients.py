"""Both Python clients against the real ``detour serve`` on loopback: HTTP (sync and async) and
Zenoh answer the same pydantic models, and fail the same way.

One server for the module, on free ports: HTTP on 127.0.0.1, Zenoh listening on an explicit
``tcp/127.0.0.1:PORT`` (multicast scouting off, as every session here); the client connects to it
in client mode. The server is stopped by its PID when the module ends.
"""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from pathlib import Path

import pytest

import planner
import schemas
from planner.verify import verify
from schemas.convert import to_environment
from schemas.plan import ErrorDocument, PlanDocument
from service.answers import PlanRejected
from service.client import DetourClient
from service.http_client import AsyncHTTPClient, HTTPClient
from service.process import detour_serve, free_port
from tests.scenarios import EXAMPLES, load_document, load_environment

from .helpers import assert_valid_plan


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, str]]:
    """(HTTP base URL, Zenoh endpoint) of one ``detour serve``."""
    log = tmp_path_factory.mktemp("clients") / "serve.log"
    zenoh_endpoint = f"tcp/127.0.0.1:{free_port()}"
    args = ["--log-level", "warning", "--zenoh", "--zenoh-listen", zenoh_endpoint]
    with log.open("wb") as sink, detour_serve(args, output=sink) as (_, port):
        yield f"http://127.0.0.1:{port}", zenoh_endpoint


def scenario(name: str) -> schemas.PlanRequest:
    return schemas.load_environment(EXAMPLES / f"{name}.json")


def test_load_environment_reads_a_scenario_as_the_request_it_is(tmp_path: Path) -> None:
    request = scenario("paper-partial")
    assert isinstance(request, schemas.PlanRequest)
    assert [o.id for o in request.obstacles] == [o["id"] for o in load_document("paper-partial")["obstacles"]]
    plan = planner.plan(to_environment(request), algorithm="direction")  # the in-process path
    assert plan.waits and verify(load_environment("paper-partial"), plan).ok
    bad = tmp_path / "bad.json"
    bad.write_text('{"robot": {"radius": -1, "speed": 1}, "start": [0, 0], "goal": [1, 1]}')
    with pytest.raises(ValueError, match="robot.radius"):
        schemas.load_environment(bad)


def test_http_client_answers_models(served: tuple[str, str]) -> None:
    base, _ = served
    with HTTPClient(base) as detour:
        assert detour.ready().status == "ready"
        result = detour.plan(scenario("paper-partial"))
        assert isinstance(result, PlanDocument) and result.status == "ok"
        assert_valid_plan(load_environment("paper-partial"), result.model_dump(mode="json"))
        assert {w.obstacle for w in result.waits} <= {o.id for o in scenario("paper-partial").obstacles}
        as_dict = detour.plan(load_document("paper-static"))  # a plain JSON object works too
        assert isinstance(as_dict, PlanDocument)
        walled = detour.plan(scenario("edge-goal-walled"))
        assert isinstance(walled, ErrorDocument) and walled.status == "no_path"
        assert walled.error.code == "no_path"
        with pytest.raises(PlanRejected) as rejected:
            detour.plan(scenario("edge-start-blocked"))
        assert (rejected.value.status, rejected.value.code) == (422, "start_blocked")
        assert rejected.value.error.error.obstacle == "box"
        batch = detour.plan_batch([scenario("paper-static"), scenario("edge-start-blocked")])
        assert [r.status for r in batch] == ["ok", "error"]
        svg = detour.plan_svg(scenario("paper-static"))
        assert svg.lstrip().startswith("<svg") or svg.lstrip().startswith("<?xml")


def test_async_http_client_answers_the_same(served: tuple[str, str]) -> None:
    base, _ = served

    async def main() -> tuple[list[PlanDocument | ErrorDocument], PlanRejected]:
        async with AsyncHTTPClient(base) as detour:
            assert (await detour.ready()).status == "ready"
            results = await asyncio.gather(
                detour.plan(scenario("paper-static")), detour.plan(scenario("edge-goal-walled"))
            )
            try:
                await detour.plan(scenario("edge-goal-blocked"))
            except PlanRejected as exc:
                return list(results), exc
            raise AssertionError("a blocked goal was planned")

    (ok, walled), rejected = asyncio.run(main())
    assert isinstance(ok, PlanDocument)
    with HTTPClient(base) as sync:
        again = sync.plan(scenario("paper-static"))
    assert isinstance(again, PlanDocument) and again.waypoints == ok.waypoints
    assert isinstance(walled, ErrorDocument) and walled.status == "no_path"
    assert (rejected.status, rejected.code, rejected.error.error.obstacle) == (422, "goal_blocked", "disc")


def test_zenoh_client_answers_the_models_http_does(served: tuple[str, str]) -> None:
    base, endpoint = served
    with DetourClient([endpoint], mode="client", timeout=20.0) as detour, HTTPClient(base) as http:
        assert detour.wait_for_replicas(1, timeout=10.0)
        result = detour.plan(scenario("paper-partial"))
        assert isinstance(result, PlanDocument)
        expected = http.plan(scenario("paper-partial"))
        assert isinstance(expected, PlanDocument)
        assert result.waypoints == expected.waypoints and result.waits == expected.waits
        walled = detour.plan(scenario("edge-goal-walled"))
        assert isinstance(walled, ErrorDocument) and walled.status == "no_path"
        with pytest.raises(PlanRejected) as rejected:
            detour.plan(load_document("edge-start-blocked"))
        assert rejected.value.status is None
        assert rejected.value.error == ErrorDocument.model_validate(
            {**rejected.value.document, "request_id": None}
        )
        assert (rejected.value.code, rejected.value.error.error.obstacle) == ("start_blocked", "box")
        with detour.robot("amr-7") as link:
            answer = link.request(scenario("paper-static"), request_id="r-1", timeout=20.0)
        assert isinstance(answer, PlanDocument) and answer.request_id == "r-1"
