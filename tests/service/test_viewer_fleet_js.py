"""The viewer draws fleets: ``service/static/viewer.js`` run in Node against a minimal DOM stand-in
(``tests/service/js/viewer_fleet.js``), fed the API's real answers for ``fleet-swap``.

It loads the example, plans it through ``POST /v1/fleet/plan``, and must draw every robot's path
in its own colour and move every robot's disc with the time slider, exactly where the plan says.
(The browser tests cover the page in Chromium where it is installed; this needs only Node.)
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from tests.scenarios import load_document

from .test_fleet_http import assert_valid_fleet_document

ROOT = Path(__file__).resolve().parents[2]
NODE = shutil.which("node")


@pytest.mark.skipif(NODE is None, reason="Node.js is not installed")
def test_the_viewer_plans_a_fleet_and_moves_every_robot(client: TestClient, tmp_path: Path) -> None:
    scenario = load_document("fleet-swap")
    body = {**scenario, "planner": {"algorithm": "visibility", "envelope": "exact"}}
    plan = client.post("/v1/fleet/plan", json=body).json()
    assert plan["status"] == "ok"
    assert_valid_fleet_document(body, plan)
    answers = {
        "__example": "fleet-swap",
        "v1/examples": client.get("/v1/examples").json(),
        "v1/examples/fleet-swap": scenario,
        "v1/fleet/plan": plan,
    }
    path = tmp_path / "answers.json"
    path.write_text(json.dumps(answers))
    assert NODE is not None
    done = subprocess.run(
        [
            NODE,
            str(ROOT / "tests/service/js/viewer_fleet.js"),
            str(ROOT / "service/static/viewer.js"),
            str(path),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    drawn = json.loads(done.stdout)
    assert ["v1/fleet/plan", "POST"] in drawn["calls"] and ["v1/plan", "POST"] not in drawn["calls"]
    assert "2 robots, makespan" in drawn["status"]
    assert [p["id"] for p in drawn["paths"]] == ["east", "west"]
    assert len({p["stroke"] for p in drawn["paths"]}) == 2
    for p, robot in zip(drawn["paths"], plan["robots"], strict=True):
        points = np.array([[float(v) for v in xy.split(",")] for xy in p["points"].split()])
        np.testing.assert_allclose(points, [[w["x"], w["y"]] for w in robot["waypoints"]], atol=1e-9)
    assert drawn["slider_max"] >= plan["makespan"]
    for t, discs in ((0.0, drawn["discs_at_0"]), (9.0, drawn["discs_at_9"])):
        for robot in plan["robots"]:
            x, y = (float(v) for v in re.fullmatch(r"translate\((\S+) (\S+)\)", discs[robot["id"]]).groups())
            w = np.array([[p["x"], p["y"], p["t"]] for p in robot["waypoints"]])
            np.testing.assert_allclose(
                [x, y], [np.interp(t, w[:, 2], w[:, 0]), np.interp(t, w[:, 2], w[:, 1])]
            )
    assert drawn["arrival"].startswith(f"makespan {plan['makespan']:.3f} s")
    assert [item.split(":")[0] for item in drawn["items"]] == ["east", "west"]
