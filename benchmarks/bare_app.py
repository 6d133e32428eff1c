"""The bare FastAPI app that ``benchmarks/http_load.py`` measures beside Detour, as a floor.

One ``async`` route ``POST /v1/plan`` that reads the body and answers a fixed small plan document:
what FastAPI and uvicorn cost with no validation, no planning and no middleware. Served with
``uvicorn benchmarks.bare_app:app`` under the same options and worker count as ``detour serve``.
"""

from __future__ import annotations

from fastapi import FastAPI, Request, Response

__all__ = ["app"]

app = FastAPI()

_ANSWER = b'{"status":"ok","waypoints":[]}'


@app.get("/readyz")
async def readyz() -> Response:
    return Response(b'{"status":"ready"}', media_type="application/json")


@app.post("/v1/plan")
async def plan(request: Request) -> Response:
    await request.body()
    return Response(_ANSWER, media_type="application/json")
