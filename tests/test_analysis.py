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


def test_taus_spread_is_its_24_taxels_total_std_in_counts_and_standardized():
    df = _dataset()
    # taxel 3 of the thumb moves with the trial: 10, 16, 22 counts benchmark, 10, 11, 12 stabilized
    step = {"stabilized": 1.0, "benchmark": 6.0}
    df["tau_thumb_03_counts"] = [10.0 + step[c] * t for c, t in zip(df["condition"], df["trial"])]
    apple = analyze(df, softness=SOFTNESS)["spread"]["objects"]["apple"]
    assert apple["tau_total_std_counts"] == {"stabilized": pytest.approx(1.0), "benchmark": pytest.approx(6.0)}
    assert apple["tau_total_ratio"] == pytest.approx(1 / 6)
    from workbench.protocol.features import TAU, normalize_tau

    rows = df[(df["object"] == "apple") & (df["condition"] == "benchmark")]
    z = normalize_tau(rows[list(TAU)].to_numpy(float))
    assert apple["tau_zscore_total_std"]["benchmark"] == pytest.approx(np.sqrt(np.var(z, axis=0, ddof=1).sum()))
    data = analyze(df, softness=SOFTNESS)
    # the sponge's trials 0 and 1 (its stabilized trial 2 failed): 10, 11 against 10, 16, the same ratio
    assert data["spread"]["summary"]["tau_total"] == {"n_objects": 2, "n_below_1": 2,
                                                      "median_ratio": pytest.approx(1 / 6)}
    assert "tau (total, counts)            ratio < 1 for 2 of 2 objects, median ratio 0.17" in format_analysis(data)


def _placed_dataset() -> pd.DataFrame:
    """3 objects x 6 trials: in the benchmark the thumb's contact moves across the pad with the placement's
    vertical offset dz (0.38 mm per mm), in the stabilized condition it moves by noise the placement does not
    explain; along the finger it never moves."""
    from workbench.protocol.results import PLACEMENT_COLUMNS

    rng = np.random.default_rng(7)
    rows = []
    for obj in ("apple", "sponge", "plum"):
        for trial in range(6):
            # offsets within +-6 mm, angles within +-0.2 rad
            placement = dict(zip(PLACEMENT_COLUMNS, np.concatenate([rng.uniform(-0.006, 0.006, 3),
                                                                    rng.uniform(-0.2, 0.2, 3)])))
            noise = rng.uniform(-1.0, 1.0)
            for condition in ("stabilized", "benchmark"):
                row = _row("apple", condition, trial % 3)
                row.update(object=obj, trial=trial, status="ok", **placement)
                row.update({c: 0.0 for c in row if c.startswith("tau_")})
                shift = 5.0 * (1000 * placement["place_dz_m"] if condition == "benchmark" else noise)
                # taxels 2 (+3.8 mm across) and 0 (-3.8 mm), both 10.3 mm from the joint: across = 3.8 * 2 shift / 100
                row["tau_thumb_02_counts"], row["tau_thumb_00_counts"] = 50.0 + shift, 50.0 - shift
                row["tau_middle_06_counts"] = 80.0
                rows.append(row)
    return pd.DataFrame(rows).astype({c: "string" for c in ("object", "source", "condition", "status")})


