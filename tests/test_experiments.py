"""The recognition experiments on synthetic trials: tables, comparison, confusions, curve, validation, CLI."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import scipy.stats

from workbench.commands import cli
from workbench.core.errors import ConfigError, DatasetError
from workbench.learning.experiments import (
    CrossValidationResult,
    compare,
    effective_rank,
    evaluate,
    mcnemar_exact_p,
    validate_dataset,
)
from workbench.protocol.features import FEATURE_COLUMNS, FEATURE_SETS, THETA_WRAP
from workbench.data.schema import read_dataset
from workbench.learning.plots import BARS_NAME, CURVE_NAME, confusion_name

OBJECTS = ("apple", "orange", "tennis_ball", "tea_box", "sponge", "soccer_ball")
YCB = {"apple", "orange", "tennis_ball", "tea_box"}
NOISE = {"stabilized": 0.4, "benchmark": 2.5}  # feature std around each object's mean


def make_trials(
    *, n_trials: int = 20, seed: int = 0, failures: dict[tuple[str, str], list[str]] | None = None
) -> pd.DataFrame:
    """Synthetic trials: each object a random mean, the benchmark noisier; failed trials appended (NaN)."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(scale=1.0, size=(len(OBJECTS), len(FEATURE_COLUMNS)))
    frames = []
    for condition, noise in NOISE.items():
        for k, obj in enumerate(OBJECTS):
            features = centres[k] + noise * rng.normal(size=(n_trials, len(FEATURE_COLUMNS)))
            statuses = ["ok"] * n_trials + list((failures or {}).get((condition, obj), []))
            features = np.vstack([features, np.full((len(statuses) - n_trials, len(FEATURE_COLUMNS)), np.nan)])
            frame = pd.DataFrame(features, columns=list(FEATURE_COLUMNS))
            frame.insert(0, "object", obj)
            frame.insert(1, "source", "ycb" if obj in YCB else "extra")
            frame.insert(2, "condition", condition)
            frame.insert(3, "trial", np.arange(len(statuses)))
            frame.insert(4, "seed", rng.integers(0, 2**31, size=len(statuses)))
            frame.insert(5, "status", statuses)
            frames.append(frame)
    return pd.concat(frames, ignore_index=True)


FAILURES = {("benchmark", "apple"): ["dropped", "dropped"], ("stabilized", "sponge"): ["no_contact"]}


@pytest.fixture(scope="module")
def dataset() -> pd.DataFrame:
    return make_trials(failures=FAILURES)


@pytest.fixture(scope="module")
def report(dataset):
    return evaluate(dataset, seed=0, curve_repeats=2)


def test_tables_have_every_condition_and_feature_set_with_four_folds(report):
    d = report.to_dict()
    for key in ("stabilized", "benchmark", "ycb_only", "comparison", "curve", "confusions", "excluded", "timings"):
        assert key in d
    for condition in ("stabilized", "benchmark"):
        assert list(d[condition]) == list(FEATURE_SETS)
        for name, entry in d[condition].items():
            assert len(entry["folds"]) == 4
            assert all(0.0 <= a <= 1.0 for a in entry["folds"])
            assert entry["mean"] == pytest.approx(np.mean(entry["folds"]))
            assert entry["std"] == pytest.approx(np.std(entry["folds"], ddof=1))
            assert entry["n_trials"] == 120 and entry["n_objects"] == 6
        assert list(d["ycb_only"][condition]) == list(FEATURE_SETS)
        assert d["ycb_only"][condition]["all"]["n_objects"] == 4
    assert report.table_ii["stabilized"]["all"].labels == ("apple", "orange", "tea_box", "tennis_ball")


def test_each_fold_tests_five_trials_of_every_object(report):
    r = report.table_i["stabilized"]["tau"]
    assert r.labels == tuple(sorted(OBJECTS))
    for c in range(len(OBJECTS)):
        assert np.bincount(r.fold[r.y_true == c], minlength=4).tolist() == [5, 5, 5, 5]


def test_better_separated_condition_wins_significantly(report):
    c = report.comparison["all"]
    assert c.stabilized[0] > 0.95 and c.benchmark[0] < c.stabilized[0]
    assert c.fisher_p < 0.05
    d = report.to_dict()["comparison"]
    assert set(d) == set(FEATURE_SETS)
    assert d["all"]["trials"] == {"stabilized": 120, "benchmark": 120}
    assert d["all"]["difference"] == pytest.approx(c.stabilized[0] - c.benchmark[0])
    # the pooled count is the fold counts summed
    assert d["all"]["correct"]["benchmark"] == round(sum(report.to_dict()["benchmark"]["all"]["folds"]) * 30)


