"""Live recognition in the Trial tab and the ablation view of the Results tab, without a browser: the recognizer
fitted once per dataset off the calling thread, the phase features the worker streams, the panel's text, and the
ablation report's path, checks, tables and plots."""

from __future__ import annotations

import json
import os
import threading
import time

import numpy as np
import pytest

from workbench.web import ablation_view
from workbench.web.geometry import Frame
from workbench.web.trial_worker import TrialRecording, TrialRequest, TrialWorker
from conftest import OBJECTS, write_dataset
from workbench.web.live import RecognizerCache, phase_top, recognition_markdown
from workbench.core.errors import AccessError, ConfigError, DatasetError
from workbench.protocol.features import FEATURE_COLUMNS, THETA_GRASP_FIN, THETA_GRASP_INIT, THETA_WRAP, TAU
from workbench.learning.recognition import Recognizer
from workbench.data.schema import read_dataset



# ========================================================================================= the recognizers


def test_the_recognizer_is_fitted_once_per_dataset_off_the_calling_thread(tmp_path):
    path = write_dataset(tmp_path / "d.parquet")
    release, loads = threading.Event(), []

    def slow_load(p):
        loads.append((p, threading.current_thread().name))
        assert release.wait(30)
        return read_dataset(p)

    cache = RecognizerCache(load=slow_load)
    entry = cache.request(path)
    assert entry.state == "fitting" and "Fitting the recognizer on" in entry.describe()  # returned at once
    assert cache.request(str(path)) is entry  # asked again while fitting: the same fit
    release.set()
    assert entry.wait(60) and entry.state == "ready", entry.message
    assert len(loads) == 1 and loads[0][1] == "recognizer-fit" and cache.fits == 1
    assert set(entry.recognizers) == {"stabilized", "benchmark"}
    assert entry.labels == tuple(sorted(OBJECTS))
    text = entry.describe()
    assert str(path) in text and "stabilized: 4 objects, 24 ok trials" in text and "benchmark: 4 objects" in text
    assert cache.request(path) is entry and len(loads) == 1  # once per dataset
    # the same models as a direct fit
    df = read_dataset(path)
    row = df[df["condition"] == "stabilized"].iloc[7]
    direct = Recognizer.fit(df, condition="stabilized").after_phase("squeeze", row.to_dict())
    assert phase_top(entry, "stabilized", "squeeze", row.to_dict()) == (direct, "")
    # a new file at that path is a new dataset: fitted again
    time.sleep(0.01)
    write_dataset(path, objects=OBJECTS[:3])
    os.utime(path, ns=(time.time_ns(), time.time_ns() + 10**9))
    again = cache.request(path)
    assert again is not entry and again.wait(60) and again.labels == tuple(sorted(OBJECTS[:3])) and cache.fits == 2


def test_the_cache_keeps_the_last_datasets(tmp_path):
    paths = [write_dataset(tmp_path / f"d{k}.parquet", objects=OBJECTS[:2], n_trials=4) for k in range(3)]
    cache = RecognizerCache(max_datasets=2)
    first = cache.request(paths[0])
    cache.request(paths[1])
    assert cache.request(paths[0]) is first  # requested again: the most recent
    cache.request(paths[2])  # forgets d1, the least recently requested
    assert cache.request(paths[0]) is first and cache.fits == 3
    cache.request(paths[1])
    assert cache.fits == 4
    with pytest.raises(ConfigError, match="max_datasets"):
        RecognizerCache(max_datasets=0)


def test_a_dataset_that_cannot_be_fitted_says_why(tmp_path):
    cache = RecognizerCache()
    one = cache.request(write_dataset(tmp_path / "one.parquet", objects=("apple",)))
    assert one.wait(60) and one.state == "failed"
    assert "1 object(s) with ok stabilized trials; expected at least 2" in one.message
    assert "⚠ No recognizer for" in one.describe()
    missing = cache.request(tmp_path / "missing.parquet")
    assert missing.wait(60) and missing.state == "failed" and "does not exist" in missing.message
    # one condition only: that condition is fitted, the other is said to be missing
    half = cache.request(write_dataset(tmp_path / "stab.parquet", conditions=("stabilized",)))
    assert half.wait(60) and half.state == "ready" and set(half.recognizers) == {"stabilized"}
    assert half.skipped == {"benchmark": "no trials in this condition"}
    assert "benchmark: none (no trials in this condition)" in half.describe()


