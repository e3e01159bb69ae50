"""End to end in a real headless Chromium: `workbench serve` in a subprocess on a free 127.0.0.1 port, driven
by Playwright through Debian's /usr/bin/chromium (no browser download).

The page's scene tree is read from what viser exposes to the page (`window.__viserSceneTree`,
`window.__viserMutable.nodePoseData`). Every check waits for a state that stays until it is read, never for a
moment: a page text that nothing replaces meanwhile, or a line of the server's log. The servers run the real
trial as `conftest.held_trial`, which a test can hold at a phase: what the page shows then stays, however slow
the machine, until the test lets the trial go on. Timeouts are only a safety net. Each GUI input is followed by
`settle` (viser's page keeps only the latest of the inputs waiting for its 50 ms throttle).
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

from conftest import HOLD_DIR_ENV, wait_for_log

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"{CHROMIUM} is missing (apt-get install chromium)"),
]

#: A safety net only: every wait is for a state that stays once it has come (a page text, the server's log).
TIMEOUT_MS = 300_000
RESULT = r"Trial #(\d+) tennis_ball, benchmark, seed {seed} (completed|failed \(\w+\))"
TESTS = Path(__file__).resolve().parent


def _alive(pid: int | None) -> bool:
    if pid is None:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _held_env(holds: Path) -> dict[str, str]:
    """The environment of a server whose trials are `conftest.held_trial` with hold files in `holds`."""
    path = os.pathsep.join(p for p in (str(TESTS), os.environ.get("PYTHONPATH", "")) if p)
    return {"PYTHONPATH": path, HOLD_DIR_ENV: str(holds)}


@pytest.fixture(scope="module")
def holds(tmp_path_factory):
    return tmp_path_factory.mktemp("holds")


@pytest.fixture(scope="module")
def server(tmp_path_factory, holds):
    """The real trial (`conftest.held_trial` is `run_trial` until a test arms a hold)."""
    runs = tmp_path_factory.mktemp("runs")
    srv = ServerProcess(args=["--runs-dir", str(runs), "--trial-fn", "conftest:held_trial"],
                        env=_held_env(holds)).start()
    yield srv
    srv.stop()


@pytest.fixture(autouse=True)
def _release_holds(holds):
    """A test that failed while its trial was held must not hold the next test's trial."""
    yield
    for file in holds.glob("hold-*"):
        file.unlink()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw, launch_chromium(pw) as context:
        context.set_default_timeout(TIMEOUT_MS)
        yield context


def _fill(page, label: str, text: str) -> None:
    """Type into a text field, then let the page send it before the next input (`settle`: viser's page keeps
    only the latest of the GUI messages that wait for its 50 ms throttle)."""
    text_input(page, label).fill(text)
    settle(page)


def _choose(page, label: str, option: str) -> None:
    choose(page, label, option)
    settle(page)


def _probe_changes(page) -> int:
    return page.evaluate("() => window.__wbProbe.changes.length")