def test_fisher_p_value_matches_the_hypergeometric_sum():
    def result(correct: int, n: int) -> CrossValidationResult:
        y = np.arange(n) % 2
        pred = np.where(np.arange(n) < correct, y, 1 - y)
        fold = np.arange(n) % 4
        return CrossValidationResult("c", "all", ("a", "b"), y, pred, fold, np.ones(4), np.ones(4))

    c = compare(result(20, 20), result(12, 20))
    # two-sided Fisher: sum of the tables no more probable than the observed one, margins fixed
    dist = scipy.stats.hypergeom(40, 32, 20)  # population, correct trials, stabilized trials
    observed = dist.pmf(20)
    expected = sum(dist.pmf(k) for k in range(12, 21) if dist.pmf(k) <= observed * (1 + 1e-7))
    assert c.fisher_p == pytest.approx(expected)
    assert c.correct == {"stabilized": 20, "benchmark": 12}


def test_mcnemar_pairs_the_trials_ok_in_both_conditions_by_index():
    def result(condition: str, trials: list[int], correct: list[bool]) -> CrossValidationResult:
        y = np.zeros(len(trials), dtype=int)
        pred = np.where(correct, 0, 1)
        fold = np.arange(len(trials)) % 4
        return CrossValidationResult(condition, "all", ("a", "b"), y, pred, fold, np.ones(4), np.ones(4),
                                     trial=np.array(trials), n_rows=12)

    # trial 9 is ok only when stabilized, trial 8 only in the benchmark: neither is a pair
    stab = result("stabilized", [0, 1, 2, 3, 4, 5, 6, 7, 9], [True] * 7 + [False, True])
    bench = result("benchmark", [0, 1, 2, 3, 4, 5, 6, 7, 8], [True, False, False, False, False, False, True, True,
                                                              True])
    m = compare(stab, bench).paired
    assert (m["n"], m["both"], m["stabilized_only"], m["benchmark_only"], m["neither"]) == (8, 2, 5, 1, 0)
    # exact two-sided: 2 P[X <= 1], X ~ Binomial(6, 1/2) = 2 * 7/64
    assert m["p"] == pytest.approx(14 / 64)
    f = compare(stab, bench).failures_as_errors
    assert f["accuracy"] == {"stabilized": pytest.approx(8 / 12), "benchmark": pytest.approx(4 / 12)}
    assert f["p"] == pytest.approx(scipy.stats.fisher_exact([[8, 4], [4, 8]]).pvalue)
    assert mcnemar_exact_p(0, 0) == 1.0 and mcnemar_exact_p(3, 3) == 1.0


def test_report_has_the_paired_test_the_sensitivity_line_and_the_curve_object_count(report):
    d = report.to_dict()["comparison"]["all"]
    # 120 trials per condition ok, apple's two benchmark failures are extra rows (trials 20, 21): all 120 pair
    assert d["paired_mcnemar"]["n"] == 120
    assert d["paired_mcnemar"]["p"] < 0.05
    assert d["failures_as_errors"]["rows"] == {"stabilized": 121, "benchmark": 122}
    text = report.to_text()
    assert "McNemar" in text and "failed trials counted as errors (stabilized 121 rows" in text
    assert "All features, 6 objects" in text
    assert report.to_dict()["curve"]["stabilized"]["n_objects"] == 6


@pytest.mark.slow
def test_shuffled_object_labels_evaluate_at_chance():
    # The feature rows permuted across the trials of a condition (the same as shuffling the object labels):
    # nothing links features to labels, so the pooled
    # out-of-fold correct count is then at most Binomial(n, 1/K)'s 99.9 % quantile (K objects). The same
    # dataset unshuffled must be far above it, or the check could not fail.
    df = make_trials(n_trials=20, seed=3)
    df = df[df["condition"] == "stabilized"].reset_index(drop=True)
    rng = np.random.default_rng(11)
    shuffled = df.copy()
    shuffled[list(FEATURE_COLUMNS)] = df[list(FEATURE_COLUMNS)].to_numpy()[rng.permutation(len(df))]
    n, k = len(df), len(OBJECTS)
    bound = scipy.stats.binom.ppf(0.999, n, 1 / k)
    for name in ("theta_grasp_init", "all"):
        real = evaluate(df, curve_repeats=0, feature_sets=[name]).table_i["stabilized"][name]
        chance = evaluate(shuffled, curve_repeats=0, feature_sets=[name]).table_i["stabilized"][name]
        assert real.correct.sum() > 2 * bound
        assert chance.correct.sum() <= bound, (name, int(chance.correct.sum()), bound)