# ============================================================================================== the panel


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    path = write_dataset(tmp_path_factory.mktemp("live") / "d.parquet")
    entry = RecognizerCache().request(path)
    assert entry.wait(60) and entry.state == "ready"
    return entry, read_dataset(path)


def test_the_panel_shows_the_top_5_of_each_phase_that_has_ended(fitted):
    entry, df = fitted
    row = df[(df["condition"] == "benchmark") & (df["object"] == "orange")].iloc[0].to_dict()
    stabilize = {c: row[c] for c in THETA_GRASP_INIT}
    text = recognition_markdown(entry, object_key="orange", condition="benchmark",
                                phase_features={"stabilize": stabilize})
    assert "**After stabilize: Θ_grasp^init** (6 features)" in text
    assert "After squeeze" not in text and "After wrap" not in text
    top = entry.recognizers["benchmark"].after_phase("stabilize", stabilize)
    assert len(top) == 4  # 4 objects: fewer than 5
    rank_one = f"| 1 | {'**orange** ✓' if top[0][0] == 'orange' else top[0][0]} | {top[0][1]:+.3f} |"
    assert rank_one in text
    for k, (obj, score) in enumerate(top, start=1):
        assert f"| {k} | " in text and f"{score:+.3f}" in text and obj in text
    full = recognition_markdown(entry, object_key="orange", condition="benchmark",
                                phase_features={"stabilize": stabilize, "squeeze": row, "wrap": row})
    assert "**After squeeze: Θ_grasp** (12 features)" in full and "**After wrap: All** (45 features)" in full
    assert full.index("After stabilize") < full.index("After squeeze") < full.index("After wrap")
    assert "not in this dataset" not in full


def test_the_panel_says_plainly_what_the_dataset_cannot_answer(fitted, tmp_path):
    entry, df = fitted
    row = df.iloc[0].to_dict()
    text = recognition_markdown(entry, object_key="golf_ball", condition="stabilized",
                                phase_features={"stabilize": row})
    assert "⚠ **golf_ball is not in this dataset** (stabilized: apple, orange, sponge, tennis_ball)" in text
    assert "| 1 | " in text  # the scores are still shown, with the warning
    assert "Evaluate a dataset in the Results tab" in recognition_markdown(
        None, object_key="apple", condition="stabilized", phase_features={})
    waiting = recognition_markdown(entry, object_key=None, condition="", phase_features={})
    assert "Recognizer fitted on" in waiting and "Run a trial" in waiting
    # features a failed phase left out: the reason, not a guess
    partial = {c: row[c] for c in THETA_GRASP_INIT}
    text = recognition_markdown(entry, object_key="apple", condition="stabilized",
                                phase_features={"squeeze": partial})
    assert "After squeeze: Θ_grasp** (12 features): no answer: feature set 'theta_grasp' needs 12" in text
    half = RecognizerCache().request(write_dataset(tmp_path / "s.parquet", conditions=("stabilized",)))
    assert half.wait(60)
    text = recognition_markdown(half, object_key="apple", condition="benchmark", phase_features={"wrap": row})
    assert ("⚠ **This dataset cannot recognize benchmark trials** (no trials in this condition); it has: "
            "stabilized.") in text and "After wrap" not in text


def _frame(k: int, phase: str) -> Frame:
    return Frame(index=k, row={"t_s": 0.02 * k, "phase": phase}, links=np.zeros((1, 7)), object_pose=np.zeros(7))


def test_a_recording_shows_each_phase_from_the_first_frame_after_it():
    rec = TrialRecording(TrialRequest("apple", "stabilized", 0))
    for k in range(3):
        rec._append(_frame(k, "stabilize"))
    rec._phase_ended("stabilize", {"a": 1.0})
    rec._append(_frame(3, "squeeze"))
    rec._phase_ended("stabilize", {"a": 2.0})  # reported once
    assert rec.features_by(2) == {} and rec.features_by(3) == {"stabilize": {"a": 1.0}}
    rec._phase_ended("squeeze", {"a": 1.0, "b": 2.0})
    rec._append(_frame(4, "wrap"))
    rec._finish("ok", "", {"features": {"a": 1.0, "b": 2.0, "c": 3.0}})
    assert rec.phase_features["wrap"] == (4, {"a": 1.0, "b": 2.0, "c": 3.0})  # with the result, at the last frame
    assert list(rec.features_by(4)) == ["stabilize", "squeeze", "wrap"] and list(rec.features_by(3)) == ["stabilize"]
    failed = TrialRecording(TrialRequest("apple", "stabilized", 0))
    failed._append(_frame(0, "squeeze"))
    failed._finish("dropped", "object moved", {"features": {"a": 1.0}})
    assert failed.phase_features == {}  # a failed trial's wrap never ended


