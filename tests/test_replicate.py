"""`workbench replicate`: its statistics against hand computations, its seeds, its settings and folder checks, and
a run on a stand-in trial function, resumed after being killed (`workbench.learning.replicate`)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

from workbench.commands import cli
from workbench.core.errors import ConfigError
from workbench.core.seeds import DEVELOPMENT_SEEDS, REPLICATE_SEED_BASE, development_uses
from workbench.learning.replicate import (
    MANIFEST_NAME,
    ReplicateSettings,
    corrected_resampled_t,
    mean_ci95,
    paired_t,
    replicate,
    split_seed,
)
from workbench.protocol.features import FEATURE_SETS

TESTS = Path(__file__).resolve().parent


# ----------------------------------------------------------------------------------------------- statistics


def test_mean_ci95_is_the_t_interval_over_the_collections():
    x = [0.80, 0.84, 0.78, 0.90, 0.83]
    m = sum(x) / 5
    s = math.sqrt(sum((v - m) ** 2 for v in x) / 4)
    half = 2.7764451051977987 * s / math.sqrt(5)  # t_{0.975, 4}
    got = mean_ci95(x)
    assert got["mean"] == pytest.approx(m) and got["std"] == pytest.approx(s) and got["n"] == 5
    assert got["ci95"] == pytest.approx([m - half, m + half])
    with pytest.raises(ValueError, match="at least 2"):
        mean_ci95([0.5])


def test_paired_t_is_the_one_sample_t_of_the_differences():
    a, b = [0.90, 0.88, 0.93, 0.91], [0.80, 0.85, 0.81, 0.86]
    d = np.subtract(a, b)
    t = d.mean() / (d.std(ddof=1) / math.sqrt(4))
    p = 2 * scipy.stats.t.sf(abs(t), 3)
    got = paired_t(a, b)
    assert got["t"] == pytest.approx(t) and got["p"] == pytest.approx(p) and got["df"] == 3
    assert paired_t([0.75, 0.5], [0.5, 0.25])["p"] is None  # every difference equal: no variance, no p


def test_corrected_resampled_t_inflates_the_variance_by_the_test_train_ratio():
    d = [0.05, 0.10, 0.02, 0.08, 0.07, 0.03, 0.09, 0.04]
    j, m, var = len(d), np.mean(d), np.var(d, ddof=1)
    t = m / math.sqrt((1 / j + 1 / 3) * var)  # Nadeau and Bengio (2003): 1/J + n_test/n_train
    got = corrected_resampled_t(d, 1 / 3)
    assert got["t"] == pytest.approx(t) and got["p"] == pytest.approx(2 * scipy.stats.t.sf(t, j - 1))
    assert got["df"] == 7 and got["n_splits"] == 8
    naive = scipy.stats.ttest_1samp(d, 0.0)  # without the correction the same data look far more significant
    assert naive.pvalue < got["p"]
    assert corrected_resampled_t([0.25, 0.25, 0.25], 1 / 3)["p"] is None


def test_split_seeds_start_at_the_collection_seed_and_differ_between_repeats():
    seeds = [split_seed(1_000_000, r) for r in range(10)]
    assert seeds[0] == 1_000_000 and len(set(seeds)) == 10
    assert split_seed(1_000_000, 3) == split_seed(1_000_000, 3) != split_seed(1_000_001, 3)


# ------------------------------------------------------------------------------------------------ the seeds


def test_every_development_seed_has_a_reason_and_the_held_out_base_avoids_them():
    assert all(use.reason and len(use.seeds) > 0 for use in DEVELOPMENT_SEEDS)
    listed = {s for use in DEVELOPMENT_SEEDS for s in use.seeds}
    assert {0, 5, 6007, 4241} <= listed
    assert any(use.domain == "demonstration" and 0 in use.seeds for use in DEVELOPMENT_SEEDS)
    assert development_uses(range(REPLICATE_SEED_BASE, REPLICATE_SEED_BASE + 100)) == []
    assert [s for s, _ in development_uses([6007, 12345, 4241])] == [6007, 4241]
    # the tests' pinned collection seeds are in the registry: every seed=N literal of a collect/reproduce call
    import re

    pinned = set()
    for path in TESTS.glob("test_*.py"):
        for call in re.findall(r"(?:collect|reproduce|ablate)\([^)]*\bseed=(\d+)", path.read_text(encoding="utf-8")):
            pinned.add(int(call))
    assert pinned and pinned <= listed, sorted(pinned - listed)


def test_settings_refuse_one_collection_a_development_seed_and_an_overlapping_base():
    with pytest.raises(ConfigError, match="collections.*>= 2"):
        ReplicateSettings(collections=1)
    with pytest.raises(ConfigError, match="development seed 6007 .*held-out reproduce"):
        ReplicateSettings(seed_base=6007)
    with pytest.raises(ConfigError, match="6005..6009 include development seed 6007"):
        ReplicateSettings(seed_base=6005, collections=5)  # the base is free, its streams overlap one
    with pytest.raises(ConfigError, match="cv_repeats"):
        ReplicateSettings(cv_repeats=4)
    with pytest.raises(ConfigError, match="trials"):
        ReplicateSettings(trials=3)
    assert list(ReplicateSettings(seed_base=6008, collections=2).seeds) == [6008, 6009]


def test_cli_refuses_bad_input_in_one_line_and_a_foreign_folder(tmp_path, capsys):
    assert cli.main(["replicate", "--collections", "1", "--out", str(tmp_path / "r")]) == 2
    assert "collections=1" in capsys.readouterr().err
    assert cli.main(["replicate", "--seed-base", "0", "--out", str(tmp_path / "r")]) == 2
    assert "development seed 0" in capsys.readouterr().err
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert cli.main(["replicate", "--collections", "2", "--out", str(foreign)]) == 2
    err = capsys.readouterr().err
    assert "other files (notes.txt)" in err and MANIFEST_NAME in err
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]  # nothing written
    other = tmp_path / "other"
    other.mkdir()
    (other / MANIFEST_NAME).write_text(json.dumps({"objects": "all", "trials": 12}))
    assert cli.main(["replicate", "--collections", "2", "--out", str(other)]) == 2
    assert "trials=12, not 20" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------ whole runs


ARGS = ["replicate", "--collections", "2", "--objects", "tennis_ball,apple,tea_box", "--trials", "4",
        "--workers", "1", "--curve-repeats", "0", "--no-progress", "--trial-fn", "conftest:stand_in_trial"]


@pytest.mark.slow
def test_replicate_summarizes_the_collections_with_the_collection_as_unit(tmp_path):
    from conftest import stand_in_trial

    lines: list[str] = []
    settings = ReplicateSettings(collections=2, objects="tennis_ball,apple,tea_box", trials=4, workers=1,
                                 curve_repeats=0)
    data = replicate(settings, out=tmp_path, trial_fn=stand_in_trial, progress=False, echo=lines.append)
    assert lines[0].startswith("expected run time: about ") and "48 trials left of 48" in lines[0]
    assert data["collections"] == [REPLICATE_SEED_BASE, REPLICATE_SEED_BASE + 1]
    reports = [json.loads((tmp_path / f"seed-{s}" / "report.json").read_text()) for s in data["collections"]]
    for condition in ("stabilized", "benchmark"):
        assert list(data["summary"][condition]) == list(FEATURE_SETS)
        for name, e in data["summary"][condition].items():
            values = [r[condition][name]["mean"] for r in reports]
            assert e["values"] == values and e["ci95"] == pytest.approx(mean_ci95(values)["ci95"])
    # Table II: tennis_ball and apple are YCB objects, tea_box is not (its entry says so)
    for condition in ("stabilized", "benchmark"):
        for name, e in data["ycb_only"][condition].items():
            assert e["values"] == [r["ycb_only"][condition][name]["mean"] for r in reports]
    assert data["paper"]["table_i"]["stabilized"]["all"] == [0.99, 0.006]
    for name, d in data["difference"].items():
        s = [r["stabilized"][name]["mean"] for r in reports]
        b = [r["benchmark"][name]["mean"] for r in reports]
        assert d["mean"] == pytest.approx(np.mean(np.subtract(s, b)))
        assert d["p"] == (None if np.ptp(np.subtract(s, b)) == 0 else pytest.approx(scipy.stats.ttest_rel(s, b).pvalue))
        for r, nb in zip(reports, d["nadeau_bengio"]):
            cv = r["replicate"]["repeated_cv"][name]
            assert nb["n_splits"] == 20 and len(cv["differences"]) == 20  # 5 repeats x 4 folds
            # repeat 0 is the evaluation's own split: its folds are Table I's
            assert cv["stabilized"][:4] == r["stabilized"][name]["folds"]
            assert nb["p"] == corrected_resampled_t(cv["differences"], 1 / 3)["p"]
    pc = data["paper_confusions"]
    assert pc["n_collections"] == 2 and pc["pairs"][0]["objects"] == ["tennis_ball", "tea_box"]
    cell = pc["pairs"][0]["conditions"]["stabilized"]
    assert cell["counts"]["tau"] == sum(c["pairs"][0]["conditions"]["stabilized"]["counts"]["tau"]
                                        for c in (r["paper_confusions"] for r in reports))
    assert pc["pairs"][4]["conditions"]["stabilized"]["status"] == "not collected"
    assert len(data["provenance"]["stable_grasp_model"]["sha256"]) == 64
    text = (tmp_path / "replicate.txt").read_text()
    assert "Nadeau-Bengio" in text and "Provenance" in text and "tennis_ball/tea_box" in text
    assert "YCB only, stabilized" in text
    assert json.loads((tmp_path / "replicate.json").read_text())["collections"] == data["collections"]


@pytest.mark.slow
def test_a_killed_replicate_resumes_without_redoing_a_finished_collection(tmp_path):
    out = tmp_path / "r"
    env = dict(os.environ, PYTHONPATH=str(TESTS) + os.pathsep + os.environ.get("PYTHONPATH", ""), MPLBACKEND="Agg")
    argv = [sys.executable, "-m", "workbench.commands.cli", *ARGS, "--out", str(out)]
    first = out / f"seed-{REPLICATE_SEED_BASE}" / "report.json"
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 600
        while not first.exists():  # the state: the first collection's report is written
            assert proc.poll() is None, f"replicate ended before its first report: {proc.stdout.read()[-2000:]}"
            assert time.monotonic() < deadline, "no first report within 600 s"
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    assert not (out / "replicate.json").exists()
    written = first.stat().st_mtime_ns
    parts = sorted((out / f"seed-{REPLICATE_SEED_BASE}" / "dataset.parquet.parts").iterdir())
    stamps = [p.stat().st_mtime_ns for p in parts]
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"collection seed {REPLICATE_SEED_BASE}: finished before, report read back" in done.stdout
    assert f"collection seed {REPLICATE_SEED_BASE + 1}:" in done.stdout
    assert first.stat().st_mtime_ns == written and [p.stat().st_mtime_ns for p in parts] == stamps
    data = json.loads((out / "replicate.json").read_text())
    assert data["collections"] == [REPLICATE_SEED_BASE, REPLICATE_SEED_BASE + 1]
    # a third run changes nothing and says so; another --trials in the same folder is refused
    again = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0 and again.stdout.count("finished before") == 2
    assert "24 trials left" not in again.stdout and "no trial left of 48" in again.stdout
    refused = subprocess.run([*argv[:-2], "--trials", "5", "--out", str(out)], env=env, capture_output=True,
                             text=True, timeout=300)
    assert refused.returncode == 2 and "trials=4, not 5" in refused.stderr