def test_confusion_matrices_sum_the_folds(report, dataset):
    d = report.to_dict()["confusions"]
    for condition in ("stabilized", "benchmark"):
        for name in FEATURE_SETS:
            entry = d[condition][name]
            matrix = np.array(entry["matrix"])
            assert entry["labels"] == list(OBJECTS)  # dataset order
            assert matrix.sum() == 120 and matrix.sum(axis=1).tolist() == [20] * 6
            assert np.trace(matrix) / 120 == pytest.approx(np.mean(report.to_dict()[condition][name]["folds"]))
            sym = matrix + matrix.T
            for pair in entry["top_pairs"]:
                a, b = (OBJECTS.index(o) for o in pair["objects"])
                assert pair["count"] == sym[a, b] > 0
            counts = [p["count"] for p in entry["top_pairs"]]
            assert counts == sorted(counts, reverse=True)


def test_every_out_of_fold_prediction_is_in_the_report_with_its_ranked_scores(report, dataset):
    d = report.to_dict()["predictions"]
    assert set(d) == {"stabilized", "benchmark"}
    for condition in ("stabilized", "benchmark"):
        ok = dataset[(dataset["condition"] == condition) & (dataset["status"] == "ok")]
        assert list(d[condition]) == list(FEATURE_SETS)
        for name, records in d[condition].items():
            r = report.table_i[condition][name]
            assert len(records) == len(ok) == r.y_true.size
            assert {x["trial_id"] for x in records} == {f"{o}/{condition}/{t}" for o, t in zip(ok["object"], ok["trial"])}
            matrix = np.zeros((6, 6), dtype=int)
            for x in records:
                assert x["trial_id"] == f"{x['object']}/{x['condition']}/{x['trial']}"
                assert (x["condition"], x["feature_set"]) == (condition, name)
                assert x["correct"] == (x["predicted"] == x["object"])
                assert 0 <= x["fold"] < 4
                keys, scores = zip(*x["top"])
                assert len(keys) == 5 == len(set(keys)) and set(keys) <= set(OBJECTS)
                assert keys[0] == x["predicted"]  # the prediction is the largest output (6 classes)
                assert list(scores) == sorted(scores, reverse=True)
                matrix[OBJECTS.index(x["object"]), OBJECTS.index(x["predicted"])] += 1
            # the report's confusion matrix (dataset order) is these records counted
            assert matrix.tolist() == report.to_dict()["confusions"][condition][name]["matrix"]
            assert sum(x["correct"] for x in records) == int(r.correct.sum())
            assert [x["fold"] for x in records] == r.fold.tolist()


def test_predictions_rank_both_outputs_of_a_two_object_fit():
    from workbench.learning.crossval import fit_predict, fit_predict_ranked

    rng = np.random.default_rng(3)
    X = np.vstack([rng.normal(0, 1, (12, 4)), rng.normal(1.5, 1, (12, 4))])
    y = np.repeat([0, 1], 12)
    pred, sigma, lam, top, scores = fit_predict_ranked(X[::2], y[::2], X[1::2], 0)
    plain = fit_predict(X[::2], y[::2], X[1::2], 0)
    assert np.array_equal(pred, plain[0]) and (sigma, lam) == plain[1:]
    assert top.shape == scores.shape == (12, 2)
    assert np.allclose(scores[:, 0], -scores[:, 1]) and (scores[:, 0] >= 0).all()
    assert np.array_equal(top[:, 0], pred)


def test_predictions_without_trial_indices_have_no_trial_id():
    r = CrossValidationResult("c", "all", ("x", "y"), np.array([0, 1]), np.array([1, 1]), np.array([0, 1]),
                              np.ones(2), np.ones(2))
    assert [(x["trial_id"], x["trial"], x["correct"], x["top"]) for x in r.predictions()] == [
        (None, None, False, []), (None, None, True, [])]
    with pytest.raises(ValueError, match="trial=None"):
        r.trial_ids()


def _records(condition, name, rows):
    return [{"trial_id": f"{o}/{condition}/{i}", "object": o, "predicted": q, "condition": condition,
             "feature_set": name} for i, (o, q) in enumerate(rows)]


