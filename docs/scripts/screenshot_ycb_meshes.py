"""Screenshots of the web UI drawing the YCB-style meshes, for objects_ycb/README.md ("YCB-style meshes").

Starts `workbench serve` on a free 127.0.0.1 port, opens it in headless Chromium (as screenshot_hand.py does),
and for each object given runs a stabilized trial (seed 0) and captures the pinch close-up in its squeeze
(or at the trial's end if the page shows that first): docs/web_ycb_<key>.png.

Usage: python docs/scripts/screenshot_ycb_meshes.py [--objects baseball,pear] [--out-dir docs]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from workbench.web.measure import ServerProcess, choose, launch_chromium, text_input, wait_for_scene

TIMEOUT_MS = 180_000
CLOSE_NOTIFICATIONS_JS = "() => document.querySelectorAll('.mantine-Notification-closeButton').forEach(b => b.click())"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", default="baseball,pear")
    parser.add_argument("--out-dir", type=Path, default=Path(__file__).resolve().parents[1])
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    written = []
    with tempfile.TemporaryDirectory() as runs, ServerProcess(args=["--runs-dir", runs]) as srv, \
            sync_playwright() as pw, launch_chromium(pw, viewport=(1600, 900)) as context:
        context.set_default_timeout(TIMEOUT_MS)
        page = context.new_page()
        wait_for_scene(page, srv.url, timeout_ms=TIMEOUT_MS)
        for n, key in enumerate(args.objects.split(","), start=1):
            choose(page, "object", key)
            text_input(page, "seed").fill("0")
            page.get_by_role("button", name="Run trial").click()
            page.wait_for_function(
                f"() => /▶ SQUEEZE|Trial #{n} .* (completed|failed)/.test(document.body.innerText)")
            page.get_by_role("button", name="pinch close-up").click()
            time.sleep(2.0)  # software WebGL: let the object's mesh arrive and a few frames render
            page.evaluate(CLOSE_NOTIFICATIONS_JS)
            path = args.out_dir / f"web_ycb_{key}.png"
            page.screenshot(path=str(path))
            written.append(path)
            page.get_by_text(f"Trial #{n} {key}, stabilized, seed 0 ").first.wait_for()
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
