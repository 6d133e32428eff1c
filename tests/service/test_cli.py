"""``detour plan``, ``detour compare`` and ``detour serve``'s settings plumbing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from schemas.plan import ErrorDocument, PlanDocument
from service import cli, core
from tests.scenarios import EXAMPLES, load_document, load_environment

from .helpers import assert_error, assert_valid_plan


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def scenario(name: str) -> str:
    return str(EXAMPLES / f"{name}.json")


@pytest.mark.parametrize("name", ["edge-start-blocked", "edge-goal-blocked"])
def test_blocked_is_exit_2_with_the_error_document(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", scenario(name)], capsys)
    assert code == 2
    doc = json.loads(out)
    expected = load_document(name)["expect"]["error"]
    assert_error(doc, expected, obstacle=doc["error"]["obstacle"], field=expected.split("_")[0])
    assert err.count("\n") == 1 and err.startswith(f"detour: {expected}: ")


def test_unreadable_and_malformed_files_are_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(["plan", str(tmp_path / "missing.json")], capsys)
    assert code == 2 and json.loads(out)["error"]["code"] == "invalid" and "cannot read" in err
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    code, out, err = run(["plan", str(broken)], capsys)
    assert code == 2 and "not valid JSON" in json.loads(out)["error"]["message"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**load_document("edge-empty"), "robot": {"radius": -1, "speed": 1}}))
    code, out, err = run(["plan", str(bad)], capsys)
    assert code == 2
    assert_error(json.loads(out), "invalid", field="robot.radius")
    assert err.strip() == "detour: invalid: robot.radius: Input should be greater than or equal to 0"


def test_output_file_receives_the_document(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "plan.json"
    code, out, err = run(["plan", scenario("edge-start-blocked"), "-o", str(target)], capsys)
    assert code == 2 and out == ""
    ErrorDocument.model_validate_json(target.read_text())


def test_flags_replace_the_files_planner_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[Any] = []

    def handle(obj: Any, **kwargs: Any) -> Any:
        seen.append(obj)
        return core.Outcome(200, {"status": "ok"})

    monkeypatch.setattr(core, "handle_plan_object", handle)
    path = tmp_path / "s.json"
    path.write_text(
        json.dumps(
            {**load_document("edge-empty"), "planner": {"algorithm": "direction", "time_budget_ms": 5}}
        )
    )
    cli.plan_file(path, algorithm="visibility", envelope="box")
    assert seen[-1]["planner"] == {"algorithm": "visibility", "envelope": "box", "time_budget_ms": 5}
    cli.plan_file(path)
    assert seen[-1]["planner"] == {"algorithm": "direction", "time_budget_ms": 5}


def test_compare_of_a_blocked_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["compare", scenario("edge-start-blocked")], capsys)
    assert code == 2
    lines = out.splitlines()
    assert lines[0].split() == [
        "planner",
        "envelope",
        "status",
        "length",
        "m",
        "arrival",
        "s",
        "waits",
        "compute",
        "ms",
    ]
    assert lines[1].split() == ["visibility", "exact", "start_blocked", "-", "-", "-", "-"]
    assert lines[2].split() == ["direction", "box", "start_blocked", "-", "-", "-", "-"]


def test_format_comparison_aligns_numbers() -> None:
    ok = {"status": "ok", "length": 21.5, "duration": 40.25, "waits": [{}], "compute_ms": 0.5}
    table = cli.format_comparison(
        [("visibility", "exact", ok), ("direction", "box", {"error": {"code": "no_path"}})]
    )
    assert table.splitlines()[1].split() == ["visibility", "exact", "ok", "21.500", "40.250", "1", "0.50"]
    assert table.splitlines()[2].split() == ["direction", "box", "no_path", "-", "-", "-", "-"]


def test_serve_flags_override_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    import uvicorn

    calls: list[dict[str, Any]] = []

    def fake_run(app: str, **kwargs: Any) -> None:
        calls.append({"app": app, "multiproc": os.environ.get("PROMETHEUS_MULTIPROC_DIR"), **kwargs})

    monkeypatch.setattr(uvicorn, "run", fake_run)
    monkeypatch.setenv("DETOUR_PORT", "9100")
    monkeypatch.setenv("DETOUR_HOST", "127.0.0.2")
    assert cli.main(["serve", "--port", "9200", "--workers", "2", "--log-level", "warning"]) == 0
    call = calls[-1]
    assert call["app"] == "service.app:serve_app" and call["factory"] is True
    assert (call["host"], call["port"], call["workers"], call["log_level"]) == (
        "127.0.0.2",
        9200,
        2,
        "warning",
    )
    assert os.environ["DETOUR_PORT"] == "9200"  # what the worker processes will read
    assert call["multiproc"] is not None and not Path(call["multiproc"]).exists()  # removed afterwards
    assert call["access_log"] is False
    assert call["log_config"]["loggers"]["service"]["level"] == "WARNING"
    # several workers share one socket: each takes one connection per wake-up (cli._balance_accepts)
    assert os.environ["UV_TCP_SINGLE_ACCEPT"] == "1"


def test_serve_keeps_the_operators_accept_setting_and_one_worker_needs_none(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import uvicorn

    monkeypatch.setattr(uvicorn, "run", lambda app, **kwargs: None)
    assert cli.main(["serve", "--workers", "1"]) == 0
    assert "UV_TCP_SINGLE_ACCEPT" not in os.environ
    monkeypatch.setenv("UV_TCP_SINGLE_ACCEPT", "0")
    assert cli.main(["serve", "--workers", "2"]) == 0
    assert os.environ["UV_TCP_SINGLE_ACCEPT"] == "0"


def test_serve_refuses_bad_settings(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("DETOUR_MAX_BODY_BYTES", "lots")
    assert cli.main(["serve"]) == 2
    assert "invalid settings" in capsys.readouterr().err


def test_python_dash_m_service_is_the_same_command() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "service", "--help"], capture_output=True, text=True, check=True
    )
    assert "plan" in result.stdout and "compare" in result.stdout and "serve" in result.stdout


# --- with the real planners -------------------------------------------------------------------


def test_plan_prints_the_plan_document(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(
        ["plan", scenario("paper-static"), "--algorithm", "direction", "--envelope", "box"], capsys
    )
    assert code == 0 and err == ""
    doc = json.loads(out)
    PlanDocument.model_validate(doc)
    assert (doc["algorithm"], doc["envelope"]) == ("direction", "box")
    assert_valid_plan(load_environment("paper-static"), doc)


def test_no_path_is_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", scenario("edge-goal-walled")], capsys)
    assert code == 1 and json.loads(out)["status"] == "no_path" and err.startswith("detour: no_path: ")


def test_timeout_is_exit_3(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", scenario("scale-1000"), "--time-budget-ms", "1"], capsys)
    assert code == 3 and json.loads(out)["error"]["code"] == "timeout"


def test_compare_prints_both_planners(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["compare", scenario("paper-static")], capsys)
    assert code == 0
    rows = [line.split() for line in out.splitlines()[1:]]
    assert [r[:3] for r in rows] == [["visibility", "exact", "ok"], ["direction", "box", "ok"]]
    assert float(rows[0][3]) <= float(rows[1][3]) + 1e-9  # the shortest path is never longer


# --- conventions: --version, defaults and exit codes in --help, stdin, parse-time refusals ---------


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stopped:
        cli.main(["--version"])
    assert stopped.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("detour ") and out.strip() != "detour"


def test_help_lists_defaults_and_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.main(["plan", "--help"])
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps lines where it likes
    for default in ("else visibility", "exact for visibility", "DETOUR_DEFAULT_TIME_BUDGET_MS (1000)"):
        assert default in out
    for code, status in cli.EXIT_CODES.items():
        assert code in out and f" {status} " in out
    assert f" {cli.EXIT_INTERNAL} an internal error" in out


def test_plan_dash_reads_stdin(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import io

    data = Path(scenario("paper-static")).read_bytes()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))
    code, out, _ = run(["plan", "-"], capsys)
    assert code == 0 and json.loads(out)["status"] == "ok"


def test_direction_with_the_exact_envelope_is_refused_when_parsing(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as stopped:
        cli.main(["plan", scenario("paper-static"), "--algorithm", "direction", "--envelope", "exact"])
    assert stopped.value.code == 2
    assert "--algorithm direction works on the paper's box envelopes only" in capsys.readouterr().err


def test_json_logs_put_the_request_fields_in_one_object() -> None:
    import logging.config

    config = cli._log_config("info", "json")
    logging.config.dictConfig(config)
    try:
        handler = logging.getLogger("service").handlers[0]
        record = logging.LogRecord(
            "service.middleware", logging.INFO, __file__, 1, "POST /v1/plan 200", (), None
        )
        record.status = 200
        record.duration_ms = 1.5
        line = json.loads(handler.format(record))
        assert line["message"] == "POST /v1/plan 200" and line["status"] == 200 and line["duration_ms"] == 1.5
        assert line["levelname"] == "INFO" and line["name"] == "service.middleware"
    finally:
        logging.config.dictConfig({"version": 1, "disable_existing_loggers": False})
        for name in ("service", "planner", "uvicorn", "uvicorn.error", "uvicorn.access"):
            logger = logging.getLogger(name)
            logger.handlers.clear()
            logger.propagate = True
            logger.setLevel(logging.NOTSET)