def test_paper_confusions_count_each_pair_both_ways_and_state_whether_the_resolution_reproduces():
    from workbench.learning.paper_confusions import PaperPair, aggregate_paper_confusions, paper_confusions

    pairs = (PaperPair(("a", "b"), "theta_grasp_init", "theta_grasp", "the squeeze"),
             PaperPair(("a", "c"), "theta_grasp_init", "theta_grasp", "the squeeze"),
             PaperPair(("b", "c"), "theta_grasp_init", "theta_grasp", "the squeeze"),
             PaperPair(("a", "zz"), "tau", "theta_all", "the encoders"),
             PaperPair(("a", "b"), "tau", "theta_all", "the encoders"))
    init = [("a", "b"), ("a", "b"), ("b", "a"), ("a", "c"), ("b", "b"), ("c", "a"), ("c", "b"), ("c", "c")]
    squeeze = [("a", "a"), ("a", "b"), ("b", "b"), ("a", "c"), ("b", "b"), ("c", "a"), ("c", "c"), ("c", "c")]
    preds = {"stabilized": {"theta_grasp_init": _records("stabilized", "theta_grasp_init", init),
                            "theta_grasp": _records("stabilized", "theta_grasp", squeeze)}}
    d = paper_confusions(preds, labels=("a", "b", "c"), pairs=pairs)
    ab, ac, bc, azz, ab_tau = (p["conditions"]["stabilized"] for p in d["pairs"])
    # a/b: 3 confusions (two a->b, one b->a) on the first contact, 1 after the squeeze: 1 <= 3/2
    assert ab["counts"] == {"theta_grasp_init": 3, "theta_grasp": 1} and ab["status"] == "reproduces"
    assert ab["reproduces"] is True and ab["n_trials"] == 5
    assert ab["confused_trials"]["theta_grasp"] == ["a/stabilized/1"]
    # a/c: 2 -> 2: not resolved; b/c: 1 -> 0 reproduces (c->b once; b->c never)
    assert (ac["counts"], ac["status"], ac["reproduces"]) == ({"theta_grasp_init": 2, "theta_grasp": 2},
                                                              "not resolved", False)
    assert (bc["counts"], bc["status"]) == ({"theta_grasp_init": 1, "theta_grasp": 0}, "reproduces")
    assert (azz["status"], azz["reproduces"], azz["counts"]) == ("not collected", None, {})
    assert ab_tau["status"] == "not evaluated" and ab_tau["reproduces"] is None
    # an object in the dataset but absent from the condition's predictions was left out
    assert paper_confusions(preds, labels=("a", "b", "c", "zz"), pairs=pairs)["pairs"][3]["conditions"][
        "stabilized"]["status"] == "left out"
    # over collections: counts summed, the verdict on the sums, and how many collections reproduce alone
    none = {"stabilized": {"theta_grasp_init": _records("stabilized", "theta_grasp_init", [("a", "a")] * 4
                                                        + [("b", "b")] * 4),
                           "theta_grasp": _records("stabilized", "theta_grasp", [("a", "b")] * 4 + [("b", "b")] * 4)}}
    agg = aggregate_paper_confusions([d, paper_confusions(none, labels=("a", "b", "c"), pairs=pairs)])
    cell = agg["pairs"][0]["conditions"]["stabilized"]
    assert cell["per_collection"] == {"theta_grasp_init": [3, 0], "theta_grasp": [1, 4]}
    assert cell["counts"] == {"theta_grasp_init": 3, "theta_grasp": 5} and cell["status"] == "not resolved"
    assert cell["statuses"] == ["reproduces", "not confused"] and cell["n_reproduce"] == 1
    assert cell["n_trials"] == 13 and agg["n_collections"] == 2
    assert agg["pairs"][3]["conditions"]["stabilized"]["status"] == "not collected"


def test_report_has_the_papers_pairs_counted_from_its_predictions(report):
    from workbench.learning.paper_confusions import PAPER_PAIRS

    d = report.to_dict()
    pc = d["paper_confusions"]
    assert [tuple(p["objects"]) for p in pc["pairs"]] == [p.objects for p in PAPER_PAIRS]
    for p in pc["pairs"]:
        for condition in ("stabilized", "benchmark"):
            cell = p["conditions"][condition]
            if not set(p["objects"]) <= set(OBJECTS):  # the synthetic set has no soft_soccer_ball, chips_can...
                assert cell["status"] == "not collected" and cell["counts"] == {}
                continue
            a, b = (OBJECTS.index(o) for o in p["objects"])
            for name in FEATURE_SETS:
                m = np.array(d["confusions"][condition][name]["matrix"])
                assert cell["counts"][name] == m[a, b] + m[b, a] == len(cell["confused_trials"][name])
            assert cell["status"] in ("reproduces", "not confused", "not resolved")
    assert "tennis_ball/tea_box" in report.to_text() and "The paper's confusions" in report.to_text()


