"""The wide view in a real headless Chromium (issue 29), the issue's whole chain driven by clicks: evaluate a
dataset, click a confusion cell (a misrecognized one if there is one), open one of its trials (reopened and equal to
its dataset row), compare it with a trial of the object it was taken for, see both ringed in the feature space,
and click a point there to open that point's trial; plus the page's address and the trial ids the page refuses.

A tiny dataset is collected once (2 objects x 4 stabilized trials, 1 worker) and evaluated from the page;
`workbench serve` runs in a subprocess (`workbench.web.measure.ServerProcess`). Every wait is for a state that
stays: a line of the page that only the next action replaces, the page's scene tree, or the server's log.

`WORKBENCH_SCREENSHOTS=docs python -m pytest -m browser tests/test_web_inspect_browser.py` also writes the guide's
screenshots (docs/web_wide_results.png, web_confusion_cell.png, web_compare.png, web_feature_space.png) at
1280 x 800.
"""

from __future__ import annotations

import math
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


#: Where a scene point of a node's point cloud is drawn on the page: [x, y, is the canvas the element there] per
#: point, in CSS pixels, projected with the page's own three.js camera (the node's world matrix holds viser's
#: z-up root rotation).
PROJECT_POINTS_JS = """(name) => {
  const m = window.__viserMutable;
  const obj = m.nodeRefFromName[name];
  const props = window.__viserSceneTree.getState()[name].message.props;
  const bytes = props.points.slice();  // a copy: its offset is then 0, as Float32Array needs
  const pts = new Float32Array(bytes.buffer, 0, bytes.byteLength / 4);
  obj.updateWorldMatrix(true, false);
  const Vector3 = obj.position.constructor;
  const rect = m.canvas.getBoundingClientRect();
  const out = [];
  for (let i = 0; i < pts.length; i += 3) {
    const v = new Vector3(pts[i], pts[i + 1], pts[i + 2]).applyMatrix4(obj.matrixWorld).project(m.camera);
    const x = rect.left + (v.x + 1) / 2 * rect.width, y = rect.top + (1 - v.y) / 2 * rect.height;
    out.push({x, y, canvas: document.elementFromPoint(x, y) === m.canvas,
              at: [pts[i], pts[i + 1], pts[i + 2]]});
  }
  return out;
}"""
#: Has the page's camera arrived where the server put it to look at the feature space? Its position in the pad's
#: frame (the pad stands 1 mm under the plot's centre) against the expected one, within 1 mm: camera-controls glides
#: to a pose it is given, so the points are projected once it is there.
CAMERA_AT_JS = """(expected) => {
  const m = window.__viserMutable;
  const pad = m.nodeRefFromName["/feature_space/pad"];
  if (!pad || !m.camera) return false;
  pad.updateWorldMatrix(true, false);
  const p = pad.worldToLocal(m.camera.position.clone());
  return Math.abs(p.x - expected[0]) < 1e-3 && Math.abs(p.y - expected[1]) < 1e-3 && Math.abs(p.z - expected[2]) < 1e-3;
}"""
#: The page's WebGL renderer, as viser's BrowserWarning reads it (its notice names a software renderer).
RENDERER_JS = """() => { const gl = document.createElement("canvas").getContext("webgl2");
  const info = gl && gl.getExtension("WEBGL_debug_renderer_info");
  return info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : ""; }"""


#: The guide's screenshots leave the notifications out (they sit at the page's bottom right, clear of the wide
#: view's tabs, but would cover the scene in the picture); they stay on the page.
NO_NOTICES_CSS = ".mantine-Notifications-root { display: none !important; }"


def _shot(page, name: str) -> None:
    if SHOTS:
        page.screenshot(path=str(Path(SHOTS) / name), style=NO_NOTICES_CSS)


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


@pytest.fixture(scope="module")
def from_cell(page, server):
    """The chain's first clicks: a confusion cell (a misrecognized one if the evaluation has one), then its first
    trial, reopened. Returns {"key", "true", "predicted"} once the page says the rerun matches its row."""
    cells = page.get_by_role("button", name=re.compile(r"^(apple|baseball) ×\d+$")).filter(visible=True)
    cells.first.wait_for()
    _shot(page, "web_wide_results.png")
    chosen = None
    for row in page.get_by_text(re.compile(r"^(apple|baseball) →$")).filter(visible=True).all():
        true = row.inner_text().strip().split(" ")[0]
        group = row.locator("xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]")
        for cell in group.get_by_role("button", name=re.compile(r"^(apple|baseball) ×\d+$")).all():
            predicted, count = cell.inner_text().strip().split(" ×")
            if chosen is None or (chosen[0] == chosen[1] and true != predicted):
                chosen = (true, predicted, count, cell)
    assert chosen is not None, "the confusion grid has no cell"
    true, predicted, count, cell = chosen
    cell.click()
    page.get_by_text(re.compile(rf"{true}\s+(recognized|taken for)\s+{predicted}: {count} trials?")).filter(
        visible=True).first.wait_for()
    assert _wait_log(server, rf"lists cell {true} -> {predicted}: {count} trials")
    # "/" escaped: playwright's role selector takes the pattern between slashes
    first = page.get_by_role("button", name=re.compile(rf"^{true}\/stabilized\/\d+$")).filter(visible=True).first
    key = first.inner_text().strip()
    _shot(page, "web_confusion_cell.png")
    first.click()
    # the trial is simulated again by the trial worker; its 45 features equal the dataset's row
    page.get_by_text(re.compile(rf"Trial {re.escape(key)} of tiny.parquet \(ok\): matches the dataset's row: "
                                r"status ok and all 45 features equal")).filter(visible=True).first.wait_for(
        timeout=TIMEOUT_MS)
    return {"key": key, "true": true, "predicted": predicted}


