"""Prepared static maps are shared by requests with the same static part, and only by those."""

from __future__ import annotations

import json
import threading
import time
from typing import Any

import pytest

import planner
from schemas.convert import to_environment
from schemas.environment import PlanRequest
from service import core
from service.core import handle_plan
from service.prepared import PreparedMaps, estimate_bytes, static_key
from service.settings import Settings
from tests.scenarios import SCENARIO_NAMES, load_document


def _in(seconds: float) -> float:
    return time.perf_counter() + seconds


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


def test_the_key_is_the_same_for_the_same_body_and_changes_with_any_static_coordinate_or_id() -> None:
    doc = load_document("paper-static")
    key = static_key(request("paper-static"), "visibility", "exact")
    assert static_key(PlanRequest.model_validate_json(json.dumps(doc)), "visibility", "exact") == key
    first = doc["obstacles"][0]
    nudged = {
        **first,
        "shape": {**first["shape"], "min": [first["shape"]["min"][0] + 1e-9, first["shape"]["min"][1]]},
    }
    renamed = {**first, "id": first["id"] + "-other"}  # a cached map's obstacles name the errors
    for changed in (nudged, renamed):
        other = request("paper-static", obstacles=[changed, *doc["obstacles"][1:]])
        assert static_key(other, "visibility", "exact") != key


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_every_scenarios_key_is_a_dict_key_equal_for_the_same_body_and_apart_from_a_moved_vertex(
    name: str,
) -> None:
    doc = load_document(name)
    key = static_key(request(name), "visibility", "exact")
    again = static_key(PlanRequest.model_validate_json(json.dumps(doc)), "visibility", "exact")
    assert {key: 1}[again] == 1
    static = [i for i, o in enumerate(doc["obstacles"]) if "motion" not in o]
    if static:  # the last static obstacle a micrometre away: another map
        i = static[-1]
        shape = doc["obstacles"][i]["shape"]
        field = {"rectangle": "max", "circle": "center", "polygon": "points"}[shape["type"]]
        moved = json.loads(json.dumps(shape))
        if field == "points":
            moved["points"][0][0] += 1e-6
        else:
            moved[field][0] += 1e-6
        obstacles = [
            *doc["obstacles"][:i],
            {**doc["obstacles"][i], "shape": moved},
            *doc["obstacles"][i + 1 :],
        ]
        assert static_key(request(name, obstacles=obstacles), "visibility", "exact") != key


def test_a_second_request_reuses_the_map_and_gets_the_same_plan() -> None:
    maps = PreparedMaps(4)
    req = request("paper-static")
    env = to_environment(req)
    first = maps.get(req, env, algorithm="visibility", envelope=None, deadline=_in(5.0))
    second = maps.get(req, env, algorithm="visibility", envelope=None, deadline=_in(5.0))
    assert first is second and (maps.hits, maps.misses) == (1, 1)
    plain = handle_plan(req, settings=Settings(prepared_maps=0)).document
    cached = handle_plan(req, settings=Settings(prepared_maps=8)).document
    again = handle_plan(req, settings=Settings(prepared_maps=8)).document
    assert plain["length"] == cached["length"] == again["length"]


def test_the_cache_keeps_only_its_capacity() -> None:
    maps = PreparedMaps(1)
    for name in ("paper-static", "edge-u-trap", "paper-static"):
        req = request(name)
        maps.get(req, to_environment(req), algorithm="direction", envelope=None, deadline=_in(5.0))
    assert (maps.hits, maps.misses) == (0, 3)