def test_report_provenance_names_the_code_model_config_catalog_and_environment(report, dataset):
    import re

    from workbench.learning.provenance import git_state

    p = report.to_dict()["provenance"]
    assert set(p) == {"workbench_version", "git", "protocol_version", "stable_grasp_model", "config", "catalog",
                      "environment", "collection"}
    assert re.fullmatch(r"[0-9a-f]{64}", p["stable_grasp_model"]["sha256"])
    assert re.fullmatch(r"[0-9a-f]{64}", p["config"]["sha256"]) and p["config"]["source"] == "defaults"
    assert re.fullmatch(r"[0-9a-f]{64}", p["catalog"]["sha256"]) and p["catalog"]["n_objects"] == 30
    assert p["catalog"]["n_files"] > 60 and p["catalog"]["missing"] == []  # mesh, URDF and hull files
    assert p["collection"] is None  # a synthetic table carries no manifest
    assert p["environment"]["numpy"] == np.__version__
    if p["git"] is not None:  # a git checkout: its commit, and the dirty flag git reported
        assert re.fullmatch(r"[0-9a-f]{40}", p["git"]["commit"]) and p["git"]["dirty"] in (True, False)
    text = report.to_text()
    assert "Provenance" in text and p["stable_grasp_model"]["sha256"] in text and p["catalog"]["sha256"] in text


def test_provenance_without_git_is_null_and_the_catalog_digest_reads_file_contents(tmp_path):
    import dataclasses

    from workbench.learning.provenance import catalog_digest, config_digest, git_state, report_provenance
    from workbench.objects.catalog import load_catalog
    from workbench.protocol.config import TrialConfig

    assert git_state(tmp_path) is None
    (tmp_path / ".git").mkdir()  # a broken checkout: git fails, the state is unknown, nothing raises
    assert git_state(tmp_path) is None
    spec = load_catalog()["chips_can"]  # a mesh, its URDF and three collision hulls the URDF names
    for folder in ("urdf", "meshes"):
        (tmp_path / folder).mkdir()
    urdf = tmp_path / "urdf" / spec.urdf_path.name
    urdf.write_bytes(spec.urdf_path.read_bytes())
    for f in spec.mesh_path.parent.glob("chips_can*.obj"):
        (tmp_path / "meshes" / f.name).write_bytes(f.read_bytes())
    copied = dataclasses.replace(spec, mesh_path=tmp_path / "meshes" / spec.mesh_path.name, urdf_path=urdf)
    before = catalog_digest([copied])
    assert before == catalog_digest([spec]) and before["n_files"] == 5  # same names and bytes: folders do not count
    hull = tmp_path / "meshes" / "chips_can_collision_01.obj"
    hull.write_bytes(hull.read_bytes() + b"# one more line\n")
    after = catalog_digest([copied])
    assert after["sha256"] != before["sha256"] and after["n_files"] == 5
    hull.unlink()
    assert catalog_digest([copied])["missing"] == [hull.name]
    default = config_digest(TrialConfig(), source="defaults")["sha256"]
    assert config_digest(TrialConfig(stable_grasp_model="x.json"), source="given")["sha256"] != default
    # a dataset's manifest: its config is the one in force, and its record is repeated
    manifest = {"seed": 7, "trial_fn": "t:f", "protocol_version": 8, "config": None, "environment": {"python": "3"}}
    p = report_provenance(manifest=manifest)
    assert p["config"] == {"sha256": default, "source": "defaults"} and p["collection"]["seed"] == 7
    recorded = report_provenance(manifest={**manifest, "config": {"stable_grasp_model": None, "catalog": None}})
    assert recorded["config"]["source"] == "dataset manifest" and recorded["config"]["sha256"] != default


def test_top_pairs_are_symmetric_counts():
    y_true = np.array([0, 0, 0, 1, 1, 2, 2, 2])
    y_pred = np.array([1, 1, 0, 0, 1, 0, 2, 1])
    r = CrossValidationResult("c", "all", ("x", "y", "z"), y_true, y_pred, np.arange(8) % 4, np.ones(4), np.ones(4))
    assert r.top_pairs(5) == [
        {"objects": ["x", "y"], "count": 3},
        {"objects": ["x", "z"], "count": 1},
        {"objects": ["y", "z"], "count": 1},
    ]


def test_failed_trials_are_excluded_and_counted(report):
    excluded = report.to_dict()["excluded"]
    assert excluded["rows"] == {"stabilized": {"sponge": {"no_contact": 1}}, "benchmark": {"apple": {"dropped": 2}}}
    assert excluded["n_rows"] == {"stabilized": 1, "benchmark": 2}
    assert excluded["objects"] == {"stabilized": {}, "benchmark": {}}
    assert "no_contact 1" in report.to_text()



