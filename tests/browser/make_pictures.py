"""Make the pictures in docs/: the viewer after planning paper-partial, and paper-partial's SVG.

    python -m tests.browser.make_pictures [--algorithm visibility|direction]

Uses the browser tests' harness: Debian's Chromium with the project's flags and a served app on a
loopback port, stopped when done. A planner that fails (say, one not finished yet) is reported and
the picture made with the other one.
"""

from __future__ import annotations

import argparse
import logging
import sys
import tempfile
from pathlib import Path

import planner
from service.render import render_svg
from tests.scenarios import load_environment

from .harness import CHROMIUM, CHROMIUM_FLAGS, ROOT, ensure_chromium, serve

logger = logging.getLogger("make_pictures")

SCENARIO = "paper-partial"


def _plan(algorithm: str) -> tuple[str, planner.Plan]:
    env = load_environment(SCENARIO)
    for name in dict.fromkeys([algorithm, *planner.ALGORITHMS]):
        try:
            return name, planner.plan(env, algorithm=name)
        except Exception as exc:  # a planner that is not ready: say so, try the other
            logger.warning("%s planner failed (%s: %s); trying the next", name, type(exc).__name__, exc)
    raise SystemExit("no planner could plan paper-partial")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algorithm", choices=planner.ALGORITHMS, default="visibility")
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    algorithm, plan = _plan(args.algorithm)
    args.out.mkdir(parents=True, exist_ok=True)
    svg_path = args.out / f"{SCENARIO}.svg"
    svg_path.write_text(render_svg(load_environment(SCENARIO), plan), encoding="utf-8")
    logger.info("wrote %s (%s)", svg_path, algorithm)

    reason = ensure_chromium()
    if reason is not None:
        logger.error("no screenshot: %s", reason)
        return 1
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, serve(Path(tmp) / "serve.log") as base, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_FLAGS, headless=True)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(f"{base}/")
        page.wait_for_selector(f"#example option[value='{SCENARIO}']", state="attached")
        page.select_option("#example", SCENARIO)
        page.wait_for_selector(f"#scenario-name:has-text('{SCENARIO}')")
        page.select_option("#algorithm", algorithm)
        page.click("#plan")
        page.wait_for_selector("#plan-path", state="attached")
        wait = page.locator("#waits li")
        if wait.count():
            wait.first.click()  # the moment the robot starts waiting: the reason is in the picture
            # the controls column scrolls on its own (the click scrolled it): show it from the top
            page.evaluate("document.querySelector('#controls').scrollTop = 0")
        shot = args.out / "screenshot-viewer.png"
        page.screenshot(path=str(shot))
        browser.close()
    logger.info("wrote %s (%s)", shot, algorithm)
    return 0


if __name__ == "__main__":
    sys.exit(main())
