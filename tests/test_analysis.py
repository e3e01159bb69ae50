"""`workbench analyze` on a small hand-made dataset, its values checked against a hand computation."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from workbench.learning.analysis import analyze
from workbench.learning.analysis_report import format_analysis
from workbench.commands.cli import main
from workbench.core.errors import DatasetError
from workbench.protocol.features import FEATURE_COLUMNS, THETA_WRAP

PHASE_COLUMNS = [f"t_{p}_end_s" for p in ("open", "place", "approach", "stabilize", "squeeze", "wrap")]
SOFTNESS = {"apple": "hard", "sponge": "soft"}

# alpha_o (rad) and the thumb proximal angle at Theta_grasp_init (deg), per (object, condition), trials 0..2
ALPHA = {("apple", "stabilized"): [1.50, 1.52, 1.54], ("apple", "benchmark"): [1.40, 1.50, 1.60],
         ("sponge", "stabilized"): [1.50, 1.60, 1.55], ("sponge", "benchmark"): [1.00, 1.40, 9.90]}
THUMB_1 = {("apple", "stabilized"): [10.0, 11.0, 12.0], ("apple", "benchmark"): [10.0, 12.0, 14.0],
           ("sponge", "stabilized"): [20.0, 21.0, 25.0], ("sponge", "benchmark"): [20.0, 24.0, 30.0]}
#: squeeze deflection (deg) of the thumb and middle proximal joints
DEFLECT = {"apple": (2.0, 1.0), "sponge": (4.0, 2.0)}


def _row(obj: str, condition: str, trial: int) -> dict:
    failed = obj == "sponge" and condition == "stabilized" and trial == 2  # dropped during the squeeze
    row = {"object": obj, "source": "ycb", "condition": condition, "trial": trial, "seed": 100 + trial,
           "status": "dropped" if failed else "ok", "x_alpha_stabilized_rad": ALPHA[obj, condition][trial]}
    row.update({c: 0.0 for c in FEATURE_COLUMNS})
    row.update({c: float(k) for k, c in enumerate(PHASE_COLUMNS)})
    row["grasp_init_thumb_1_deg"] = THUMB_1[obj, condition][trial]
    row["grasp_init_middle_1_deg"] = 30.0
    row["grasp_fin_thumb_1_deg"] = row["grasp_init_thumb_1_deg"] + DEFLECT[obj][0]
    row["grasp_fin_middle_1_deg"] = 30.0 + DEFLECT[obj][1]
    # thumb: taxel 0 (10.3 mm from the joint) 100 counts, taxel 5 (14.1 mm) 50, every other taxel 5
    row.update({f"tau_thumb_{i:02d}_counts": 5.0 for i in range(12)})
    row["tau_thumb_00_counts"], row["tau_thumb_05_counts"] = 100.0, 50.0
    row["tau_middle_06_counts"] = 80.0  # one taxel, 14.1 mm
    # Theta_wrap: one direction of variation only (index distal coupled to proximal, twice its angle)
    row["wrap_index_1_deg"], row["wrap_index_2_deg"] = 10.0 + trial, 20.0 + 2 * trial
    if failed:
        row.update({c: math.nan for c in FEATURE_COLUMNS})
        row["t_wrap_end_s"] = math.nan
    return row


def _dataset() -> pd.DataFrame:
    rows = [_row(o, c, t) for o in ("apple", "sponge") for c in ("stabilized", "benchmark") for t in range(3)]
    df = pd.DataFrame(rows)
    return df.astype({c: "string" for c in ("object", "source", "condition", "status")})


def test_spread_ratios_use_the_trials_ok_in_both_conditions():
    data = analyze(_dataset(), softness=SOFTNESS)
    apple, sponge = data["spread"]["objects"]["apple"], data["spread"]["objects"]["sponge"]
    assert apple["n_paired"] == 3 and sponge["n_paired"] == 2  # sponge trial 2 failed when stabilized
    assert apple["alpha_std_rad"]["stabilized"] == pytest.approx(0.02)
    assert apple["alpha_std_rad"]["benchmark"] == pytest.approx(0.10)
    assert apple["alpha_ratio"] == pytest.approx(0.2)
    # sponge: std of (1.5, 1.6) over std of (1.0, 1.4); the benchmark's unpaired trial 2 (9.9) is not used
    assert sponge["alpha_std_rad"]["benchmark"] == pytest.approx(0.4 / math.sqrt(2))
    assert sponge["alpha_ratio"] == pytest.approx(0.25)
    summary = data["spread"]["summary"]
    assert summary["alpha"] == {"n_objects": 2, "n_below_1": 2, "median_ratio": pytest.approx(0.225)}
    # Theta_grasp_init: only thumb_1 varies, so the total spread is its std: apple 1 vs 2, sponge (20, 21) vs (20, 24)
    assert apple["theta_init_ratio"]["thumb_1"] == pytest.approx(0.5)
    assert sponge["theta_init_total_ratio"] == pytest.approx(0.25)
    assert summary["theta_init_total"]["median_ratio"] == pytest.approx(0.375)
    assert apple["theta_init_ratio"]["thumb_2"] is None  # no spread in either condition: undefined (NaN -> null)
    assert summary["theta_init_thumb_2"]["n_objects"] == 0


def test_squeeze_taxels_outcomes_and_wrap_rank_by_hand():
    data = analyze(_dataset(), softness=SOFTNESS)
    classes = data["squeeze"]["stabilized"]["classes"]
    assert classes["hard"] == {"n_objects": 1, "thumb_1_deg": 2.0, "middle_1_deg": 1.0, "pinch_deg": 3.0}
    assert classes["soft"]["pinch_deg"] == pytest.approx(6.0)
    apple = data["taxels"]["stabilized"]["objects"]["apple"]
    assert apple["thumb"]["total_counts"] == pytest.approx(200.0)
    assert apple["thumb"]["active_taxels"] == pytest.approx(2.0)
    others = 2 * 10.3 + 2 * 12.5 + 2 * 14.1 + 3 * 18.7 + 20.9  # taxels 1-4, 6-11 at 5 counts each
    assert apple["thumb"]["centroid_mm"] == pytest.approx((100 * 10.3 + 50 * 14.1 + 5 * others) / 200)
    assert apple["middle"] == {"total_counts": 80.0, "active_taxels": 1.0, "centroid_mm": pytest.approx(14.1)}
    assert apple["fingertip_mean"]["total_counts"] == pytest.approx(140.0)
    assert data["taxels"]["stabilized"]["range"]["total_counts"] == [pytest.approx(140.0)] * 2
    sponge = data["outcomes"]["objects"]["sponge"]["stabilized"]
    assert sponge == {"n": 3, "n_ok": 2, "ok_rate": pytest.approx(2 / 3), "failures": {"dropped": 1},
                      "phases": {"squeeze": 1}}
    assert data["outcomes"]["per_condition"]["stabilized"]["ok_rate"] == pytest.approx(5 / 6)
    assert data["outcomes"]["n_objects_ok_95_both"] == 1
    rank = data["wrap_rank"]
    assert rank["n_trials"] == 5 and rank["effective_rank"] == 1
    assert rank["variance_fractions"][0] == pytest.approx(1.0)
    text = format_analysis(data)
    assert "ratio < 1 for 2 of 2 objects, median ratio 0.23" in text
    assert "1 of 9 singular values" in text
    # where the numbers came from: the code, the model, the catalog in force (no manifest on a synthetic table)
    assert data["provenance"]["collection"] is None and len(data["provenance"]["stable_grasp_model"]["sha256"]) == 64
    assert f"catalog sha256 {data['provenance']['catalog']['sha256']}" in text


def test_effective_rank_counts_the_directions_above_the_threshold():
    df = _dataset()
    ok = (df["condition"] == "stabilized") & (df["status"] == "ok")
    # a second, independent direction: ring proximal +-1 deg on alternate trials, orthogonal to the index ramp
    df.loc[ok, "wrap_ring_1_deg"] = [1.0, -2.0, 1.0, 0.0, 0.0]
    X = df.loc[ok, list(THETA_WRAP)].to_numpy(float)
    s = np.linalg.svd(X - X.mean(axis=0), compute_uv=False)
    assert analyze(df, softness=SOFTNESS)["wrap_rank"]["effective_rank"] == int((s**2 / (s**2).sum() >= 0.01).sum())
    assert analyze(df, softness=SOFTNESS)["wrap_rank"]["effective_rank"] == 2


def test_cli_writes_the_report_json_and_plots(tmp_path, capsys, monkeypatch):
    import workbench.learning.analysis as analysis

    path = tmp_path / "d.parquet"
    _dataset().to_parquet(path)
    original = analysis.analyze
    monkeypatch.setattr(analysis, "analyze", lambda df, **kw: original(df, softness=SOFTNESS, **kw))
    assert main(["analyze", str(path), "--json", str(tmp_path / "a.json"), "--out", str(tmp_path / "out")]) == 0
    saved = json.loads((tmp_path / "a.json").read_text())
    assert saved["spread"]["summary"]["alpha"]["median_ratio"] == pytest.approx(0.225)
    assert {p.name for p in (tmp_path / "out").iterdir()} == {
        "analysis.txt", "analysis.json", "spread_ratios.png", "squeeze_by_softness.png", "taxel_statistics.png"}
    assert "Spread across trials" in capsys.readouterr().out


def test_missing_alpha_column_is_a_clear_error(tmp_path, capsys):
    df = _dataset().drop(columns=["x_alpha_stabilized_rad"])
    with pytest.raises(DatasetError, match="x_alpha_stabilized_rad"):
        analyze(df, softness=SOFTNESS)
    df.to_parquet(tmp_path / "d.parquet")
    assert main(["analyze", str(tmp_path / "d.parquet")]) == 2
    assert "x_alpha_stabilized_rad" in capsys.readouterr().err