def _failed(df, condition: str, key: str, *, from_trial: int, status: str):
    """The trials of `key` in `condition` from `from_trial` on marked failed (status, no features), as a failed
    trial's row is written."""
    drop = (df["condition"] == condition) & (df["object"] == key) & (df["trial"] >= from_trial)
    df.loc[drop, "status"] = status
    df.loc[drop, list(FEATURE_COLUMNS)] = np.nan
    return df

def test_object_with_too_few_ok_trials_is_left_out_of_its_condition_with_a_warning():
    df = _failed(make_trials(n_trials=8), "benchmark", "sponge", from_trial=3, status="timeout")
    r = evaluate(df, curve_repeats=1, feature_sets=["all"])
    assert r.table_i["benchmark"]["all"].labels == tuple(sorted(o for o in OBJECTS if o != "sponge"))
    assert len(r.table_i["stabilized"]["all"].labels) == 6
    assert r.to_dict()["excluded"]["objects"]["benchmark"] == {"sponge": 3}
    assert any("sponge (3 ok)" in w for w in r.warnings)
    # 8 ok trials: 5 test + at most 3 training trials per object on the curve
    assert r.curve["stabilized"].n_train == (3,)
    assert any("curve points" in w for w in r.warnings)


def test_curve_spans_three_to_fifteen_training_trials(report):
    for condition in ("stabilized", "benchmark"):
        c = report.to_dict()["curve"][condition]
        assert c["n_train"] == list(range(3, 16))
        assert np.array(c["accuracies"]).shape == (2, 13)
        assert all(0.0 <= m <= 1.0 for m in c["mean"])
        assert c["n_test_per_object"] == 5
    assert report.curve["stabilized"].mean[-1] > report.curve["benchmark"].mean[-1]
    assert report.curve["benchmark"].mean[-1] > report.curve["benchmark"].mean[0]


def test_text_shows_the_paper_beside_ours(report):
    text = report.to_text()
    assert "Table I" in text and "Table II" in text
    assert "80.5 +-  2.0" in text and "69.9 +-  1.4" in text and "97.6 +-  0.5" in text
    assert "Fisher" in text and "training trials per object" in text


@pytest.mark.slow
def test_same_seed_same_report_whatever_the_row_order():
    df = make_trials(seed=3)
    kwargs = dict(seed=5, curve_repeats=1, feature_sets=["theta_grasp"])
    a, b = evaluate(df, **kwargs).to_dict(), evaluate(df, **kwargs).to_dict()
    shuffled = evaluate(df.sample(frac=1.0, random_state=1), **kwargs).to_dict()
    other_seed = evaluate(df, **{**kwargs, "seed": 6}).to_dict()
    for d in (a, b, shuffled, other_seed):
        d.pop("timings")
        d.pop("provenance")  # the commit and its dirty flag, which another engineer's edit can flip in between
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    # the row order only changes the presentation order of the confusion matrices
    for key in ("stabilized", "benchmark", "ycb_only", "comparison", "curve", "excluded", "predictions",
                "paper_confusions"):
        assert shuffled[key] == a[key]
    conf_a, conf_s = a["confusions"]["benchmark"]["theta_grasp"], shuffled["confusions"]["benchmark"]["theta_grasp"]
    perm = [conf_s["labels"].index(o) for o in conf_a["labels"]]
    np.testing.assert_array_equal(np.array(conf_s["matrix"])[np.ix_(perm, perm)], conf_a["matrix"])
    assert other_seed["benchmark"]["theta_grasp"]["folds"] != a["benchmark"]["theta_grasp"]["folds"]


@pytest.mark.slow
def test_the_report_is_the_same_in_process_and_on_two_workers():
    # `workbench reproduce` evaluates on as many workers as it collected with: the fits must not depend on it
    df = make_trials(seed=4)
    kwargs = dict(seed=2, curve_repeats=1, feature_sets=["theta_grasp", "all"])
    serial, parallel = evaluate(df, n_jobs=1, **kwargs).to_dict(), evaluate(df, n_jobs=2, **kwargs).to_dict()
    for d in (serial, parallel):
        d.pop("timings")
        d.pop("provenance")
        assert d["settings"].pop("n_jobs") in (1, 2)
    assert json.dumps(serial, sort_keys=True) == json.dumps(parallel, sort_keys=True)


def test_nan_features_in_ok_rows_raise_naming_columns_and_rows(dataset):
    df = dataset.copy()
    df.loc[[0, 1, 2], "tau_thumb_03_counts"] = np.nan
    df.loc[5, "wrap_ring_2_deg"] = np.inf
    with pytest.raises(DatasetError, match=r"4 ok row.*wrap_ring_2_deg \(1 rows\).*tau_thumb_03_counts \(3 rows\)"):
        validate_dataset(df)