def _scene_names(page) -> set[str]:
    return set(page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"))


def _scene_pose(page) -> list:
    """The thumb's fingertip and the object as the page's scene has them."""
    return page.evaluate("(n) => { const d = window.__viserMutable.nodePoseData; "
                         "return [n, '/object'].map(k => d[k] ? [d[k].position, d[k].wxyz] : null); }", PROBE_NODE)


def _same_scene(a, b, *, unlike: list, timeout_s: float = TIMEOUT_MS / 1000) -> list:
    """Wait until two tabs' scenes show the same pose, one unlike each of `unlike`; return it.

    The stage is held (`conftest.held_trial`) or idle when this is called, so both scenes come to rest at the
    stage's last frame and stay there.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        pa, pb = _scene_pose(a), _scene_pose(b)
        if pa == pb and all(pa != other for other in unlike):
            return pa
        assert time.monotonic() < deadline, f"the tabs' scenes differ: {pa} and {pb} (unlike {unlike})"
        time.sleep(0.1)


def test_run_trial_from_the_browser(server, holds, browser, tmp_path):
    page = browser.new_page()
    wait_for_scene(page, server.url, timeout_ms=TIMEOUT_MS)
    names = _scene_names(page)
    assert {"/hand/r_hand", "/hand/r_hand_middle_3/taxels", "/object", "/overlay/lines"} <= names
    rest = node_pose(page)

    # invalid input is refused, visibly
    _fill(page, "seed", "abc")
    page.get_by_role("button", name="Run trial").click()
    page.get_by_text("seed must be a whole number; got 'abc'").first.wait_for()

    _fill(page, "seed", "1")
    _choose(page, "condition", "benchmark")  # seed 1 ends in its stabilize phase (1.88 s simulated), unstable
    page.evaluate(PROBE_JS, PROBE_NODE)
    (holds / "hold-1-stabilize").touch()  # the trial stops at stabilize's first tick until this file goes
    assert page.evaluate(CLICK_JS, "Run trial")
    wait_for_log(server, r"held_trial: seed 1 held at stabilize")
    page.get_by_text("▶ STABILIZE").first.wait_for()  # the phase is shown while it runs
    page.screenshot(path=str(tmp_path / "mid_trial.png"))
    held = node_pose(page)
    assert held != rest

    # pause freezes the scene: the rest of the trial is simulated meanwhile and none of it is shown
    page.get_by_role("button", name="Pause").click()
    page.get_by_role("button", name="Resume").wait_for()
    frozen = _probe_changes(page)  # the stage had shown its last frame before the page said STABILIZE
    (holds / "hold-1-stabilize").unlink()
    wait_for_log(server, r"held_trial: seed 1 simulated to its end")
    page.wait_for_timeout(1500)  # a window to catch a frame the paused stage should not send (a pass never waits on it)
    assert _probe_changes(page) == frozen and node_pose(page) == held
    assert not server.log(r"workbench serve: trial #\d+ tennis_ball, benchmark, seed 1 "), "it ended while paused"
    # resume continues
    page.get_by_role("button", name="Resume").click()
    result = page.get_by_text(re.compile(RESULT.format(seed=1))).first
    result.wait_for()

    # the scene followed the simulation: the fingertip moved on from where it was held, the object was placed
    assert _probe_changes(page) > frozen
    assert node_pose(page) not in (rest, held)
    assert "/object/mesh" in _scene_names(page)
    obj = page.evaluate("() => window.__viserMutable.nodePoseData['/object']")
    assert obj is not None and any(abs(v) > 1e-3 for v in obj["position"])
    if "completed" in result.inner_text():
        page.get_by_role("tab", name="Features").click()
        page.get_by_text("Θ_wrap (deg)").first.wait_for()
    assert server.log(r"trial #\d+ tennis_ball, benchmark, seed 1 \(tab \d+\)")
    page.close()


def test_two_tabs_share_the_scene_and_queue_their_trials(server, holds, browser):
    """a's trial is held at two points (`conftest.held_trial`): at each, b's scene shows what a's shows; b's
    trial, asked meanwhile, waits; it runs once a's has ended, and a's scene then shows b's trial."""
    a, b = browser.new_page(), browser.new_page()
    for page in (a, b):
        wait_for_scene(page, server.url, timeout_ms=TIMEOUT_MS)
        _choose(page, "condition", "benchmark")
        _choose(page, "speed", "as fast as simulated")
    _fill(a, "seed", "2")
    _fill(b, "seed", "3")
    rest = _scene_pose(b)
    for phase in ("stabilize", "squeeze"):
        (holds / f"hold-2-{phase}").touch()

    assert a.evaluate(CLICK_JS, "Run trial")
    wait_for_log(server, r"held_trial: seed 2 held at stabilize")
    a.get_by_text(re.compile(r"Your trial #\d+ tennis_ball, benchmark, seed 2 is running")).first.wait_for()
    b.get_by_text(re.compile(r"Watching trial #\d+ tennis_ball, benchmark, seed 2 from tab \d+")).first.wait_for()
    first = _same_scene(a, b, unlike=[rest])

    # b asks while a's trial runs: its trial waits, and b's scene goes on showing a's
    assert b.evaluate(CLICK_JS, "Run trial")
    waits = re.compile(r"Your trial #\d+ tennis_ball, benchmark, seed 3 waits: 1 (trial )?ahead of it")
    b.get_by_text(waits).first.wait_for()
    (holds / "hold-2-stabilize").unlink()
    wait_for_log(server, r"held_trial: seed 2 held at squeeze")
    _same_scene(a, b, unlike=[rest, first])  # b's scene moved with a's trial
    assert b.get_by_text(waits).count() >= 1  # still waiting: a's trial is held
    (holds / "hold-2-squeeze").unlink()

    # a's own result is on its page only until b's trial starts: the server's log keeps it
    ended = wait_for_log(server, r"workbench serve: trial #\d+ tennis_ball, benchmark, seed [23] ", count=2)
    b.get_by_text(re.compile(RESULT.format(seed=3))).first.wait_for()
    a.get_by_text(re.compile(RESULT.format(seed=3) + r".* \(tab \d+\)")).first.wait_for()  # a watched b's trial
    order = [int(re.search(r"seed (\d)", line).group(1)) for line in ended]
    assert order == [2, 3]  # one after the other, in the order asked
    _same_scene(a, b, unlike=[rest, first])  # both rest at b's last frame: the stage is idle
    for page in (a, b):
        page.close()


def test_failed_trials_are_shown_and_the_server_stays_up(browser):
    """A trial that ends early and one whose worker process dies: both show their status; the next trial runs.
    The server runs `test_web_logic.scripted_trial` (seed 0: a real trial whose approach times out; seed 1:
    the worker process exits)."""
    path = os.pathsep.join(p for p in (str(TESTS), os.environ.get("PYTHONPATH", "")) if p)
    with ServerProcess(args=["--trial-fn", "test_web_logic:scripted_trial"], env={"PYTHONPATH": path}) as srv:
        page = browser.new_page()
        wait_for_scene(page, srv.url, timeout_ms=TIMEOUT_MS)
        _choose(page, "condition", "benchmark")
        _choose(page, "speed", "as fast as simulated")
        for number, (seed, shown) in enumerate((("0", r"failed \(no_contact\): .*found no contact"),
                                                ("1", r"failed \(error\): the simulation worker stopped "
                                                      "unexpectedly"),
                                                ("0", r"failed \(no_contact\)")), start=1):
            _fill(page, "seed", seed)
            page.get_by_role("button", name="Run trial").click()
            page.get_by_text(re.compile(rf"Trial #{number} tennis_ball, benchmark, seed {seed} {shown}")).first \
                .wait_for()
        assert len(srv.log(r"workbench serve: trial #\d+ ")) == 3
        page.close()
        assert srv.stop() == 0


def test_a_tab_without_the_token_gets_a_prompt_and_no_controls(browser, tmp_path):
    """`--token`: a tab opened without it sees the prompt only (no controls, no hand in its scene), a wrong
    token is refused, the right one unlocks; the printed address carries the token, which the page then
    keeps out of its address bar. A trial over the tab's limit is refused by name while the first one is held
    running (`conftest.held_trial`). A path outside the data directories is refused by its rule."""
    token = "sharedLabToken_0123456789"
    holds = tmp_path / "holds"
    holds.mkdir()
    args = ["--token", token, "--data-dir", str(tmp_path), "--max-queued-per-tab", "1",
            "--trial-fn", "conftest:held_trial"]
    with ServerProcess(args=args, env=_held_env(holds)) as srv:
        assert srv.url.endswith(f"/?token={token}")
        wait_for_log(srv, r"workbench serve: limits of this server")  # the lines after "open ..." follow it
        assert srv.log(r"reachable by programs on this machine only")
        base = srv.url.split("/?")[0]
        locked = browser.new_page()
        locked.goto(base)
        locked.get_by_role("button", name="Unlock").wait_for(timeout=TIMEOUT_MS)
        locked.get_by_text("this server asks for its access token").first.wait_for()
        _fill(locked, "access token", "not-the-token-at-all")
        locked.get_by_role("button", name="Unlock").click()
        locked.get_by_text("that is not this server's access token").first.wait_for()
        tab = re.search(r"tab (\d+) typed a wrong access token \(attempt 1\)",
                        wait_for_log(srv, r"tab \d+ typed a wrong access token \(attempt 1\)")[0]).group(1)
        # the server builds a tab's controls only once it has the token, and logs each tab it built: none for
        # this one, so nothing it could still send would show them
        assert not srv.log(rf"workbench serve: tab {tab} opened the workbench")
        assert locked.get_by_role("button", name="Run trial").count() == 0
        assert locked.get_by_role("tab", name="Batch").count() == 0
        assert not any(name.startswith("/hand") for name in _scene_names(locked))

        _fill(locked, "access token", token)
        locked.get_by_role("button", name="Unlock").click()
        locked.get_by_role("button", name="Run trial").wait_for(timeout=TIMEOUT_MS)
        assert locked.get_by_role("button", name="Unlock").count() == 0
        wait_for_log(srv, rf"workbench serve: tab {tab} opened the workbench")

        page = browser.new_page()
        wait_for_scene(page, srv.url, timeout_ms=TIMEOUT_MS)  # the printed address opens the workbench
        assert "token" not in page.url
        # the limits are stated, and a trial over them is refused by name
        page.get_by_text("Limits of this server: up to 1 trial waiting or running per tab").first.wait_for()
        _choose(page, "condition", "benchmark")
        _choose(page, "speed", "as fast as simulated")
        (holds / "hold-0-approach").touch()  # the first trial runs until this file goes
        assert page.evaluate(CLICK_JS, "Run trial")
        wait_for_log(srv, r"held_trial: seed 0 held at approach")
        # while it is held its status line says it runs, and a refusal shown there stays to be read
        page.get_by_text(re.compile(r"Your trial #\d+ tennis_ball, benchmark, seed 0 is running")).first.wait_for()
        settle(page)
        assert page.evaluate(CLICK_JS, "Run trial")
        wait_for_log(srv, r"workbench serve: tab \d+ refused: this tab already has 1 trial waiting or running")
        refusal = (r"Refused: this tab already has 1 trial waiting or running, the most one tab may have on this "
                   r"server \(--max-queued-per-tab 1\)")
        # the visible status says it; a hidden copy of the text (`.first` alone may pick it) is not it
        page.get_by_text(re.compile(refusal)).filter(visible=True).first.wait_for()
        assert not srv.log(r"workbench serve: trial #"), "the first trial ended while it was held"
        (holds / "hold-0-approach").unlink()
        page.get_by_text(re.compile(RESULT.format(seed=0))).first.wait_for()  # released, it ends as any trial
        page.get_by_role("tab", name="Results").click()
        _fill(page, "dataset", "/etc/passwd")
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
    deadline = time.monotonic() + TIMEOUT_MS / 1000  # a safety net: the server stops its worker before it exits
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(worker)
