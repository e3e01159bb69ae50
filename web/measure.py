"""Measure the web UI end to end: `python -m workbench.web.measure [--object KEY] [--condition C] [--trials N]`.

Starts `workbench serve` in a subprocess on a free port, opens it in headless Chromium (Debian's
`/usr/bin/chromium`, driven by Playwright), presses "Run trial" and reports:

- click to first scene update: from the click (timed in the page) until the thumb's fingertip moves in the
  page's scene tree (`window.__viserMutable.nodePoseData`);
- the scene update rate the page sees during the live trial (distinct fingertip poses per second), and the
  rate the server pushed (from its log line).

The helpers (`ServerProcess`, `launch_chromium`, `wait_for_scene`, the probe JavaScript) are shared with
tests/test_web_browser.py. Software WebGL is slow: expect the page's rate to be limited by rendering.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync")
#: A node the scene always has: the thumb's fingertip.
PROBE_NODE = "/hand/r_hand_thumb_3"

#: Records every change of PROBE_NODE's pose (page time, ms) into window.__wbProbe.
PROBE_JS = """
(name) => {
  const probe = {changes: [], clickAt: null, last: null, name};
  window.__wbProbe = probe;
  const read = () => {
    const d = window.__viserMutable && window.__viserMutable.nodePoseData[name];
    return d ? JSON.stringify([d.position, d.wxyz]) : null;
  };
  probe.last = read();
  probe.frames = 0;
  const raf = () => { probe.frames++; if (!probe.stopped) requestAnimationFrame(raf); };
  requestAnimationFrame(raf);
  probe.timer = setInterval(() => {
    const k = read();
    if (k !== probe.last) { probe.changes.push(performance.now()); probe.last = k; }
  }, 2);
  return true;
}
"""

#: Clicks a button by its text, recording the page time of the click.
CLICK_JS = """
(label) => {
  const buttons = [...document.querySelectorAll('button')].filter(b => b.innerText.trim() === label);
  if (!buttons.length) return false;
  if (window.__wbProbe) window.__wbProbe.clickAt = performance.now();
  buttons[0].click();
  return true;
}
"""


def free_port() -> int:
    """A TCP port that was free a moment ago on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServerProcess:
    """`workbench serve` in a subprocess, its output collected; a context manager that stops it with SIGINT.

    Args:
        port: TCP port (None: a free one).
        args: extra command-line arguments.
        timeout_s: how long to wait for the "open http://..." line.
        env: extra environment variables.

    Attributes:
        url: the page's address.
        worker_pid: the simulation worker's process id.
        returncode: exit status after `stop()`.
    """

    def __init__(self, *, port: int | None = None, args: Sequence[str] = (), timeout_s: float = 90.0,
                 env: dict[str, str] | None = None):
        self.port = port or free_port()
        self.env = dict(env or {})
        self.timeout_s = timeout_s
        self.argv = [sys.executable, "-m", "workbench.commands.cli", "serve", "--host", "127.0.0.1", "--port",
                     str(self.port), *args]
        self.lines: list[str] = []
        self.url: str | None = None
        self.worker_pid: int | None = None
        self.returncode: int | None = None
        self._ready = threading.Event()
        self.process: subprocess.Popen | None = None

    def start(self) -> "ServerProcess":
        env = dict(os.environ, PYTHONUNBUFFERED="1", **self.env)
        self.process = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                        env=env, start_new_session=True)
        threading.Thread(target=self._read, daemon=True).start()
        if not self._ready.wait(self.timeout_s) or self.url is None:
            self.stop()
            raise RuntimeError("workbench serve did not start:\n" + "\n".join(self.lines[-30:]))
        return self

    def _read(self) -> None:
        assert self.process is not None and self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.append(line.rstrip("\n"))
            m = re.search(r"open (http://\S+) \(simulation worker pid (\d+|None)", line)
            if m:
                self.url = m.group(1)
                self.worker_pid = int(m.group(2)) if m.group(2).isdigit() else None
                self._ready.set()
        self._ready.set()

    def log(self, pattern: str) -> list[str]:
        return [ln for ln in self.lines if re.search(pattern, ln)]

    def stop(self, timeout_s: float = 20.0) -> int | None:
        """Ctrl-C (SIGINT) to the server, as a user would; kill it if it does not stop in time."""
        if self.process is None or self.process.poll() is not None:
            self.returncode = self.process.returncode if self.process else None
            return self.returncode
        self.process.send_signal(signal.SIGINT)
        try:
            self.returncode = self.process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.returncode = self.process.wait(5)
        return self.returncode

    def __enter__(self) -> "ServerProcess":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()