@pytest.mark.slow
def test_the_worker_streams_the_features_of_each_phase_as_it_ends():
    """A real trial: Θ_grasp^init after stabilize, Θ_grasp^fin and tau after squeeze, all 45 after wrap, each the
    trial's own values and each due at the first frame of the next phase."""
    worker = TrialWorker()
    try:
        assert worker.wait_ready(120) and worker.fatal is None
        rec = TrialRecording(TrialRequest("tennis_ball", "benchmark", 2, request_id=1))
        worker.run(rec)
        assert rec.wait_done(300)
    finally:
        worker.close()
    assert rec.status == "ok", rec.message
    final = rec.summary["features"]
    (i_stab, stab), (i_sq, sq), (i_wrap, wrap) = (rec.phase_features[p] for p in ("stabilize", "squeeze", "wrap"))
    assert set(stab) == set(THETA_GRASP_INIT)
    assert set(sq) == set(THETA_GRASP_INIT + THETA_GRASP_FIN + TAU) and set(wrap) == set(FEATURE_COLUMNS)
    assert all(stab[c] == final[c] for c in stab) and all(sq[c] == final[c] for c in sq)
    assert set(THETA_WRAP) <= set(wrap)
    assert rec.frames[i_stab - 1].phase == "stabilize" and rec.frames[i_stab].phase == "squeeze"
    assert rec.frames[i_sq - 1].phase == "squeeze" and rec.frames[i_sq].phase == "wrap"
    assert i_wrap == len(rec) - 1


# ========================================================================================= the ablation view


@pytest.fixture(scope="module")
def ablation_report(tmp_path_factory):
    """A real `ablate` report, on test_ablate's fast stand-in trial."""
    from conftest import stand_in_trial
    from workbench.learning.ablate import JSON_NAME, AblationSettings, ablate
    from workbench.core.atomic import write_json

    out = tmp_path_factory.mktemp("ablate")
    settings = AblationSettings(objects="apple,orange,tennis_ball", trials=8, workers=1,
                                taxel_noise_counts=(0.0, 10.0), encoder_noise_deg=(0.0, 1.0),
                                feature_sets=("theta_grasp_init", "all"), classifier_sets=("all",))
    data = ablate(settings, out=out, progress=False, trial_fn=stand_in_trial)
    return write_json(data, out / JSON_NAME), data


@pytest.mark.slow
def test_the_ablation_path_stays_in_the_data_directories(tmp_path, ablation_report):
    path, _ = ablation_report
    inside = path.parent
    assert ablation_view.parse_ablation_path(str(path), within=[inside]) == path.resolve()
    assert ablation_view.parse_ablation_path(inside.name, base=inside.parent, within=[inside]) == path.resolve()
    with pytest.raises(AccessError, match=r"'/etc/passwd' is outside the server's data directories"):
        ablation_view.parse_ablation_path("/etc/passwd", within=[inside])
    with pytest.raises(AccessError, match="outside the server's data directories"):
        ablation_view.parse_ablation_path(str(inside / ".." / "elsewhere.json"), within=[inside])
    with pytest.raises(DatasetError, match="type the path"):
        ablation_view.parse_ablation_path("  ", within=[inside])
    with pytest.raises(DatasetError, match="does not exist"):
        ablation_view.parse_ablation_path(str(tmp_path / "nothing.json"), within=[tmp_path])
    (tmp_path / "report.txt").write_text("x")
    with pytest.raises(DatasetError, match="is not a .json file"):
        ablation_view.parse_ablation_path(str(tmp_path / "report.txt"), within=[tmp_path])


