"""Fuzzing: schemathesis against the app's own OpenAPI schema, in-process (ASGI), bounded.

No input may get a 5xx — except the documented 503s: ``timeout`` when a (fuzzed, possibly huge)
environment exhausts its planning budget, and ``/readyz`` saying ``not_ready`` — and every response
must match the schema the app publishes. Examples per operation are bounded so the suite stays
fast; in CI the generation is derandomised, so a red run is reproducible rather than flaky.
"""

from __future__ import annotations

import os
from typing import Any

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis import Case, CheckContext, Response
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from service.app import create_app
from service.settings import Settings

MAX_EXAMPLES = 30

app = create_app(Settings(default_time_budget_ms=500, max_time_budget_ms=2000))
schema = schemathesis.openapi.from_asgi("/openapi.json", app)


def no_server_error_but_timeouts(ctx: CheckContext, response: Response, case: Case[Any]) -> bool | None:
    if response.status_code == 503:
        body = response.json()
        if body.get("status") == "not_ready" or body.get("error", {}).get("code") == "timeout":
            return None
    return not_a_server_error(ctx, response, case)


CHECKS = [
    no_server_error_but_timeouts,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]


@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    derandomize=bool(os.environ.get("CI")),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)
def test_api_conforms_to_its_own_schema(case: Case[Any]) -> None:
    response = case.call()
    case.validate_response(response, checks=CHECKS)
