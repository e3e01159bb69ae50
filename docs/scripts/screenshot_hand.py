"""Screenshots of the web UI with the iCub hand's own meshes, for docs/web.md.

Starts `workbench serve` on a free 127.0.0.1 port, opens it in headless Chromium (/usr/bin/chromium through
Playwright, as tests/test_web_browser.py does) and writes two images: the hand at rest, and a
trial on the tennis ball (stabilized condition, seed 0) in its squeeze, or at its end if the page shows it first.

Usage: python docs/scripts/screenshot_hand.py [--out-dir docs]
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path

from workbench.web.measure import ServerProcess, launch_chromium, text_input, wait_for_scene

TIMEOUT_MS = 120_000
#: Closes the page's notifications (the software-WebGL warning would cover the scene).
CLOSE_NOTIFICATIONS_JS = "() => document.querySelectorAll('.mantine-Notification-closeButton').forEach(b => b.click())"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=Path(__file__).resolve().parents[1])
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as runs, ServerProcess(args=["--runs-dir", runs]) as srv, \
            sync_playwright() as pw, launch_chromium(pw, viewport=(1600, 900)) as context:
        context.set_default_timeout(TIMEOUT_MS)
        page = context.new_page()
        wait_for_scene(page, srv.url, timeout_ms=TIMEOUT_MS)
        page.get_by_role("button", name="whole hand").click()
        time.sleep(3.0)  # software WebGL: let the meshes arrive and a few frames render
        page.evaluate(CLOSE_NOTIFICATIONS_JS)
        rest = args.out_dir / "web_hand.png"
        page.screenshot(path=str(rest))
        text_input(page, "seed").fill("0")
        page.get_by_role("button", name="Run trial").click()
        # the phase line shows the current phase in capitals; a trial that ends before its squeeze ends the wait too
        page.wait_for_function("() => /▶ SQUEEZE|Trial #1 .* (completed|failed)/.test(document.body.innerText)")
        page.get_by_role("button", name="pinch close-up").click()
        time.sleep(1.0)
        page.evaluate(CLOSE_NOTIFICATIONS_JS)
        trial = args.out_dir / "web_hand_trial.png"
        page.screenshot(path=str(trial))
        page.get_by_text(re.compile(r"Trial #1 tennis_ball, stabilized, seed 0 (completed|failed)")).first.wait_for()
    print(f"wrote {rest} and {trial}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
