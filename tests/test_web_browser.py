"""End to end in a real headless Chromium: `workbench serve` in a subprocess on a free 127.0.0.1 port, driven
by Playwright through Debian's /usr/bin/chromium (no browser download).

The page's scene tree is read from what viser exposes to the page (`window.__viserSceneTree`,
`window.__viserMutable.nodePoseData`). Software WebGL is slow, so timeouts are generous and clicks few.
The last test presses Ctrl-C (SIGINT) and checks that the server and its simulation worker are gone.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

import pytest

from workbench.web.measure import CHROMIUM, CLICK_JS, PROBE_JS, PROBE_NODE, ServerProcess, choose, launch_chromium, node_pose, \
    text_input, wait_for_scene
from workbench.web.soak import settle

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"{CHROMIUM} is missing (apt-get install chromium)"),
]

TIMEOUT_MS = 90_000
RESULT = r"Trial #(\d+) tennis_ball, benchmark, seed {seed} (completed|failed \(\w+\))"


def _alive(pid: int | None) -> bool:
    if pid is None:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    runs = tmp_path_factory.mktemp("runs")
    srv = ServerProcess(args=["--runs-dir", str(runs)]).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw, launch_chromium(pw) as context:
        context.set_default_timeout(TIMEOUT_MS)
        yield context


def _probe_changes(page) -> int:
    return page.evaluate("() => window.__wbProbe.changes.length")


def _scene_names(page) -> set[str]:
    return set(page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"))


def test_run_trial_from_the_browser(server, browser, tmp_path):
    page = browser.new_page()
    wait_for_scene(page, server.url, timeout_ms=TIMEOUT_MS)
    names = _scene_names(page)
    assert {"/hand/r_hand", "/hand/r_hand_middle_3/taxels", "/object", "/overlay/lines"} <= names
    rest = node_pose(page)

    # invalid input is refused, visibly
    text_input(page, "seed").fill("abc")
    page.get_by_role("button", name="Run trial").click()
    page.get_by_text("seed must be a whole number; got 'abc'").first.wait_for()

    text_input(page, "seed").fill("1")
    choose(page, "condition", "benchmark")
    # this trial ends in its stabilize phase (1.88 s simulated): at 0.5x the pause below lands while it plays, also
    # on software WebGL, where drawing the hand's meshes delays the page (at 2x the trial had ended before)
    choose(page, "speed", "0.5x")
    page.evaluate(PROBE_JS, PROBE_NODE)
    assert page.evaluate(CLICK_JS, "Run trial")
    page.get_by_text("STABILIZE").first.wait_for()  # the phase is shown while it runs

    # pause freezes the scene, resume continues
    page.get_by_role("button", name="Pause").click()
    page.get_by_role("button", name="Resume").wait_for()
    time.sleep(0.5)  # updates already on their way
    frozen = _probe_changes(page)
    time.sleep(1.5)
    assert _probe_changes(page) - frozen <= 1
    page.get_by_role("button", name="Resume").click()
    page.get_by_text("SQUEEZE").first.wait_for()
    page.screenshot(path=str(tmp_path / "mid_trial.png"))
    result = page.get_by_text(re.compile(RESULT.format(seed=1))).first
    result.wait_for()

    # the scene followed the simulation: the fingertip moved many times and the object was placed
    assert _probe_changes(page) >= 5
    assert node_pose(page) != rest
    assert "/object/mesh" in _scene_names(page)
    obj = page.evaluate("() => window.__viserMutable.nodePoseData['/object']")
    assert obj is not None and any(abs(v) > 1e-3 for v in obj["position"])
    if "completed" in result.inner_text():
        page.get_by_role("tab", name="Features").click()
        page.get_by_text("Θ_wrap (deg)").first.wait_for()
    assert server.log(r"trial #\d+ tennis_ball, benchmark, seed 1 \(tab \d+\)")


def test_two_tabs_share_the_scene_and_queue_their_trials(server, browser):
    a, b = browser.new_page(), browser.new_page()
    for page in (a, b):
        wait_for_scene(page, server.url, timeout_ms=TIMEOUT_MS)
        choose(page, "condition", "benchmark")
    text_input(a, "seed").fill("2")
    # a's trial plays for about 30 s while b's waits: under the full suite's load a tab drew only 2 of a's poses
    # in the 7 s a trial plays at real time
    choose(a, "speed", "0.25x (slow motion)")
    text_input(b, "seed").fill("3")
    choose(b, "speed", "as fast as simulated")
    b.evaluate(PROBE_JS, PROBE_NODE)

    assert a.evaluate(CLICK_JS, "Run trial")
    a.get_by_text("is running").first.wait_for()
    assert b.evaluate(CLICK_JS, "Run trial")
    # b is told that its request waits, and meanwhile sees a's trial in its own scene
    b.get_by_text(re.compile(r"Your trial #\d+ tennis_ball, benchmark, seed 3 waits")).first.wait_for()
    # b's status says its trial waits (or that it watches a's) until b's own trial starts: pose changes counted
    # before a check that still finds that status were a's trial moving in b's scene
    waiting = re.compile(r"Watching trial #\d+ tennis_ball, benchmark, seed 2|seed 3 waits")
    seen, deadline = 0, time.monotonic() + 120
    while seen < 3 and time.monotonic() < deadline:
        changes = _probe_changes(b)
        if b.get_by_text(waiting).count() == 0:
            break  # b's own trial has begun
        seen = changes
        time.sleep(0.2)
    assert seen >= 3, f"b's scene moved {seen} times while its trial waited"

    a.get_by_text(re.compile(RESULT.format(seed=2))).first.wait_for()
    b.get_by_text(re.compile(RESULT.format(seed=3))).first.wait_for()
    ended = server.log(r"workbench serve: trial #\d+ tennis_ball, benchmark, seed [23] ")
    order = [int(re.search(r"seed (\d)", line).group(1)) for line in ended]
    assert order == [2, 3]  # one after the other, in the order asked
    for page in (a, b):
        page.close()


def test_failed_trials_are_shown_and_the_server_stays_up(browser):
    """A trial that ends early and one whose worker process dies: both show their status; the next trial runs.
    The server runs `test_web_logic.scripted_trial` (seed 0: a real trial whose approach times out; seed 1:
    the worker process exits)."""
    tests = str(Path(__file__).resolve().parent)
    path = os.pathsep.join(p for p in (tests, os.environ.get("PYTHONPATH", "")) if p)
    with ServerProcess(args=["--trial-fn", "test_web_logic:scripted_trial"], env={"PYTHONPATH": path}) as srv:
        page = browser.new_page()
        wait_for_scene(page, srv.url, timeout_ms=TIMEOUT_MS)
        choose(page, "condition", "benchmark")
        choose(page, "speed", "as fast as simulated")
        for number, (seed, shown) in enumerate((("0", r"failed \(no_contact\): .*found no contact"),
                                                ("1", r"failed \(error\): the simulation worker stopped "
                                                      "unexpectedly"),
                                                ("0", r"failed \(no_contact\)")), start=1):
            text_input(page, "seed").fill(seed)
            page.get_by_role("button", name="Run trial").click()
            page.get_by_text(re.compile(rf"Trial #{number} tennis_ball, benchmark, seed {seed} {shown}")).first \
                .wait_for()
        assert len(srv.log(r"workbench serve: trial #\d+ ")) == 3
        page.close()
        assert srv.stop() == 0


def test_a_tab_without_the_token_gets_a_prompt_and_no_controls(browser, tmp_path):
    """`--token`: a tab opened without it sees the prompt only (no controls, no hand in its scene), a wrong
    token is refused, the right one unlocks; the printed address carries the token, which the page then
    keeps out of its address bar. A path outside the data directories is refused by its rule."""
    token = "sharedLabToken_0123456789"
    with ServerProcess(args=["--token", token, "--data-dir", str(tmp_path), "--max-queued-per-tab", "1"]) as srv:
        assert srv.url.endswith(f"/?token={token}")
        deadline = time.monotonic() + 30
        while not srv.log(r"workbench serve: limits of this server") and time.monotonic() < deadline:
            time.sleep(0.1)  # the lines after "open ..." follow it
        assert srv.log(r"reachable by programs on this machine only")
        base = srv.url.split("/?")[0]
        locked = browser.new_page()
        locked.goto(base)
        locked.get_by_role("button", name="Unlock").wait_for(timeout=TIMEOUT_MS)
        locked.get_by_text("this server asks for its access token").first.wait_for()
        text_input(locked, "access token").fill("not-the-token-at-all")
        locked.get_by_role("button", name="Unlock").click()
        locked.get_by_text("that is not this server's access token").first.wait_for()
        time.sleep(1.0)  # whatever else the server would send has arrived by now
        assert locked.get_by_role("button", name="Run trial").count() == 0
        assert locked.get_by_role("tab", name="Batch").count() == 0
        assert not any(name.startswith("/hand") for name in _scene_names(locked))
        assert srv.log(r"tab \d+ typed a wrong access token \(attempt 1\)")

        text_input(locked, "access token").fill(token)
        locked.get_by_role("button", name="Unlock").click()
        locked.get_by_role("button", name="Run trial").wait_for(timeout=TIMEOUT_MS)
        assert locked.get_by_role("button", name="Unlock").count() == 0

        page = browser.new_page()
        wait_for_scene(page, srv.url, timeout_ms=TIMEOUT_MS)  # the printed address opens the workbench
        assert "token" not in page.url
        # the limits are stated, and a trial over them is refused by name (a trial at real time lasts seconds)
        page.get_by_text("Limits of this server: up to 1 trial waiting or running per tab").first.wait_for()
        choose(page, "condition", "benchmark")
        choose(page, "speed", "0.25x (slow motion)")  # the first trial then plays for about 30 s
        settle(page)
        assert page.evaluate(CLICK_JS, "Run trial")
        # once it runs, the status line changes only when it ends: a refusal shown there stays to be read
        page.get_by_text(re.compile(r"Your trial #\d+ tennis_ball, benchmark, seed \d+ is running")).first.wait_for()
        settle(page)
        assert page.evaluate(CLICK_JS, "Run trial")
        refusal = (r"Refused: this tab already has 1 trial waiting or running, the most one tab may have on this "
                   r"server \(--max-queued-per-tab 1\)")
        deadline = time.monotonic() + TIMEOUT_MS / 1000
        while not srv.log(r"workbench serve: tab \d+ refused: this tab already has 1 trial waiting or running") \
                and time.monotonic() < deadline:
            time.sleep(0.1)
        assert srv.log(r"workbench serve: tab \d+ refused: this tab already has 1 trial waiting or running")
        assert not srv.log(r"workbench serve: trial #"), "the first trial ended before the second click"
        # the visible status says it; a hidden copy of the text (`.first` alone may pick it) is not it
        page.get_by_text(re.compile(refusal)).filter(visible=True).first.wait_for()
        page.get_by_role("tab", name="Results").click()
        text_input(page, "dataset").fill("/etc/passwd")
        page.get_by_role("button", name="Evaluate").click()
        page.get_by_text(re.compile(r"Refused: '/etc/passwd' is outside the server's data directories")).first \
            .wait_for()
        for p in (locked, page):
            p.close()


def test_ctrl_c_stops_the_server_and_its_worker(server):
    worker = server.worker_pid
    assert _alive(worker)
    assert server.stop() == 0
    assert server.log(r"workbench serve: stopped")
    deadline = time.monotonic() + 10
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(worker)
