"""`workbench ablate`: the config switches, and the four ablations end to end on a fast stand-in trial that cannot
decide their outcome."""

import dataclasses
import json
import zlib

import numpy as np
import pytest

from conftest import PLACEMENT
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
from workbench.protocol.features import FEATURE_COLUMNS
from workbench.protocol.results import TrialResult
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


#: (variant signature, object, seed) of every call of `neutral_trial`
CALLS: list[tuple[tuple, str, int]] = []


def _signature(condition, config):
    """What a variant changes, as the trial function receives it."""
    p, w = config.protocol, config.world
    return (condition, p.high_level, p.pinch, p.benchmark_theta_np, w.tactile.noise_counts,
            w.hand.encoder.noise_deg, config.operator.lateral_range_m)


def neutral_trial(object_key, condition, seed, *, config=None, record_series=False):
    """A stand-in that cannot decide the ablation's outcome: every variant's trials are drawn from the SAME
    distribution (each object a fixed feature mean, the same spread in every condition and config); only the
    draw's stream depends on the variant, so that each variant's collection differs from the others and a report
    that scored the wrong collection, or mixed placements, would show it. The placement depends on the seed only."""
    config = config or TrialConfig()
    signature = _signature(condition, config)
    CALLS.append((signature, object_key, seed))
    centre = np.random.default_rng(zlib.crc32(object_key.encode())).normal(0.0, 0.3, size=45)
    placement = np.random.default_rng(seed).uniform(-1, 1, size=6)
    rng = np.random.default_rng([seed, zlib.crc32(repr(signature).encode())])
    features = centre + 0.6 * rng.normal(size=45)
    ends = {p: float(k) for k, p in enumerate(("open", "place", "approach", "stabilize", "squeeze", "wrap"))}
    return TrialResult(object_key=object_key, condition=condition, seed=seed, status="ok",
                       features=dict(zip(FEATURE_COLUMNS, features.tolist())),
                       placement={c: float(v) * config.operator.lateral_range_m for c, v in zip(PLACEMENT, placement)},
                       phase_end_s=ends, extras={"alpha_stabilized_rad": 1.5 + 0.01 * rng.normal()})


@pytest.mark.slow
def test_ablate_scores_each_variant_on_its_own_collection_of_the_same_placements(tmp_path):
    from workbench.data.schema import read_dataset
    from workbench.learning.experiments import evaluate, mcnemar

    CALLS.clear()
    settings = AblationSettings(objects="apple,orange,tennis_ball", trials=8, workers=1,
                                taxel_noise_counts=(0.0, 10.0, 40.0), encoder_noise_deg=(0.0, 1.0),
                                feature_sets=("theta_grasp_init", "all"), classifier_sets=("all",))
    data = ablate(settings, out=tmp_path, progress=False, trial_fn=neutral_trial)
    assert list(data["layers"]) == list(LAYER_VARIANTS)
    layers = data["layers"]
    base = TrialConfig()
    # every variant's trials ran with what the variant changes, and nothing else
    expected = {_signature(condition, with_setting(base, "protocol", dataclasses.replace(base.protocol, **changes)))
                for condition, changes, _ in LAYER_VARIANTS.values()}
    expected |= {_signature("stabilized", with_setting(base, "world.tactile.noise_counts", level))
                 for level in settings.taxel_noise_counts}
    expected |= {_signature("stabilized", with_setting(base, ENCODER_NOISE_PATH, level))
                 for level in settings.encoder_noise_deg}
    expected.add(_signature("stabilized", with_setting(base, "operator.lateral_range_m", 0.003)))
    seen = {}
    for signature, obj, seed in CALLS:
        seen.setdefault(signature, set()).add((obj, seed))
    assert set(seen) == expected, set(seen) ^ expected
    # ... on the same placements (seeds), 3 objects x 8 trials each
    placements = set(map(frozenset, seen.values()))
    assert len(placements) == 1 and len(next(iter(placements))) == 24
    # each variant's accuracies are those of its own collection, scored as `evaluate` scores it; McNemar's pairs
    # are the variant's and the full stabilizer's out-of-fold predictions
    scored = {}
    for name, (condition, _, _) in LAYER_VARIANTS.items():
        df = read_dataset(tmp_path / "trials" / f"{name}.parquet")
        assert set(df["condition"]) == {condition} and len(df) == 24
        scored[name] = evaluate(df, seed=settings.seed, curve_repeats=0,
                                feature_sets=list(settings.feature_sets)).table_i[condition]
        for fs in settings.feature_sets:
            assert layers[name]["accuracy"][fs]["mean"] == scored[name][fs].mean, (name, fs)
    for name in LAYER_VARIANTS:
        if name != "full":
            assert layers[name]["mcnemar_vs_full_all"] == mcnemar(scored["full"]["all"], scored[name]["all"])
            assert layers[name]["mcnemar_vs_full_all"]["n"] == 24  # 3 objects x 8 trials, ok in both
    # the variants' collections differ (so the checks above could tell them apart) ...
    accuracies = {name: layers[name]["accuracy"]["all"]["mean"] for name in LAYER_VARIANTS}
    assert len({tuple(scored[n]["all"].y_pred) for n in LAYER_VARIANTS}) > 1
    taxel = data["noise"]["taxel"]["levels"]
    assert [r["level"] for r in taxel] == [0.0, 10.0, 40.0]
    for row in taxel:
        df = read_dataset(tmp_path / "trials" / f"noise_taxel_{row['level']:g}counts.parquet")
        cv = evaluate(df, seed=settings.seed, curve_repeats=0, feature_sets=["all"]).table_i["stabilized"]
        assert row["accuracy"]["all"]["mean"] == cv["all"].mean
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
    CALLS.clear()
    again = ablate(settings, out=tmp_path, progress=False, trial_fn=neutral_trial)
    assert CALLS == [] and again["layers"] == data["layers"]
    assert {name: again["layers"][name]["accuracy"]["all"]["mean"] for name in LAYER_VARIANTS} == accuracies
