"""Prepared static maps are shared by requests with the same static part, and only by those."""

from __future__ import annotations

import threading

from schemas.convert import to_environment
from schemas.environment import PlanRequest
from service.core import handle_plan
from service.prepared import PreparedMaps, static_key
from service.settings import Settings
from tests.scenarios import load_document


def request(name: str, **changes: object) -> PlanRequest:
    return PlanRequest.model_validate({**load_document(name), **changes})


def test_the_key_ignores_start_goal_speed_and_moving_obstacles() -> None:
    base = request("paper-partial")
    moved = request(
        "paper-partial",
        start=[6.5, 2.0],
        goal=[16.0, 10.0],
        robot={**load_document("paper-partial")["robot"], "speed": 1.0},
    )
    only_static = request(
        "paper-partial",
        obstacles=[o for o in load_document("paper-partial")["obstacles"] if "motion" not in o],
    )
    key = static_key(base, "visibility", "exact")
    assert static_key(moved, "visibility", "exact") == key
    assert static_key(only_static, "visibility", "exact") == key


def test_the_key_changes_with_what_the_map_is_built_from() -> None:
    base = request("paper-static")
    doc = load_document("paper-static")
    bigger = request("paper-static", robot={**doc["robot"], "clearance": 0.2})
    fewer = request("paper-static", obstacles=doc["obstacles"][1:])
    key = static_key(base, "visibility", "exact")
    assert static_key(base, "visibility", "box") != key
    assert static_key(base, "direction", "box") != key
    assert static_key(bigger, "visibility", "exact") != key
    assert static_key(fewer, "visibility", "exact") != key


def test_a_second_request_reuses_the_map_and_gets_the_same_plan() -> None:
    maps = PreparedMaps(4)
    req = request("paper-static")
    env = to_environment(req)
    with maps.use(req, env, algorithm="visibility", envelope=None, time_budget=5.0) as first:
        pass
    with maps.use(req, env, algorithm="visibility", envelope=None, time_budget=5.0) as second:
        pass
    assert first is second and (maps.hits, maps.misses) == (1, 1)
    plain = handle_plan(req, settings=Settings(prepared_maps=0)).document
    cached = handle_plan(req, settings=Settings(prepared_maps=8)).document
    again = handle_plan(req, settings=Settings(prepared_maps=8)).document
    assert plain["length"] == cached["length"] == again["length"]


def test_the_cache_keeps_only_its_capacity() -> None:
    maps = PreparedMaps(1)
    for name in ("paper-static", "edge-u-trap", "paper-static"):
        req = request(name)
        with maps.use(req, to_environment(req), algorithm="direction", envelope=None, time_budget=5.0):
            pass
    assert (maps.hits, maps.misses) == (0, 3)


def test_concurrent_queries_on_one_map_take_turns_and_agree() -> None:
    settings = Settings(prepared_maps=8)
    req = request("scale-100")
    lengths: list[float] = []

    def run() -> None:
        lengths.append(handle_plan(req, settings=settings).document["length"])

    threads = [threading.Thread(target=run) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(lengths) == 4 and max(lengths) - min(lengths) < 1e-9