def test_the_wide_view_shows_the_tables_and_a_cell_opens_a_trial_equal_to_its_row(page, server, dataset, from_cell):
    _, frame = dataset
    # Tables I and II with the paper's column, uncut in the wide panel
    for text in ("Table I: all objects", "Table II: YCB objects only", "stabilized (paper)"):
        assert page.get_by_text(text).filter(visible=True).count() >= 1
    rows = page.get_by_text(re.compile(r"^(apple|baseball) →$")).filter(visible=True)
    assert rows.count() == len(OBJECTS)  # one row of cells per true object
    key = from_cell["key"]
    assert _wait_log(server, rf"reopened {re.escape(key)} of .*tiny.parquet: matches_dataset=True")
    obj, _, trial = key.split("/")
    assert obj == from_cell["true"]
    assert frame[(frame["object"] == obj) & (frame["trial"] == int(trial))]["status"].item() == "ok"


def test_notifications_leave_the_wide_views_tabs_free(page):
    """viser's notifications (its persistent "Software WebGL rendering detected" on a machine without a GPU, as
    this headless Chromium with --disable-gpu is) sit at the page's bottom right, clear of the wide view's tabs."""
    page.get_by_role("tab", name="Confusions").click()
    renderer = page.evaluate(RENDERER_JS).lower()
    software = any(name in renderer for name in ("swiftshader", "llvmpipe", "softpipe", "software"))
    if software:
        page.get_by_text("Software WebGL rendering detected").first.wait_for()  # it stays until closed
    notices = [n.bounding_box() for n in page.locator(".mantine-Notification-root").all()]
    tabs = [page.get_by_role("tab", name=n).bounding_box() for n in ("Confusions", "Reopen", "Compare",
                                                                      "Feature space")]
    assert notices or not software, f"no notification on the software renderer {renderer!r}"
    for notice in notices:
        for tab in tabs:
            apart = (notice["x"] >= tab["x"] + tab["width"] or tab["x"] >= notice["x"] + notice["width"]
                     or notice["y"] >= tab["y"] + tab["height"] or tab["y"] >= notice["y"] + notice["height"])
            assert apart, f"a notification {notice} covers a tab of the wide view {tab}"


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


def _other_trial(frame, from_cell) -> str:
    """B of the comparison: a trial of the object A was taken for (of the other object if A was recognized)."""
    taken_for = from_cell["predicted"]
    if taken_for == from_cell["true"]:
        taken_for = next(o for o in OBJECTS if o != from_cell["true"])
    ok = frame[(frame["object"] == taken_for) & (frame["status"] == "ok")]
    return f"{taken_for}/stabilized/{int(ok['trial'].min())}"


@pytest.fixture(scope="module")
def compared(page, server, dataset, from_cell):
    """A = the trial opened from the cell, B = `_other_trial`, compared in the Compare tab."""
    _, frame = dataset
    a, b = from_cell["key"], _other_trial(frame, from_cell)
    page.get_by_role("tab", name="Compare").click()
    text_input(page, "trial A").fill(a)
    text_input(page, "trial B").fill(b)
    settle(page)
    page.get_by_role("button", name="Compare", exact=True).click()
    page.get_by_text(re.compile(rf"A\W+= {re.escape(a)} \(\w+, [\d.]+ s\) in front, B\W+= {re.escape(b)}")) \
        .filter(visible=True).first.wait_for(timeout=TIMEOUT_MS)
    return a, b


