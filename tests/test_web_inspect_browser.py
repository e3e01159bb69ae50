"""The wide view in a real headless Chromium (issue 29): from a confusion cell to its trial, reopened and equal to
its dataset row; two trials compared; the feature space; trial ids the page refuses.

A tiny dataset is collected once (2 objects x 4 stabilized trials, 1 worker: about a minute and a half) and
evaluated from the page; `workbench serve` runs in a subprocess (`workbench.web.measure.ServerProcess`). Every wait
is for a state that stays: a line of the page that only the next action replaces, or the server's log.

`WORKBENCH_SCREENSHOTS=docs python -m pytest -m browser tests/test_web_inspect_browser.py` also writes the guide's
screenshots (docs/web_wide_results.png, docs/web_confusion_cell.png) at 1280 x 800.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from workbench.web.measure import CHROMIUM, ServerProcess, launch_chromium, text_input, wait_for_scene
from workbench.web.soak import settle

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"{CHROMIUM} is missing (apt-get install chromium)"),
]

TIMEOUT_MS = 180_000
OBJECTS = ("apple", "baseball")
SHOTS = os.environ.get("WORKBENCH_SCREENSHOTS")


def _close_notifications(page) -> None:
    """Close the page's notifications: viser's "Software WebGL rendering detected" notice, shown from the page's
    start on a machine without a GPU, sits over the wide view's tab bar until it is closed."""
    for close in page.locator("button.mantine-Notification-closeButton").all():
        try:
            close.click(timeout=2_000)
        except Exception:  # noqa: BLE001 - one that closed by itself meanwhile
            pass


def _shot(page, name: str) -> None:
    if SHOTS:
        _close_notifications(page)  # the notifications would cover the view
        page.screenshot(path=str(Path(SHOTS) / name))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    runs = tmp_path_factory.mktemp("inspect-runs")
    out = runs / "tiny.parquet"
    subprocess.run([sys.executable, "-m", "workbench.commands.cli", "collect", "--objects", ",".join(OBJECTS), "--trials", "4",
                    "--conditions", "stabilized", "--workers", "1", "--no-progress", "--out", str(out)],
                   check=True, timeout=900)
    from workbench.data.schema import read_dataset

    return out, read_dataset(out)


@pytest.fixture(scope="module")
def server(dataset):
    path, _ = dataset
    srv = ServerProcess(args=["--runs-dir", str(path.parent), "--dataset", str(path)]).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def page(server, dataset):
    """One tab that has evaluated the dataset; the tests use its wide view in turn."""
    from playwright.sync_api import sync_playwright

    path, _ = dataset
    with sync_playwright() as pw, launch_chromium(pw, viewport=(1280, 800)) as context:
        context.set_default_timeout(TIMEOUT_MS)
        tab = context.new_page()
        wait_for_scene(tab, server.url, timeout_ms=TIMEOUT_MS)
        tab.get_by_label("speed", exact=True).click()
        tab.get_by_role("option", name="as fast as simulated", exact=True).click()
        tab.get_by_role("tab", name="Results", exact=True).click()
        text_input(tab, "dataset").fill(str(path))
        text_input(tab, "curve repeats").fill("0")
        settle(tab)
        tab.get_by_role("button", name="Evaluate").click()
        tab.get_by_text(re.compile(r"stabilized, all: 8 trials, \d+ misrecognized")).first.wait_for(
            timeout=TIMEOUT_MS)
        yield tab


def _wait_log(server, pattern: str, timeout_s: float = TIMEOUT_MS / 1000) -> list[str]:
    deadline = time.monotonic() + timeout_s
    while not server.log(pattern) and time.monotonic() < deadline:
        time.sleep(0.2)
    return server.log(pattern)


def test_the_wide_view_shows_the_tables_and_a_cell_opens_a_trial_equal_to_its_row(page, server, dataset):
    _, frame = dataset
    # Tables I and II with the paper's column, uncut in the wide panel
    for text in ("Table I: all objects", "Table II: YCB objects only", "stabilized (paper)"):
        assert page.get_by_text(text).filter(visible=True).count() >= 1
    _shot(page, "web_wide_results.png")
    rows = page.get_by_text(re.compile(r"^(apple|baseball) →$")).filter(visible=True)
    assert rows.count() == len(OBJECTS)  # one row of cells per true object
    cell = page.get_by_role("button", name=re.compile(r"^(apple|baseball) ×\d+$")).filter(visible=True).first
    label = cell.inner_text().strip()
    cell.click()
    listed = page.get_by_text(re.compile(r"(recognized|taken for)\s+\w+: \d+ trials?")).filter(visible=True).first
    listed.wait_for()
    assert _wait_log(server, rf"lists cell \w+ -> {label.split(' ×')[0]}: {label.split('×')[1]} trials")
    first = page.get_by_role("button", name=re.compile(r"^(apple|baseball)\/stabilized\/\d+$")).filter(
        visible=True).first
    key = first.inner_text().strip()
    _shot(page, "web_confusion_cell.png")
    first.click()
    # the trial is simulated again by the trial worker; its 45 features equal the dataset's row
    verdict = page.get_by_text(re.compile(rf"Trial {re.escape(key)} of tiny.parquet \(ok\): matches the dataset's "
                                          r"row: status ok and all 45 features equal")).filter(visible=True).first
    verdict.wait_for(timeout=TIMEOUT_MS)
    assert _wait_log(server, rf"reopened {re.escape(key)} of .*tiny.parquet: matches_dataset=True")
    obj, _, trial = key.split("/")
    assert frame[(frame["object"] == obj) & (frame["trial"] == int(trial))]["status"].item() == "ok"