def test_missing_columns_and_wrong_dtypes_raise_naming_them(dataset):
    with pytest.raises(DatasetError, match=r"missing 2 required column.*source, grasp_fin_middle_2_deg"):
        evaluate(dataset.drop(columns=["source", "grasp_fin_middle_2_deg"]))
    df = dataset.copy()
    df["trial"] = df["trial"].astype(float)
    df["tau_middle_00_counts"] = df["tau_middle_00_counts"].astype(str)
    with pytest.raises(DatasetError, match=r"trial \(float64, expected integers\).*tau_middle_00_counts"):
        validate_dataset(df)
    df = dataset.copy()
    df.loc[3, "condition"] = "stabilised"
    with pytest.raises(DatasetError, match=r"condition.*1 row.*'stabilised'.*stabilized, benchmark"):
        validate_dataset(df)
    with pytest.raises(DatasetError, match="one row per trial"):
        validate_dataset(pd.concat([dataset, dataset.iloc[:2]]))


def test_bad_settings_raise_config_error(dataset):
    with pytest.raises(ConfigError, match="feature_sets"):
        evaluate(dataset, feature_sets=["touch"])
    with pytest.raises(ConfigError, match="seed"):
        evaluate(dataset, seed=-1)
    with pytest.raises(ConfigError, match="tau_normalization"):
        evaluate(dataset, tau_normalization="minmax")


def test_tau_is_standardized_within_each_trial_as_the_icub_code_does():
    from workbench.protocol.features import TAU, feature_matrix, feature_rows, normalize_tau

    rng = np.random.default_rng(4)
    counts = rng.uniform(0, 200, size=(3, 24))
    z = normalize_tau(counts)
    np.testing.assert_allclose(z.mean(axis=1), 0, atol=1e-12)
    np.testing.assert_allclose(z.std(axis=1), 1, atol=1e-12)
    # the pattern only: a fingertip gain or grip level common to all 24 taxels changes nothing
    np.testing.assert_allclose(normalize_tau(1.07 * counts + 3.0), z, atol=1e-12)
    np.testing.assert_array_equal(normalize_tau(np.full((1, 24), 5.0)), np.zeros((1, 24)))
    frame = pd.DataFrame(np.hstack([rng.normal(size=(3, 21)), counts]), columns=list(FEATURE_COLUMNS))
    all_z = feature_matrix(frame, "all")
    np.testing.assert_array_equal(all_z[:, :21], frame[list(FEATURE_COLUMNS[:21])].to_numpy())  # encoders untouched
    np.testing.assert_allclose(all_z[:, 21:], z, atol=1e-12)
    np.testing.assert_array_equal(feature_matrix(frame, "tau", tau="counts"), counts)
    with pytest.raises(ValueError, match="23 of the 24 tau columns"):
        feature_rows(counts[:, :23], TAU[:23])
    with pytest.raises(ValueError, match="expected one of zscore, counts"):
        feature_rows(counts, TAU, tau="unit")


@pytest.mark.slow
def test_tau_normalization_is_a_setting_of_the_evaluation_and_named_in_its_report(dataset):
    # the synthetic taxels carry their class in their level as well as their pattern: both settings run and the
    # report says which one it used
    z = evaluate(dataset, seed=0, curve_repeats=0, feature_sets=["tau"])
    counts = evaluate(dataset, seed=0, curve_repeats=0, feature_sets=["tau"], tau_normalization="counts")
    assert "tau standardized within each trial" in z.to_text() and "tau in counts" in counts.to_text()
    assert z.to_dict()["settings"]["tau_normalization"] == "zscore"
    pred_z = z.table_i["benchmark"]["tau"].y_pred  # the noisier condition: errors to differ in
    pred_c = counts.table_i["benchmark"]["tau"].y_pred
    assert not np.array_equal(pred_z, pred_c)  # the setting reaches the fits


