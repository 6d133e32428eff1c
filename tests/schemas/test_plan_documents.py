"""The response documents of :mod:`schemas.convert` against the response models of :mod:`schemas.plan`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import TypeAdapter

from planner import GoalBlocked, NoPath
from planner.model import Alternative, Plan, Wait
from schemas.convert import error_document, plan_document, planner_error_document
from schemas.plan import ErrorDocument, PlanDocument, PlanResponse


def _plan() -> Plan:
    waypoints = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 10.0], [3.0, 4.0, 12.5], [6.0, 8.0, 22.5]])
    return Plan(
        waypoints=waypoints,
        waits=(Wait((np.float64(3.0), np.float64(4.0)), np.float64(10.0), np.float64(2.5), "cart"),),
        algorithm="visibility",
        envelope="exact",
        compute_ms=np.float64(0.75),
        alternatives=(Alternative(((0.0, 0.0), (6.0, 8.0)), 10.0),),
        lower_bound=np.float64(20.0),
        stats={"expansions": np.int64(12)},  # type: ignore[dict-item]  # numpy on purpose
    )


def test_plan_document_is_a_valid_plan_document_of_plain_values() -> None:
    doc = plan_document(_plan(), request_id="r-1")
    model = PlanDocument.model_validate(doc)
    assert model.length == pytest.approx(10.0)
    assert doc["duration"] == 22.5
    assert doc["waits"] == [{"position": [3.0, 4.0], "t_start": 10.0, "duration": 2.5, "obstacle": "cart"}]
    assert [s["length"] for s in doc["segments"]] == [5.0, 5.0]  # the wait is no segment
    assert doc["request_id"] == "r-1"
    # plain Python values only: numpy scalars would trip JSON serialisers
    assert type(doc["compute_ms"]) is float and type(doc["stats"]["expansions"]) is int
    assert type(doc["waits"][0]["t_start"]) is float and type(doc["lower_bound"]) is float
    json.dumps(doc, allow_nan=False)


def test_plan_document_segments_are_the_plans_segments() -> None:
    plan = _plan()
    doc = plan_document(plan)
    assert doc["segments"] == [
        {"start": [*s.start], "end": [*s.end], "t_start": s.t_start, "t_end": s.t_end, "length": s.length}
        for s in plan.segments
    ]
    assert doc["waypoints"] == [{"x": x, "y": y, "t": t} for x, y, t in plan.waypoints.tolist()]
    assert (doc["length"], doc["duration"]) == (plan.length, plan.duration)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6), st.booleans()), min_size=1, max_size=60)
)
def test_a_documents_figures_are_the_plans_to_the_bit(steps: list[tuple[float, float, bool]]) -> None:
    """The document takes its segments and length from one pass over the waypoints; they are the
    plan's own, exactly (waits included: a step that stays put is no segment)."""
    rows, t = [], 0.0
    for x, y, stay in steps:
        if stay and rows:
            x, y = rows[-1][0], rows[-1][1]
        rows.append([x, y, t])
        t += 1.0
    plan = Plan(waypoints=np.array(rows), waits=(), algorithm="visibility", envelope="exact")
    doc = plan_document(plan)
    assert doc["length"] == plan.length
    assert doc["segments"] == [
        {"start": [*s.start], "end": [*s.end], "t_start": s.t_start, "t_end": s.t_end, "length": s.length}
        for s in plan.segments
    ]


def test_request_id_is_left_out_when_there_is_none() -> None:
    assert "request_id" not in plan_document(_plan())


def test_error_documents() -> None:
    doc = planner_error_document(
        GoalBlocked("goal too close", obstacle_id="box", field="goal"), request_id="x"
    )
    ErrorDocument.model_validate(doc)
    assert doc == {
        "status": "error",
        "error": {"code": "goal_blocked", "message": "goal too close", "obstacle": "box", "field": "goal"},
        "request_id": "x",
    }
    no_path = planner_error_document(NoPath("walled in"))
    assert no_path["status"] == "no_path" and no_path["error"]["code"] == "no_path"
    ErrorDocument.model_validate(no_path)


def test_plan_response_tells_plans_from_errors_by_status() -> None:
    adapter: TypeAdapter[PlanDocument | ErrorDocument] = TypeAdapter(PlanResponse)
    assert isinstance(adapter.validate_python(plan_document(_plan())), PlanDocument)
    assert isinstance(adapter.validate_python(error_document("timeout", "late")), ErrorDocument)


def test_response_models_forbid_unknown_keys() -> None:
    doc = plan_document(_plan())
    doc["extra"] = 1
    with pytest.raises(ValueError):
        PlanDocument.model_validate(doc)
    assert PlanDocument.model_json_schema()["additionalProperties"] is False


def test_conversion_doctests() -> None:
    import doctest

    import schemas.convert

    result = doctest.testmod(schemas.convert)
    assert result.attempted > 0 and result.failed == 0