def test_the_page_address_opens_a_trial(server, page, dataset):
    """`/?trial=<dataset>:<object>/<condition>/<trial>` opens that trial in a new tab, which says how it went."""
    path, _ = dataset
    tab = page.context.new_page()
    wait_for_scene(tab, f"{server.url}/?trial={path}:baseball/stabilized/3", timeout_ms=TIMEOUT_MS)
    tab.get_by_text(re.compile(r"Trial baseball/stabilized/3 of tiny.parquet \(\w+\): (matches|differs from) the "
                               r"dataset's row")).filter(visible=True).first.wait_for(timeout=TIMEOUT_MS)
    assert "trial=" not in tab.url  # the page took the parameter out of its address bar
    assert _wait_log(server, r"reopened baseball/stabilized/3 of .*tiny.parquet: matches_dataset=True")
    tab.close()


def test_the_compare_view_shows_two_trials(page, server):
    _close_notifications(page)
    page.get_by_role("tab", name="Compare").click()
    text_input(page, "trial A").fill("apple/stabilized/1")
    text_input(page, "trial B").fill("baseball/stabilized/2")
    settle(page)
    page.get_by_role("button", name="Compare", exact=True).click()
    page.get_by_text(re.compile(r"A\W+= apple/stabilized/1 \(\w+, [\d.]+ s\) in front, B\W+= baseball/stabilized/2")) \
        .filter(visible=True).first.wait_for(timeout=TIMEOUT_MS)
    assert _wait_log(server, r"compares apple/stabilized/1 with baseball/stabilized/2")
    # both hands are in the scene, B's beside A's, and the features' differences are listed
    names = set(page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"))
    assert {"/hand/r_hand_thumb_3", "/compare/hand/r_hand_thumb_3", "/compare/object/mesh"} <= names
    page.get_by_text("B baseball/stabilized/2 − A apple/stabilized/1").filter(visible=True).first.wait_for()
    _shot(page, "web_compare.png")


def test_the_feature_space_draws_every_ok_trial(page, server, dataset):
    _close_notifications(page)
    _, frame = dataset
    ok = frame[frame["status"] == "ok"]
    page.get_by_role("tab", name="Feature space").click()
    page.get_by_role("button", name="Draw the feature space").click()
    page.get_by_text(f"{len(ok)} ok trials drawn").filter(visible=True).first.wait_for()
    assert _wait_log(server, rf"drew the feature space: {len(ok)} points, {ok['object'].nunique()} objects")
    # one point cloud per object, holding that object's ok trials
    counts = page.evaluate("""(objects) => Object.fromEntries(objects.map(o => {
        const node = window.__viserSceneTree.getState()['/feature_space/' + o];
        const props = node && node.message ? (node.message.props || node.message) : null;
        return [o, props && props.points ? props.points.byteLength / 12 : -1]; }))""",
                           list(ok["object"].unique()))
    assert counts == {o: int((ok["object"] == o).sum()) for o in ok["object"].unique()}
    _shot(page, "web_feature_space.png")


def test_trial_ids_the_page_cannot_open_are_refused_by_name(page, dataset):
    _close_notifications(page)
    path, _ = dataset
    page.get_by_role("tab", name="Reopen").click()
    for typed, message in ((f"{path}:apple/stabilized/9", r"trial 9 of 'apple' \(stabilized\) is not in dataset "
                                                          r".*its trials are 0-3"),
                           ("/etc/passwd:apple/stabilized/0", r"'/etc/passwd' is outside the server's data "
                                                              "directories"),
                           ("apple/3", r"trial id 'apple/3': expected '<dataset>:<object>/<condition>/<trial>'")):
        text_input(page, "trial id").fill(typed)
        settle(page)
        page.get_by_role("button", name="Open trial").click()
        page.get_by_text(re.compile("Refused: " + message)).filter(visible=True).first.wait_for()