def test_a_file_that_is_not_an_ablation_report_is_refused(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(DatasetError, match="is not valid JSON"):
        ablation_view.read_ablation(bad)
    bad.write_text(json.dumps({"settings": {}, "layers": {}}))
    with pytest.raises(DatasetError, match="lacks every ablation; expected `settings` and at least one of layers, "
                                           "noise, classifiers, placement, single_changes"):
        ablation_view.read_ablation(bad)
    bad.write_text(json.dumps({"layers": {"full": {}}}))
    with pytest.raises(DatasetError, match="lacks settings; expected `settings`"):
        ablation_view.read_ablation(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(DatasetError, match="expected a JSON object; got list"):
        ablation_view.read_ablation(bad)
    bad.write_text(json.dumps({"settings": {}, "layers": {"full": {}}}))
    shaped_wrong = ablation_view.read_ablation(bad)
    with pytest.raises(DatasetError, match=r"is not in the format of `workbench ablate` \(KeyError: 'feature_sets'\)"):
        ablation_view.ablation_markdown(shaped_wrong, path=bad)


@pytest.mark.slow
def test_the_ablation_view_shows_the_four_tables_and_plots(tmp_path, ablation_report):
    path, data = ablation_report
    read = ablation_view.read_ablation(path)
    text = ablation_view.ablation_markdown(read, path=path)
    for heading in ("**1. Layers of the stabilizer**", "**2. Sensor noise**", "**3. Classifiers on the same folds**",
                    "**4. Placement generalisation**"):
        assert heading in text
    full = data["layers"]["full"]
    acc = full["accuracy"]["all"]
    assert f"| full | {100 * full['ok_rate']:.0f} | {1000 * full['alpha_std_median_rad']:.1f} |" in text
    assert f"{100 * acc['mean']:.1f}±{100 * acc['std']:.1f}" in text
    assert "| variant | ok % | α std | Θ_g^init | All | McNemar |" in text
    for name in ("gmm_off", "benchmark_model_mean", "high_level_off", "position_pinch", "kernel_rls", "svm_rbf",
                 "random_forest", "knn", "logistic_regression", "narrow_cv", "wide_cv", "narrow_to_wide"):
        assert f"| {name} |" in text, name
    m = data["layers"]["gmm_off"]["mcnemar_vs_full_all"]
    assert f"{m['p']:.2g} ({m['n']})" in text
    assert "| 10 counts |" in text  # the taxel sweep's second level
    plots = ablation_view.ablation_plots(read, tmp_path / "plots")
    assert set(plots) == set(ablation_view.PLOTS) - {"ablation_single_changes.png"}  # the default run's four
    assert all(p.stat().st_size > 1000 for p in plots.values())
    assert "**5. Single changes**" not in text


@pytest.mark.slow
def test_a_variants_only_report_shows_its_single_changes(tmp_path):
    """`workbench ablate --variants move_at_contact` writes only `single_changes`: the view shows that table and
    its plot, with `full`'s row first and the one setting the variant changed."""
    from test_ablate import neutral_trial
    from workbench.learning.ablate import JSON_NAME, AblationSettings, ablate
    from workbench.core.atomic import write_json

    settings = AblationSettings(objects="apple,orange,tennis_ball", trials=8, workers=1,
                                feature_sets=("theta_grasp_init", "all"), variants=("move_at_contact",))
    data = ablate(settings, out=tmp_path / "run", progress=False, trial_fn=neutral_trial)
    read = ablation_view.read_ablation(write_json(data, tmp_path / "run" / JSON_NAME))
    text = ablation_view.ablation_markdown(read)
    assert "**5. Single changes**" in text and "**1. Layers of the stabilizer**" not in text
    row = data["single_changes"]["move_at_contact"]["rows"][0]
    acc = row["accuracy"]["all"]
    assert f"| move_at_contact | {100 * row['ok_rate']:.0f} |" in text
    assert f"{100 * acc['mean']:.1f}±{100 * acc['std']:.1f}" in text
    assert "`protocol.reference_move_start` = `'contact'` (default `'release'`)" in text
    assert text.index("| full |") < text.index("| move_at_contact |")
    plots = ablation_view.ablation_plots(read, tmp_path / "plots")
    assert set(plots) == {"ablation_single_changes.png"} and plots["ablation_single_changes.png"].stat().st_size > 1000
