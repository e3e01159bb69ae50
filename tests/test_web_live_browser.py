"""Live recognition and the ablation view in a real headless Chromium (Debian's /usr/bin/chromium, as
tests/test_web_browser.py): `workbench serve --dataset` on a tiny real dataset the test collects (3 objects x 4
benchmark trials), a real trial run from the page, and the top-5 panel checked after stabilize, squeeze and wrap
with the feature set each completes (the trial is held at the start of squeeze and of wrap, `conftest.held_trial`,
so that each table stays to be read). Then an `ablation.json` typed in the Results tab: shown inside the data
directory, refused outside it.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from workbench.web.measure import CHROMIUM, CLICK_JS, ServerProcess, choose, launch_chromium, text_input, wait_for_scene
from workbench.web.soak import settle

from conftest import HOLD_DIR_ENV, wait_for_log

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"{CHROMIUM} is missing (apt-get install chromium)"),
]

#: A safety net only: every wait is for a state that stays once it has come.
TIMEOUT_MS = 300_000
OBJECTS = ("tennis_ball", "apple", "golf_ball")

#: Records, every 50 ms, which "After <phase>" headings the page shows and the phase line's current phase,
#: each time the headings change.
WATCH_JS = """
() => {
  window.__wbLive = [];
  let last = null;
  window.__wbLiveTimer = setInterval(() => {
    const text = document.body.innerText;
    const heads = [...text.matchAll(/After (stabilize|squeeze|wrap): ([^\\n(]+?) \\((\\d+) features\\)/g)]
      .map(m => m[1] + '=' + m[2].trim() + '/' + m[3]);
    const phase = (text.match(/▶ (OPEN|PLACE|APPROACH|STABILIZE|SQUEEZE|WRAP)\\b/) || [null, ''])[1];
    const key = heads.join(',');
    if (key !== last) { window.__wbLive.push({heads, phase}); last = key; }
  }, 50);
}
"""

#: True once the recorder's latest entry shows `n` tables.
_RECORDED = "(n) => window.__wbLive.length > 0 && window.__wbLive[window.__wbLive.length - 1].heads.length === n"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A tiny real dataset and an ablation report (of test_ablate's fast stand-in trial) in one data directory."""
    from conftest import stand_in_trial
    from workbench.learning.ablate import JSON_NAME, AblationSettings, ablate
    from workbench.data.dataset import collect
    from workbench.core.atomic import write_json

    root = tmp_path_factory.mktemp("data")
    dataset = root / "small.parquet"
    df = collect(objects=OBJECTS, trials=4, conditions="benchmark", out=dataset, workers=1, seed=0, progress=False)
    assert (df["status"] == "ok").sum() >= 8, df[["object", "status", "message"]]
    settings = AblationSettings(objects="apple,orange,tennis_ball", trials=8, workers=1,
                                taxel_noise_counts=(0.0, 10.0), encoder_noise_deg=(0.0, 1.0),
                                feature_sets=("theta_grasp_init", "all"), classifier_sets=("all",))
    data = ablate(settings, out=root / "ablate", progress=False, trial_fn=stand_in_trial)
    write_json(data, root / "ablate" / JSON_NAME)
    return root, dataset


@pytest.fixture(scope="module")
def other(files):
    """A second dataset to evaluate in the Results tab, without the tennis ball: 4 objects x 6 trials per
    condition, features scattered around a mean per object (test_web_live.write_dataset)."""
    from conftest import write_dataset

    return write_dataset(files[0] / "other.parquet", objects=("apple", "orange", "sponge", "golf_ball"))


def test_live_recognition_after_each_phase_and_the_ablation_view(files, other, tmp_path):
    from playwright.sync_api import sync_playwright

    root, dataset = files
    holds = tmp_path / "holds"
    holds.mkdir()
    args = ["--dataset", str(dataset), "--data-dir", str(root), "--runs-dir", str(tmp_path / "runs"),
            "--trial-fn", "conftest:held_trial"]
    tests = str(Path(__file__).resolve().parent)
    env = {"PYTHONPATH": os.pathsep.join(p for p in (tests, os.environ.get("PYTHONPATH", "")) if p),
           HOLD_DIR_ENV: str(holds)}
    with ServerProcess(args=args, env=env) as srv, sync_playwright() as pw, launch_chromium(pw) as context:
        context.set_default_timeout(TIMEOUT_MS)
        page = context.new_page()
        wait_for_scene(page, srv.url, timeout_ms=TIMEOUT_MS)
        # fitted in the background on the --dataset, and said so
        page.get_by_text(re.compile(r"Recognizer fitted on .*small\.parquet \(benchmark: 3 objects, \d+ ok trials; "
                                    r"stabilized: none \(no trials in this condition\)")).first.wait_for()
        page.get_by_text("Run a trial: the top 5 appear after stabilize").first.wait_for()

        text_input(page, "seed").fill("2")
        settle(page)  # viser's page keeps only the latest of the GUI messages waiting for its throttle
        choose(page, "condition", "benchmark")
        settle(page)
        for phase in ("squeeze", "wrap"):
            (holds / f"hold-2-{phase}").touch()
        page.evaluate(WATCH_JS)
        assert page.evaluate(CLICK_JS, "Run trial")
        # held at the first tick of squeeze, then of wrap: the tables of the phases ended so far stay on the page
        # until the recorder has read them
        for phase, tables in (("squeeze", 1), ("wrap", 2)):
            wait_for_log(srv, rf"held_trial: seed 2 held at {phase}")
            page.wait_for_function(_RECORDED, arg=tables)
            (holds / f"hold-2-{phase}").unlink()
        done = page.get_by_text(re.compile(r"Trial #1 tennis_ball, benchmark, seed 2 (completed|failed \(\w+\))"))
        done.first.wait_for()
        page.wait_for_function(_RECORDED, arg=3)  # wrap's table follows the trial's end
        seen = page.evaluate("() => { clearInterval(window.__wbLiveTimer); return window.__wbLive; }")
        page.screenshot(path=str(tmp_path / "live_recognition.png"))
        assert "completed" in done.first.inner_text(), seen  # seed 2 of the benchmark tennis ball completes (seed 1 ends unstable)

        # each phase's top 5 appears once that phase has ended, with the feature set it completed, in order
        heads = [s["heads"] for s in seen]
        stab, squeeze, wrap = "stabilize=Θ_grasp^init/6", "squeeze=Θ_grasp/12", "wrap=All/45"
        assert heads == [[], [stab], [stab, squeeze], [stab, squeeze, wrap]], seen
        assert seen[1]["phase"] == "SQUEEZE" and seen[2]["phase"] == "WRAP", seen
        # each table ranks the dataset's 3 objects (fewer than 5), with scores
        panel = page.get_by_text("After wrap: All").first.locator("xpath=ancestor::div[1]/..").inner_text()
        ranked = re.findall(r"^\s*([1-5])\s+([a-z_]+)", panel, flags=re.M)
        assert [k for k, _ in ranked] == ["1", "2", "3"] * 3, panel
        assert {o for _, o in ranked} <= set(OBJECTS), panel
        assert len(re.findall(r"[+-]\d+\.\d{3}", panel)) == 3 * 3, panel  # 3 phases x 3 objects
        assert "not in this dataset" not in page.locator("body").inner_text()

        # a dataset evaluated in the Results tab becomes this tab's recognizer: fitted on it, the trial just run
        # is ranked again among its objects, and the tennis ball is said not to be one of them
        page.get_by_role("tab", name="Results").click()
        text_input(page, "dataset").fill(str(other))
        settle(page)
        text_input(page, "curve repeats").fill("0")
        settle(page)
        page.get_by_role("button", name="Evaluate").click()
        page.get_by_text(re.compile(r"Done\. Evaluated .*other\.parquet")).first.wait_for()
        page.get_by_role("tab", name="Trial").click()
        page.get_by_text(re.compile(r"Recognizer fitted on .*other\.parquet \(stabilized: 4 objects, 24 ok trials; "
                                    r"benchmark: 4 objects, 24 ok trials")).first.wait_for()
        page.get_by_text(re.compile(r"tennis_ball is not in this dataset \(benchmark: apple, golf_ball, orange, "
                                    r"sponge\)")).first.wait_for()  # said plainly, above the tables
        page.get_by_text("After wrap: All").first.wait_for()
        assert "small.parquet" not in page.get_by_text("Recognizer fitted on").first.inner_text()

        # the ablation view: inside the data directory it shows the four tables and plots; outside it is refused
        page.get_by_role("tab", name="Results").click()
        page.get_by_text("ablations (workbench ablate)").first.click()
        text_input(page, "ablation report").fill("/etc/passwd")
        settle(page)
        page.get_by_role("button", name="Show ablations").click()
        page.get_by_text(re.compile(r"Refused: '/etc/passwd' is outside the server's data directories")).first \
            .wait_for()
        text_input(page, "ablation report").fill(str(root / "ablate"))
        settle(page)
        page.get_by_role("button", name="Show ablations").click()
        for heading in ("1. Layers of the stabilizer", "2. Sensor noise", "3. Classifiers on the same folds",
                        "4. Placement generalisation"):
            page.get_by_text(heading).first.wait_for()
        page.get_by_text("logistic_regression").first.wait_for()
        page.wait_for_function("() => [...document.querySelectorAll('img')].filter(i => i.naturalWidth > 300)"
                               ".length >= 4", timeout=TIMEOUT_MS)
        page.screenshot(path=str(tmp_path / "ablations.png"), full_page=True)
        page.close()
        assert srv.stop() == 0
