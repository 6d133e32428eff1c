"""The core stays free of the wire and transport layers: planner <- schemas <- service."""

from __future__ import annotations

import subprocess
import sys


def test_importing_planner_pulls_in_neither_pydantic_fastapi_nor_zenoh() -> None:
    code = (
        "import sys, planner, planner.verify, planner.visibility, planner.direction, planner.sipp\n"
        "print(' '.join(sorted({m.split('.')[0] for m in sys.modules} "
        "& {'pydantic', 'fastapi', 'starlette', 'zenoh', 'schemas', 'service', 'uvicorn'})))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