def test_concurrent_queries_on_one_map_agree() -> None:
    settings = Settings(prepared_maps=8)
    req = request("scale-100", planner={"time_budget_ms": 10_000})  # four share one GIL
    lengths: list[float] = []

    def run() -> None:
        lengths.append(handle_plan(req, settings=settings).document["length"])

    threads = [threading.Thread(target=run) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(lengths) == 4 and max(lengths) - min(lengths) < 1e-9


# --- bounded by memory; nothing kept that failed or ran out of time -------------------------------


@pytest.fixture(autouse=True)
def _fresh_process_cache() -> None:
    core.prepared_maps.cache_clear()


def test_the_estimate_grows_with_the_map() -> None:
    small, big = request("paper-static"), request("scale-100")
    sizes = [
        estimate_bytes(planner.prepare(to_environment(r), algorithm="visibility", envelope="exact"))
        for r in (small, big)
    ]
    assert 0 < sizes[0] < sizes[1]


def test_the_cache_keeps_only_its_byte_budget() -> None:
    names = ("paper-static", "paper-partial", "edge-u-trap")
    reqs = [request(n) for n in names]
    sizes = [
        estimate_bytes(planner.prepare(to_environment(r), algorithm="visibility", envelope="exact"))
        for r in reqs
    ]
    maps = PreparedMaps(10, max_bytes=max(sizes[1] + sizes[2], sizes[0]))
    for r in reqs:
        maps.get(r, to_environment(r), algorithm="visibility", envelope=None, deadline=_in(5.0))
    assert maps.nbytes <= maps.max_bytes and len(maps) < 3
    tiny = PreparedMaps(10, max_bytes=min(sizes) - 1)  # every map is larger than the whole budget
    for r in reqs:
        assert tiny.get(r, to_environment(r), algorithm="visibility", envelope=None, deadline=_in(5.0))
    assert (len(tiny), tiny.nbytes) == (0, 0)


def test_a_preparation_past_its_budget_is_a_timeout_and_not_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    real = planner.prepare
    budgets: list[float] = []

    def slow(*args: Any, time_budget: float | None = None, **kwargs: Any) -> Any:
        assert time_budget is not None
        budgets.append(time_budget)
        time.sleep(time_budget + 0.05)  # a preparation that does not keep its budget
        return real(*args, time_budget=None, **kwargs)

    monkeypatch.setattr(planner, "prepare", slow)
    settings = Settings(prepared_maps=8)
    req = request("paper-static", planner={"time_budget_ms": 100})
    outcome = handle_plan(req, settings=settings)
    assert outcome.status == 503 and outcome.document["error"]["code"] == "timeout"
    assert "100 ms" in outcome.document["error"]["message"]
    assert len(budgets) == 1 and 0 < budgets[0] <= 0.1  # the request's budget went to prepare
    assert len(core.prepared_maps(8, settings.prepared_maps_bytes)) == 0


def test_a_failed_preparation_is_not_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    def failing(*args: Any, **kwargs: Any) -> Any:
        raise planner.BudgetExceeded("prepare ran out")

    monkeypatch.setattr(planner, "prepare", failing)
    settings = Settings(prepared_maps=8)
    outcome = handle_plan(request("paper-static"), settings=settings)
    assert outcome.status == 503 and outcome.document["error"]["code"] == "timeout"
    assert len(core.prepared_maps(8, settings.prepared_maps_bytes)) == 0


def test_a_map_is_prepared_once_for_requests_that_arrive_together(monkeypatch: pytest.MonkeyPatch) -> None:
    real = planner.prepare
    calls: list[int] = []

    def slow(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        time.sleep(0.2)
        return real(*args, **kwargs)

    monkeypatch.setattr(planner, "prepare", slow)
    settings = Settings(prepared_maps=8)
    req = request("paper-static")
    statuses: list[int] = []
    threads = [
        threading.Thread(target=lambda: statuses.append(handle_plan(req, settings=settings).status))
        for _ in range(4)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert statuses == [200] * 4 and len(calls) == 1


def test_no_query_waits_for_another_query_on_the_same_map(monkeypatch: pytest.MonkeyPatch) -> None:
    """A query blocked inside the planner does not hold the map: another on it plans meanwhile."""
    settings = Settings(prepared_maps=8)
    req = request("paper-static")
    assert handle_plan(req, settings=settings).status == 200  # the map is cached
    real = planner.plan
    entered, release = threading.Event(), threading.Event()

    def plan(*args: Any, **kwargs: Any) -> Any:
        if threading.current_thread().name == "held":
            entered.set()
            assert release.wait(10)
        return real(*args, **kwargs)

    monkeypatch.setattr(planner, "plan", plan)
    held = threading.Thread(target=lambda: handle_plan(req, settings=settings), name="held")
    held.start()
    try:
        assert entered.wait(10)
        started = time.perf_counter()
        other = handle_plan(request("paper-static", planner={"time_budget_ms": 500}), settings=settings)
        assert other.status == 200 and time.perf_counter() - started < 0.5
    finally:
        release.set()
        held.join()


def test_a_cached_map_keeps_the_static_obstacles_a_request_with_its_static_part_takes() -> None:
    """The second request converts only its moving obstacles; the static ones are the cached map's
    own objects, in their places among the moving ones."""
    maps = PreparedMaps(4)
    first = PlanRequest.model_validate(load_document("paper-static"))
    key = maps.key(first, algorithm="visibility", envelope=None)
    assert maps.static_obstacles(key) is None
    env = to_environment(first)
    maps.get(first, env, algorithm="visibility", envelope=None, deadline=_in(5.0), key=key)
    kept = maps.static_obstacles(key)
    assert kept is not None and [o.id for o in kept] == [o.id for o in env.obstacles]
    mover = {
        "id": "m",
        "shape": {"type": "circle", "center": [1, 11], "radius": 0.2},
        "motion": {"velocity": [1, 0]},
    }
    document = load_document("paper-static")
    second = PlanRequest.model_validate({**document, "obstacles": [mover, *document["obstacles"]]})
    assert maps.key(second, algorithm="visibility", envelope="exact") == key  # moving ones are not in it
    env2 = to_environment(second, static=kept)
    assert env2.obstacles[0].id == "m" and env2.obstacles[0].is_moving
    assert all(a is b for a, b in zip(env2.obstacles[1:], kept, strict=True))
    assert PreparedMaps(0).key(first, algorithm="visibility", envelope=None) is None
    with pytest.raises(ValueError, match="fewer static obstacles"):
        to_environment(second, static=kept[:-1])
    with pytest.raises(ValueError, match="more static obstacles"):
        to_environment(second, static=(*kept, kept[0]))
    # nothing moving (a robot's loop on a cached map): every obstacle is the cached one
    env3 = to_environment(first, static=kept)
    assert all(a is b for a, b in zip(env3.obstacles, kept, strict=True))
    assert (env3.robot, env3.start, env3.goal, env3.workspace) == (
        env.robot,
        env.start,
        env.goal,
        env.workspace,
    )
    with pytest.raises(ValueError, match="fewer static obstacles"):
        to_environment(first, static=kept[:-1])
    with pytest.raises(ValueError, match="more static obstacles"):
        to_environment(first, static=(*kept, kept[0]))