def test_the_contact_on_the_pad_its_spread_and_the_share_the_placement_explains():
    softness = {"apple": "hard", "sponge": "soft", "plum": "hard"}
    data = analyze(_placed_dataset(), softness=softness)
    pc = data["pad_contact"]
    assert pc["n_objects"] == 3 and pc["placement_recorded"]
    bench = pc["conditions"]["benchmark"]["thumb"]["across_mm"]
    assert bench["placement_r2"] == pytest.approx(1.0)
    assert bench["by_placement"]["dz_m"]["slope"] == pytest.approx(0.38)  # 0.076 mm per count x 5 counts per mm
    assert bench["by_placement"]["dz_m"]["r2"] == pytest.approx(1.0)
    assert max(v["r2"] for k, v in bench["by_placement"].items() if k != "dz_m") < 0.5
    stab = pc["conditions"]["stabilized"]["thumb"]["across_mm"]
    assert stab["placement_r2"] < 0.6 and stab["by_placement"]["dz_m"]["r2"] < 0.3
    # the spreads by hand: the across coordinate of each of apple's trials is 0.076 * shift (mm)
    df = _placed_dataset()
    apple = df[(df["object"] == "apple") & (df["condition"] == "benchmark")]
    expected = np.std(0.076 * 5.0 * 1000 * apple["place_dz_m"].to_numpy(float), ddof=1)
    assert bench["objects"]["apple"] == pytest.approx(expected)
    assert pc["ratio"]["thumb"]["across_mm"] == pytest.approx(np.median(
        [stab["objects"][o] / bench["objects"][o] for o in ("apple", "plum", "sponge")]))
    along = pc["conditions"]["benchmark"]["thumb"]["along_mm"]
    assert along["mean_mm"] == pytest.approx(10.3) and along["within_object_std_mm"] == pytest.approx(0.0, abs=1e-9)
    text = format_analysis(data)
    assert "benchmark   thumb   across  mean" in text and "placement explains 100 % (alone: dz_m 100 %" in text


def test_the_sensing_counters_in_the_analysis_and_the_evaluation(tmp_path):
    from conftest import write_dataset

    from workbench.data.schema import read_dataset
    from workbench.learning.experiments import evaluate

    df = _dataset()
    df["x_tactile_fallbacks"] = [3.0 if o == "sponge" else 0.0 for o in df["object"]]
    df["x_no_contact_reads"] = 0.0
    df["x_made_up_geometry"] = 0.0
    df.loc[(df["object"] == "sponge") & (df["trial"] == 1), ["x_no_contact_reads", "x_made_up_geometry"]] = [4.0, 1.0]
    df.loc[(df["object"] == "sponge") & (df["condition"] == "stabilized") & (df["trial"] == 2),
           "x_made_up_geometry"] = 1.0  # the dropped trial
    counters = analyze(df, softness=SOFTNESS)["counters"]
    assert counters["per_condition"]["stabilized"] == {
        "n_trials": 6, "n_uncounted": 0, "tactile_fallbacks": 9, "no_contact_reads": 4,
        "n_trials_with_tactile_fallbacks": 3, "n_trials_with_no_contact_reads": 1, "n_marked": 2, "n_marked_ok": 1}
    assert counters["per_condition"]["benchmark"]["n_marked"] == 1
    assert counters["most"] == {"tactile_fallbacks": [["sponge", 18]], "no_contact_reads": [["sponge", 8]],
                                "made_up_geometry": [["sponge", 3]]}
    assert counters["marked"] == [["sponge", "stabilized", 1], ["sponge", "stabilized", 2],
                                  ["sponge", "benchmark", 1]]
    text = format_analysis(analyze(df, softness=SOFTNESS))
    assert ("stabilized: 9 fallback reads in 3 of 6 trials, 4 no-contact reads in 1; 2 trials decided on made-up "
            "geometry (1 of them ok)") in text
    assert "marked trials (object/condition/trial): sponge/stabilized/1, sponge/stabilized/2, sponge/benchmark/1" in text
    # a dataset collected before the counters says so instead of reporting zeros
    assert analyze(_dataset(), softness=SOFTNESS)["counters"] == {
        "recorded": False, "missing": ["x_tactile_fallbacks", "x_no_contact_reads", "x_made_up_geometry"]}
    # the evaluation reports the same block
    table = read_dataset(write_dataset(tmp_path / "d.parquet"))
    table["x_tactile_fallbacks"], table["x_no_contact_reads"] = 1.0, 0.0
    table["x_made_up_geometry"] = [1.0 if (o, t) == ("apple", 0) else 0.0 for o, t in zip(table["object"], table["trial"])]
    report = evaluate(table, curve_repeats=0, feature_sets=["all"])
    out = report.to_dict()["counters"]
    assert out["per_condition"]["benchmark"]["tactile_fallbacks"] == len(table) // 2
    assert out["marked"] == [["apple", "stabilized", 0], ["apple", "benchmark", 0]]
    assert "1 trials decided on made-up geometry (1 of them ok)" in report.to_text()