@contextlib.contextmanager
def launch_chromium(playwright: Any, *, viewport: tuple[int, int] = (1600, 1000)) -> Iterator[Any]:
    """A persistent Chromium context with a fresh user-data directory (Playwright refuses --user-data-dir in
    `launch`, so `launch_persistent_context` takes it); yields the context, whose `new_page()` opens tabs."""
    with tempfile.TemporaryDirectory(prefix="workbench-chromium-") as profile:
        context = playwright.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, args=list(CHROMIUM_ARGS), headless=True,
            viewport={"width": viewport[0], "height": viewport[1]})
        try:
            yield context
        finally:
            context.close()


def wait_for_scene(page: Any, url: str, *, timeout_ms: float = 90_000) -> None:
    """Open the page and wait until its scene has the hand and its GUI the Run button."""
    page.goto(url)
    page.wait_for_function(
        "(name) => window.__viserSceneTree !== undefined && Object.keys(window.__viserSceneTree.getState())"
        ".includes(name)", arg=PROBE_NODE, timeout=timeout_ms)
    page.get_by_role("button", name="Run trial").wait_for(timeout=timeout_ms)


def text_input(page: Any, label: str) -> Any:
    """The input of a viser text field by its label (its `<label for>` does not name the input's id)."""
    return page.locator(f"xpath=//label[normalize-space(.)='{label}']"
                        "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first


def choose(page: Any, label: str, option: str) -> None:
    """Pick an option of a viser dropdown."""
    page.get_by_label(label, exact=True).click()
    page.get_by_role("option", name=option, exact=True).click()


def node_pose(page: Any, name: str = PROBE_NODE) -> list | None:
    return page.evaluate("(n) => { const d = window.__viserMutable.nodePoseData[n]; "
                         "return d ? [d.position, d.wxyz] : null; }", name)


def measure(*, object_key: str, condition: str, trials: int) -> dict[str, float]:
    """Run `trials` trials from the browser at real-time speed; returns the figures (see module docstring)."""
    from playwright.sync_api import sync_playwright

    figures: dict[str, list[float]] = {"click_to_first_update_ms": [], "page_update_hz": [], "server_push_hz": []}
    with ServerProcess() as server, sync_playwright() as pw, launch_chromium(pw) as browser:
        page = browser.new_page()
        wait_for_scene(page, server.url)
        choose(page, "object", object_key)
        choose(page, "condition", condition)
        for k in range(trials):
            text_input(page, "seed").fill(str(k))
            page.evaluate(PROBE_JS, PROBE_NODE)
            before = len(server.log(r"workbench serve: trial #"))
            assert page.evaluate(CLICK_JS, "Run trial"), "no Run trial button"
            deadline = time.monotonic() + 120
            while len(server.log(r"workbench serve: trial #")) <= before and time.monotonic() < deadline:
                time.sleep(0.2)
            time.sleep(0.5)
            probe = page.evaluate("() => { clearInterval(window.__wbProbe.timer); const p = window.__wbProbe; "
                                  "p.stopped = true; return {changes: p.changes, clickAt: p.clickAt, "
                                  "frames: p.frames, now: performance.now()}; }")
            figures.setdefault("page_render_fps", []).append(
                probe["frames"] / ((probe["now"] - probe["clickAt"]) / 1000.0))
            changes = [t for t in probe["changes"] if t >= probe["clickAt"]]
            line = server.log(r"workbench serve: trial #")[-1]
            m = re.search(r"updates at ([\d.]+) Hz", line)
            if changes:
                figures["click_to_first_update_ms"].append(changes[0] - probe["clickAt"])
            if len(changes) > 2:
                figures["page_update_hz"].append((len(changes) - 1) / ((changes[-1] - changes[0]) / 1000.0))
            if m:
                figures["server_push_hz"].append(float(m.group(1)))
            print(line, flush=True)
    return {k: sum(v) / len(v) for k, v in figures.items() if v}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m workbench.web.measure", description=__doc__.split("\n\n")[0])
    parser.add_argument("--object", default="tennis_ball")
    parser.add_argument("--condition", default="benchmark")
    parser.add_argument("--trials", type=int, default=3)
    args = parser.parse_args(argv)
    if not Path(CHROMIUM).exists():
        print(f"{CHROMIUM} is missing", file=sys.stderr)
        return 2
    result = measure(object_key=args.object, condition=args.condition, trials=args.trials)
    for name, value in result.items():
        print(f"{name}: {value:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
