"""The README's Python examples run: the in-process one as it is, the two clients against a real
``detour serve`` on loopback ports (the endpoints in the text are swapped for the test server's)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from service.process import detour_serve, free_port

ROOT = Path(__file__).resolve().parent.parent


def python_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("<!-- BEGIN python-examples") : text.index("<!-- END python-examples -->")]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def run(code: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120, env=os.environ
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_readme_python_examples_run(tmp_path: Path) -> None:
    in_process, over_http, over_zenoh = python_blocks()
    assert "waits for ['agv']" in run(in_process)
    zenoh_endpoint = f"tcp/127.0.0.1:{free_port()}"
    args = ["--log-level", "warning", "--zenoh-listen", zenoh_endpoint]
    with (tmp_path / "serve.log").open("wb") as sink, detour_serve(args, output=sink) as (_, port):
        http_out = run(over_http.replace("http://127.0.0.1:8000", f"http://127.0.0.1:{port}"))
        assert http_out.strip() and "no path" not in http_out
        zenoh_out = run(over_zenoh.replace("tcp/127.0.0.1:7447", zenoh_endpoint))
        assert zenoh_out.startswith("ok {")
