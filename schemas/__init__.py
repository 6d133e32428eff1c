"""The wire models (environment, plan, error body) and the one conversion layer to the planner.

``load_environment(path)`` reads a scenario file as a validated :class:`PlanRequest`; hand it to a
client (:mod:`service.http_client`, :mod:`service.client`) as it is, or to the planner in-process
through :func:`schemas.convert.to_environment`. Importing ``schemas`` loads pydantic, not the
planner (``schemas.convert`` does).
"""

from .environment import PlanRequest, dump_request, load_environment

__all__ = ["PlanRequest", "load_environment", "dump_request"]