def test_the_compare_view_shows_two_trials(page, server, compared):
    a, b = compared
    assert _wait_log(server, rf"compares {re.escape(a)} with {re.escape(b)}")
    # both hands are in the scene, B's beside A's, and the features' differences are listed
    names = set(page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"))
    assert {"/hand/r_hand_thumb_3", "/compare/hand/r_hand_thumb_3", "/compare/object/mesh"} <= names
    page.get_by_text(f"B {b} − A {a}").filter(visible=True).first.wait_for()
    _shot(page, "web_compare.png")


def _clouds(page, objects) -> dict[str, list[dict]]:
    return {o: page.evaluate(PROJECT_POINTS_JS, f"/feature_space/{o}") for o in objects}


def _ring_positions(page) -> list[list[float]]:
    return page.evaluate("""() => Object.entries(window.__viserMutable.nodePoseData)
        .filter(([n, d]) => /^\\/feature_space\\/marks\\/\\d+\\/ring$/.test(n)).map(([n, d]) => d.position)""")


def _is_at(ring: list[float], point: list[float]) -> bool:
    return max(abs(r - p) for r, p in zip(ring, point)) < 1e-5  # the cloud's float32 against the ring's float64


def test_the_feature_space_rings_the_compared_trials_and_a_click_opens_a_point(page, server, dataset, compared):
    _, frame = dataset
    a, b = compared
    ok = frame[(frame["status"] == "ok") & (frame["condition"] == "stabilized")]
    # the points of one object's cloud are its ok trials in the dataset's row order
    keys = {o: [f"{o}/stabilized/{t}" for t in ok[ok["object"] == o]["trial"]] for o in ok["object"].unique()}
    page.get_by_role("tab", name="Feature space").click()
    page.get_by_role("button", name="Draw the feature space").click()
    assert _wait_log(server, rf"drew the feature space: {len(ok)} points, {ok['object'].nunique()} objects")
    assert _wait_log(server, rf"rings in the feature space: A(, opened)? {re.escape(a)}; B {re.escape(b)}$")
    # the view minimizes itself to show the plot: the page's scene tree holds it
    page.wait_for_function("(n) => Object.keys(window.__viserSceneTree.getState()).includes(n)",
                           arg="/feature_space/pad")
    from workbench.web.panels.inspect_space import SPACE_LOOK_OFFSET_M

    page.wait_for_function(CAMERA_AT_JS, arg=[float(v) for v in SPACE_LOOK_OFFSET_M + [0.0, 0.0, 0.901]])
    page.wait_for_function("() => Object.keys(window.__viserMutable.nodePoseData).filter(n => "
                           "/^\\/feature_space\\/marks\\/\\d+\\/ring$/.test(n)).length === 2")
    clouds = _clouds(page, keys)
    # one point cloud per object, holding that object's ok trials
    assert {o: len(c) for o, c in clouds.items()} == {o: len(k) for o, k in keys.items()}
    where = {k: clouds[o][i] for o in keys for i, k in enumerate(keys[o])}
    rings = _ring_positions(page)
    for key in (a, b):  # A and B are ringed at their points
        assert any(_is_at(r, where[key]["at"]) for r in rings), f"{key} at {where[key]['at']} not in {rings}"
    # a click on another trial's point, the one farthest on the page from every other point, opens it
    others = [k for k in where if k not in (a, b) and where[k]["canvas"]]
    assert others, f"no point of a third trial is on the canvas: {where}"

    def room(k):
        return min(math.dist((where[k]["x"], where[k]["y"]), (p["x"], p["y"])) for j, p in where.items() if j != k)

    target = max(others, key=room)
    page.mouse.click(where[target]["x"], where[target]["y"])
    assert _wait_log(server, rf"clicked the feature space's point of {re.escape(target)}$")
    assert _wait_log(server, rf"opens {re.escape(target)} of .*tiny.parquet \(trial #\d+\)")
    # the page says which trial (the Trial tab's line) and that it matches its row; the server log says it too
    page.get_by_role("tab", name="Trial", exact=True).click()
    page.get_by_text(re.compile(rf"Trial {re.escape(target)} of tiny.parquet \(ok\): matches the dataset's "
                                r"row")).filter(visible=True).first.wait_for(timeout=TIMEOUT_MS)
    assert _wait_log(server, rf"reopened {re.escape(target)} of .*tiny.parquet: matches_dataset=True")
    page.wait_for_function("() => Object.keys(window.__viserMutable.nodePoseData).filter(n => "
                           "/^\\/feature_space\\/marks\\/\\d+\\/ring$/.test(n)).length === 3")
    assert any(_is_at(r, where[target]["at"]) for r in _ring_positions(page))  # the opened trial is ringed
    _shot(page, "web_feature_space.png")


def test_trial_ids_the_page_cannot_open_are_refused_by_name(page, dataset):
    path, _ = dataset
    page.get_by_role("tab", name="Reopen").click()
    text_input(page, "trial id").wait_for()  # a minimized view (after the feature space) opens on its tab
    for typed, message in ((f"{path}:apple/stabilized/9", r"trial 9 of 'apple' \(stabilized\) is not in dataset "
                                                          r".*its trials are 0-3"),
                           ("/etc/passwd:apple/stabilized/0", r"'/etc/passwd' is outside the server's data "
                                                              "directories"),
                           ("apple/3", r"trial id 'apple/3': expected '<dataset>:<object>/<condition>/<trial>'")):
        text_input(page, "trial id").fill(typed)
        settle(page)
        page.get_by_role("button", name="Open trial").click()
        page.get_by_text(re.compile("Refused: " + message)).filter(visible=True).first.wait_for()
