"""`workbench ablate`: the config switches, and the four ablations end to end on a fast stand-in trial."""

import json

import pytest

from conftest import SEEN, stand_in_trial
from workbench.learning.ablate import (
    ENCODER_NOISE_PATH,
    LAYER_VARIANTS,
    AblationSettings,
    ablate,
    has_setting,
    with_setting,
)
from workbench.learning.ablation_report import format_ablation, write_ablation_plots
from workbench.core.errors import ConfigError
from workbench.protocol.trial import TrialConfig


def test_with_setting_replaces_a_nested_field_and_names_bad_paths():
    config = with_setting(TrialConfig(), "world.tactile.noise_counts", 5.0)
    assert config.world.tactile.noise_counts == 5.0 and TrialConfig().world.tactile.noise_counts == 1.0  # default untouched
    assert config.protocol == TrialConfig().protocol
    with pytest.raises(ConfigError, match=r"TactileConfig has no field 'noise'; fields: gain_counts_per_n"):
        with_setting(TrialConfig(), "world.tactile.noise", 1.0)
    with pytest.raises(ConfigError, match=r"noise_counts=99"):
        with_setting(TrialConfig(), "world.tactile.noise_counts", 99.0)  # the dataclass's own validation
    assert has_setting(TrialConfig(), "world.tactile.noise_counts")
    assert not has_setting(TrialConfig(), "world.tactile.nope")


def test_settings_are_validated():
    with pytest.raises(ConfigError, match=r"trials=3.*>= 4"):
        AblationSettings(trials=3)
    with pytest.raises(ConfigError, match=r"taxel_noise_counts.*starting at 0"):
        AblationSettings(taxel_noise_counts=(1.0, 2.0))
    quick = AblationSettings.quick()
    assert len(quick.taxel_noise_counts) >= 4 and len(quick.encoder_noise_deg) >= 4


@pytest.mark.slow
def test_ablate_runs_all_four_on_the_same_placements(tmp_path):
    SEEN.clear()
    settings = AblationSettings(objects="apple,orange,tennis_ball", trials=8, workers=1,
                                taxel_noise_counts=(0.0, 10.0, 40.0), encoder_noise_deg=(0.0, 1.0),
                                feature_sets=("theta_grasp_init", "all"), classifier_sets=("all",))
    data = ablate(settings, out=tmp_path, progress=False, trial_fn=stand_in_trial)
    assert list(data["layers"]) == list(LAYER_VARIANTS)
    layers = data["layers"]
    # the stand-in's benchmark and position pinch are three times noisier: they lose accuracy
    accuracy = {name: r["accuracy"]["theta_grasp_init"]["mean"] for name, r in layers.items()}
    assert accuracy["full"] > accuracy["gmm_off"] and accuracy["full"] > accuracy["position_pinch"]
    assert layers["gmm_off"]["mcnemar_vs_full_all"]["n"] == 24  # 3 objects x 8 trials, ok in both
    # every variant ran the same seeds (so the same placements); the narrow spread only with the narrow operator
    seeds = {}
    for obj, condition, seed, lateral in SEEN:
        seeds.setdefault(lateral, set()).add((obj, seed))
    assert set(seeds) == {0.006, 0.003}, set(seeds)
    assert seeds[0.006] == seeds[0.003], (len(seeds[0.006]), len(seeds[0.003]))
    assert len(seeds[0.006]) == 24
    taxel = data["noise"]["taxel"]["levels"]
    assert [r["level"] for r in taxel] == [0.0, 10.0, 40.0]
    assert taxel[0]["accuracy"]["theta_grasp_init"]["mean"] > taxel[-1]["accuracy"]["theta_grasp_init"]["mean"]
    if has_setting(TrialConfig(), ENCODER_NOISE_PATH):
        assert "encoder" in data["noise"]
    else:
        assert any(ENCODER_NOISE_PATH in w for w in data["warnings"])
    classifiers = data["classifiers"]["results"]
    assert set(classifiers) == {"kernel_rls", "svm_rbf", "random_forest", "knn", "logistic_regression"}
    for per_set in classifiers.values():
        assert 0.0 <= per_set["all"]["mean"] <= 1.0 and per_set["all"]["fit_time_s"] > 0
    placement = data["placement"]
    assert placement["narrow_operator"]["lateral_range_m"] == pytest.approx(0.003)
    assert set(placement["narrow_to_wide"]) == {"theta_grasp_init", "all"}
    text = format_ablation(data)
    for heading in ("1. Layers", "2. Sensor noise", "3. Classifiers", "4. Placement", "Provenance"):
        assert heading in text
    assert data["provenance"]["config"]["source"] == "given"  # the base config every variant starts from
    assert data["provenance"]["config"]["sha256"] in text
    json.dumps(data, allow_nan=False)  # JSON-able, no NaN
    names = {p.name for p in write_ablation_plots(data, tmp_path / "plots")}
    assert names == {"ablation_layers.png", "ablation_noise.png", "ablation_classifiers.png",
                     "ablation_placement.png"}
    # a second run resumes every collection from its parts: no trial runs again
    SEEN.clear()
    again = ablate(settings, out=tmp_path, progress=False, trial_fn=stand_in_trial)
    assert SEEN == [] and again["layers"] == data["layers"]