def test_read_dataset_reads_any_table_of_trials_as_parquet_csv_or_directory_and_rejects_other_paths(tmp_path, dataset):
    dataset.to_parquet(tmp_path / "d.parquet")
    dataset.to_csv(tmp_path / "d.csv", index=False)
    pd.testing.assert_frame_equal(read_dataset(tmp_path / "d.parquet"), dataset)
    csv = read_dataset(tmp_path / "d.csv")
    assert csv.shape == dataset.shape and csv["status"].tolist() == dataset["status"].tolist()
    (tmp_path / "dir").mkdir()
    dataset.to_parquet(tmp_path / "dir" / "part-0.parquet")
    pd.testing.assert_frame_equal(read_dataset(tmp_path / "dir"), dataset)
    with pytest.raises(DatasetError, match="nothing.parquet does not exist"):
        read_dataset(tmp_path / "nothing.parquet")
    (tmp_path / "d.txt").write_text("x")
    with pytest.raises(DatasetError, match=r"suffix '.txt'; expected .parquet, .pq, .csv"):
        read_dataset(tmp_path / "d.txt")
    (tmp_path / "broken.parquet").write_bytes(b"not parquet at all")
    with pytest.raises(DatasetError, match="cannot read"):
        read_dataset(tmp_path / "broken.parquet")
    dataset.drop(columns=["source"]).to_parquet(tmp_path / "short.parquet")
    with pytest.raises(DatasetError, match=r"short.parquet: dataset is missing 1 required column.*source"):
        read_dataset(tmp_path / "short.parquet")


@pytest.mark.slow
def test_cli_writes_json_and_plots(tmp_path, dataset, capsys):
    path = tmp_path / "trials.parquet"
    dataset.to_parquet(path)
    out, report_path = tmp_path / "plots", tmp_path / "report" / "eval.json"
    argv = ["evaluate", str(path), "--json", str(report_path), "--out", str(out), "--curve-repeats", "1",
            "--feature-sets", "theta_grasp_init,all"]
    assert cli.main(argv) == 0
    assert "Table I" in capsys.readouterr().out
    data = json.loads(report_path.read_text())
    assert set(data["stabilized"]) == {"theta_grasp_init", "all"}
    assert data["comparison"]["all"]["fisher_exact_p"] < 0.05
    expected = [BARS_NAME, CURVE_NAME, confusion_name("stabilized", "theta_grasp_init"),
                confusion_name("stabilized", "all"), confusion_name("benchmark", "all")]
    for name in expected:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert sorted(p.name for p in out.iterdir()) == sorted(expected)
    assert not [p for p in report_path.parent.iterdir() if p.name != "eval.json"]  # no temporary left


def test_cli_reports_a_bad_dataset_in_one_line(tmp_path, capsys):
    assert cli.main(["evaluate", str(tmp_path / "missing.parquet")]) == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "Traceback" not in err


def test_effective_rank_counts_the_directions_carrying_one_percent_of_the_variance():
    # Theta_wrap built from 2 latent directions (variances 100 and 10 deg^2) plus 0.01 deg^2 noise per channel:
    # shares about 0.91 and 0.09, the 7 noise directions far below 1 %; NaN rows of failed trials are ignored.
    rng = np.random.default_rng(3)
    n = 400
    basis = np.linalg.qr(rng.normal(size=(len(THETA_WRAP), 2)))[0].T  # (2, 9) orthonormal
    x = rng.normal(size=(n, 2)) * [10.0, np.sqrt(10.0)] @ basis + 0.1 * rng.normal(size=(n, len(THETA_WRAP)))
    df = pd.DataFrame(x, columns=list(THETA_WRAP))
    df["condition"], df["status"] = "stabilized", "ok"
    failed = pd.DataFrame({c: [np.nan] for c in THETA_WRAP} | {"condition": ["stabilized"], "status": ["dropped"]})
    r = effective_rank(pd.concat([df, failed], ignore_index=True))
    assert r.rank == 2 and r.n_trials == n and len(r.shares) == len(THETA_WRAP)
    assert r.shares[0] == pytest.approx(100 / 110, abs=0.03) and sum(r.shares) == pytest.approx(1.0)
    assert "effective rank 2" in r.to_text()
    with pytest.raises(DatasetError, match="expected at least 2"):
        effective_rank(df, condition="benchmark")
    with pytest.raises(ConfigError, match="unknown condition"):
        effective_rank(df, condition="stabilised")


def test_the_curve_covers_every_object_and_skips_the_points_its_fewest_trial_object_cannot_fill():
    df = _failed(make_trials(n_trials=20), "benchmark", "sponge", from_trial=17, status="dropped")
    r = evaluate(df, curve_repeats=1, feature_sets=["all"])
    for condition in ("stabilized", "benchmark"):
        assert len(r.curve[condition].objects) == len(OBJECTS)  # the sponge is not left out
        assert r.curve[condition].n_train == tuple(range(3, 13))  # 17 ok: 5 test + at most 12 training
    assert any("curve points n = [13, 14, 15] skipped" in w for w in r.warnings)
    assert not any(w.startswith("curve:") for w in r.warnings)
