"""``detour render`` and ``detour plan --svg`` helpers, on a parser built here as service.cli wires them."""

from __future__ import annotations

import argparse
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from service import core
from service.render_cli import CannotRender, add_cli, add_svg_option, write_plan_svg
from tests.scenarios import EXAMPLES, load_document


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="detour")
    commands = parser.add_subparsers(dest="command", required=True)
    add_cli(commands)
    add_svg_option(commands.add_parser("plan"))
    args = parser.parse_args(argv)
    status: int = args.run(args)
    return status


def saved_plan(tmp_path: Path, name: str, **planner: str) -> Path:
    body = {**load_document(name), "planner": planner} if planner else load_document(name)
    path = tmp_path / f"{name}.plan.json"
    path.write_text(json.dumps(core.handle_plan_object(body).document))
    return path


def test_render_writes_the_picture_of_a_saved_plan(tmp_path: Path) -> None:
    plan = saved_plan(tmp_path, "paper-partial", algorithm="direction")
    out = tmp_path / "out.svg"
    assert run(["render", str(EXAMPLES / "paper-partial.json"), str(plan), "-o", str(out)]) == 0
    root = ET.fromstring(out.read_text())
    assert [e for e in root.iter() if e.get("id") == "path"]


def test_render_to_stdout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan = saved_plan(tmp_path, "edge-start-blocked")
    assert run(["render", str(EXAMPLES / "edge-start-blocked.json"), str(plan)]) == 0
    root = ET.fromstring(capsys.readouterr().out)
    assert any(e.get("class") == "err" for e in root.iter())


@pytest.mark.parametrize(
    ("scenario", "plan", "message"),
    [
        ("missing.json", "plan.json", "cannot read"),
        ("junk.json", "plan.json", "is not valid JSON"),
        ("bad.json", "plan.json", "bad.json: robot.radius: Input should be greater than or equal to 0"),
        ("good.json", "junk.json", "junk.json is not valid JSON"),
        ("good.json", "list.json", "list.json is not a JSON object"),
        ("good.json", "wrong.json", "wrong.json: "),
    ],
)
def test_render_explains_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], scenario: str, plan: str, message: str
) -> None:
    (tmp_path / "junk.json").write_text("{nope")
    (tmp_path / "list.json").write_text("[]")
    (tmp_path / "good.json").write_text(json.dumps(load_document("paper-static")))
    (tmp_path / "bad.json").write_text(
        json.dumps({**load_document("paper-static"), "robot": {"radius": -1, "speed": 1}})
    )
    (tmp_path / "wrong.json").write_text(json.dumps({"status": "ok", "waypoints": 3}))
    saved_plan(tmp_path, "paper-static", algorithm="direction").rename(tmp_path / "plan.json")
    assert run(["render", str(tmp_path / scenario), str(tmp_path / plan), "-o", str(tmp_path / "o.svg")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o.svg").exists()


def test_write_plan_svg_for_detour_plan(tmp_path: Path) -> None:
    document = core.handle_plan_object(
        {**load_document("paper-dynamic"), "planner": {"algorithm": "direction"}}
    )
    out = tmp_path / "plan.svg"
    write_plan_svg(EXAMPLES / "paper-dynamic.json", document.document, out)
    ET.fromstring(out.read_text())
    with pytest.raises(CannotRender, match="cannot write"):
        write_plan_svg(
            EXAMPLES / "paper-dynamic.json", document.document, tmp_path / "no" / "such" / "dir.svg"
        )
