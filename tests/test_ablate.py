"""`workbench ablate`: the config switches, and the four ablations end to end on a fast stand-in trial that cannot
decide their outcome."""

import dataclasses
import json
import zlib

from pathlib import Path

import numpy as np
import pytest

from conftest import PLACEMENT, config_leaves
from workbench.learning.ablate import (
    COVER_SPREADS_M,
    DEFAULT_GROUPS,
    ENCODER_NOISE_PATH,
    GROUPS,
    LAYER_VARIANTS,
    SINGLE_CHANGES,
    AblationSettings,
    ablate,
    cover_spread_changes,
    force_estimate_error,
    has_setting,
    parse_variants,
    planned_collections,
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
            w.hand.encoder.noise_deg, config.operator.lateral_range_m, p.reference_move_start,
            w.tactile.cover_spread_m)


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


# ------------------------------------------------------------------------------ the single-change experiments


def test_each_single_change_differs_from_the_base_in_the_one_setting_it_names():
    base = TrialConfig()
    before = config_leaves(base)
    changes = [*SINGLE_CHANGES.values(), *cover_spread_changes()]
    assert {c.name for c in changes} >= {"encoders_ideal", "taxels_ideal", "uninformed_operator", "move_at_contact",
                                         "cover_spread_1mm", "cover_spread_1.5mm", "cover_spread_3.5mm"}
    for change in changes:
        after = config_leaves(change.config(base))
        changed = {k for k in before if before[k] != after[k]}
        assert all(k == change.path or k.startswith(change.path + ".") for k in changed), (change.name, changed)
        if change.name != "cover_spread_2.5mm":  # the default spread: the full protocol itself
            assert changed, change.name
    # the leaf changes are exactly one setting; the two sensor ones exactly that sensor's imperfections
    assert {k for k in before if before[k] != config_leaves(SINGLE_CHANGES["encoders_ideal"].config(base))[k]} == {
        "world.hand.encoder.noise_deg", "world.hand.encoder.levels"}
    assert {k for k in before if before[k] != config_leaves(SINGLE_CHANGES["taxels_ideal"].config(base))[k]} == {
        f"world.tactile.{n}" for n in ("noise_counts", "baseline_offset_counts", "drift_counts_per_s",
                                       "gain_spread", "touch_threshold_counts")}
    assert [c.config(base).world.tactile.cover_spread_m for c in cover_spread_changes()] == list(COVER_SPREADS_M)
    # taken from the base given, not from the defaults
    noisy = with_setting(base, "world.hand.encoder.noise_deg", 1.0)
    assert SINGLE_CHANGES["taxels_ideal"].config(noisy).world.hand.encoder.noise_deg == 1.0


def test_variants_are_parsed_and_an_unknown_name_is_refused_by_name(capsys):
    from workbench.commands.cli import main

    assert parse_variants(None) == DEFAULT_GROUPS == AblationSettings().variants
    assert parse_variants("cover_spread, move_at_contact,cover_spread") == ("cover_spread", "move_at_contact")
    with pytest.raises(ConfigError, match=r"unknown 'encoders_exact'; expected a comma-separated list of layers, "
                                          r"noise, .*uninformed_operator, move_at_contact"):
        parse_variants("layers,encoders_exact")
    with pytest.raises(ConfigError, match="unknown 'nope'"):
        AblationSettings(variants=("layers", "nope"))
    assert main(["ablate", "--variants", "taxels_ideal,tau_fix", "--out", "never-written"]) == 2
    assert "unknown 'tau_fix'" in capsys.readouterr().err
    assert not (Path.cwd() / "never-written").exists()
    # the plan: each distinct collection once, `full` shared, the default spread being `full` itself
    plan = [name for name, _, _ in planned_collections(AblationSettings(variants=GROUPS[4:]), TrialConfig())]
    assert plan == ["full", "encoders_ideal", "taxels_ideal", "cover_spread_1mm", "cover_spread_1.5mm",
                    "cover_spread_3.5mm", "uninformed_operator", "move_at_contact"]


def test_the_force_estimate_error_over_the_pad_follows_the_cover_spread():
    from workbench.sim.taxels import TactileConfig

    errors = {v: force_estimate_error(dataclasses.replace(TactileConfig(), cover_spread_m=v)) for v in (0.001, 0.0025)}
    # the model's 2.5 mm: tests/test_tactile.py's 15 % bound over the same grid; the half-space 1 mm: far worse
    assert errors[0.0025]["n_points"] == 100 and errors[0.0025]["max_abs_error"] < 0.15
    assert errors[0.001]["max_abs_error"] > 2 * errors[0.0025]["max_abs_error"]
    assert errors[0.001]["ratio_min"] < errors[0.0025]["ratio_min"] <= 1.0 <= errors[0.0025]["ratio_max"]


def _committed_fingerprint(key):
    return json.loads((Path(__file__).parent / "data" / "same_results.json").read_text())[key]


def test_the_new_switches_at_their_defaults_leave_a_trial_bit_identical():
    """The committed fingerprint of tennis ball / stabilized / seed 1 was written before the switches existed."""
    from fingerprint import trial_fingerprint
    from workbench.protocol.trial import run_trial

    config = with_setting(with_setting(TrialConfig(), "operator.informed", True),
                          "protocol.reference_move_start", "release")
    assert trial_fingerprint(run_trial("tennis_ball", "stabilized", 1, config=config)) == \
        _committed_fingerprint("tennis_ball/stabilized/1")


@pytest.mark.slow
def test_the_new_switches_change_what_they_name():
    from fingerprint import trial_fingerprint
    from workbench.protocol.trial import run_trial
    from workbench.sim.env import HandEnv
    from workbench.sim.presentation import principal_pinch_axis

    base = TrialConfig()
    moved = run_trial("tennis_ball", "stabilized", 1, config=SINGLE_CHANGES["move_at_contact"].config(base))
    assert trial_fingerprint(moved)["row"] != _committed_fingerprint("tennis_ball/stabilized/1")["row"]
    # the uninformed operator pinches the gelatin box across its 28 mm (local y), not the catalog's 73 mm (x)
    poses = {}
    for informed in (True, False):
        config = with_setting(base, "operator.informed", informed)
        env = HandEnv(config.env)
        try:
            _, info = env.reset(object_key="gelatin_box", seed=1, observe=False)
            assert principal_pinch_axis(env.spec) == 1
            poses[informed] = info["presented_pose"]
        finally:
            env.close()
    assert not np.allclose(poses[True][1], poses[False][1])


@pytest.mark.slow
def test_single_change_variants_run_on_the_same_placements_with_their_one_change(tmp_path):
    from workbench.data.schema import read_dataset
    from workbench.learning.experiments import evaluate, mcnemar

    CALLS.clear()
    lines: list[str] = []
    settings = AblationSettings(objects="apple,orange,tennis_ball", trials=8, workers=1,
                                feature_sets=("theta_grasp_init", "all"), variants=("cover_spread", "move_at_contact"),
                                cover_spreads_m=(0.001, 0.0025))
    data = ablate(settings, out=tmp_path, progress=False, trial_fn=neutral_trial, echo=lines.append)
    # 3 collections (full, the 1 mm spread, the move at contact; the 2.5 mm spread is full) of 3 x 8 trials
    assert lines[0].startswith("expected run time: about ") and "72 trials left of 72" in lines[0]
    assert data["estimate"]["collections"] == ["full", "cover_spread_1mm", "move_at_contact"]
    assert set(data) >= {"single_changes", "estimate"} and not set(data) & {"layers", "noise", "classifiers",
                                                                             "placement"}
    spread, move = data["single_changes"]["cover_spread"]["rows"], data["single_changes"]["move_at_contact"]["rows"]
    assert [r["value"] for r in spread] == [0.001, 0.0025] and move[0]["value"] == "contact"
    assert spread[0]["force_estimate"]["max_abs_error"] > spread[1]["force_estimate"]["max_abs_error"]
    full = evaluate(read_dataset(tmp_path / "trials" / "full.parquet"), seed=0, curve_repeats=0,
                    feature_sets=["all"]).table_i["stabilized"]["all"]
    for row in (*spread, *move):
        path = tmp_path / "trials" / f"{'full' if row['name'] == 'cover_spread_2.5mm' else row['name']}.parquet"
        cv = evaluate(read_dataset(path), seed=0, curve_repeats=0, feature_sets=["all"]).table_i["stabilized"]["all"]
        assert row["accuracy"]["all"]["mean"] == cv.mean, row["name"]
        assert row["mcnemar_vs_full_all"] == mcnemar(full, cv)
    # every trial (the timed one included) ran with full's settings or one variant's, on the same 24 placements
    base = TrialConfig()
    expected = {_signature("stabilized", base)}
    expected.add(_signature("stabilized", with_setting(base, "protocol.reference_move_start", "contact")))
    seen = {}
    for signature, obj, seed in CALLS:
        seen.setdefault(signature, set()).add((obj, seed))
    expected.add(_signature("stabilized", with_setting(base, "world.tactile.cover_spread_m", 0.001)))
    assert set(seen) == expected, set(seen) ^ expected
    assert len(set(map(frozenset, seen.values()))) == 1
    text = format_ablation(data)
    assert "5. Single changes" in text and "cover_spread_1mm" in text and "force estimate / applied 2 N" in text
    assert data["single_changes"]["cover_spread"]["full"]["accuracy"]["all"]["mean"] == full.mean
    assert {p.name for p in write_ablation_plots(data, tmp_path / "plots")} == {"ablation_single_changes.png"}
    json.dumps(data, allow_nan=False)
    lines.clear()
    CALLS.clear()
    again = ablate(settings, out=tmp_path, progress=False, trial_fn=neutral_trial, echo=lines.append)
    assert CALLS == [] and "every trial of the 3 collections is collected" in lines[0]
    assert again["single_changes"] == data["single_changes"]


# ------------------------------------------------------------------------------ what hangs on a guess

#: (condition and every setting, object, seed) of every call of `leafwise_trial`
LEAF_CALLS: list[tuple[str, str, int]] = []


def _settings_key(condition, config):
    return condition + repr(sorted(config_leaves(config).items()))


def leafwise_trial(object_key, condition, seed, *, config=None, record_series=False):
    """`neutral_trial` with the draw's stream keyed on every setting, not on `_signature`'s few (a guess changes
    settings it does not hold, such as the tendon stiffness), so that each guess level's collection differs from
    full's; it records the settings every trial ran with. Every collection draws from the same distribution."""
    config = config or TrialConfig()
    key = _settings_key(condition, config)
    LEAF_CALLS.append((key, object_key, seed))
    centre = np.random.default_rng(zlib.crc32(object_key.encode())).normal(0.0, 0.3, size=45)
    placement = np.random.default_rng(seed).uniform(-1, 1, size=6)
    rng = np.random.default_rng([seed, zlib.crc32(key.encode())])
    features = centre + 0.6 * rng.normal(size=45)
    ends = {p: float(k) for k, p in enumerate(("open", "place", "approach", "stabilize", "squeeze", "wrap"))}
    return TrialResult(object_key=object_key, condition=condition, seed=seed, status="ok",
                       features=dict(zip(FEATURE_COLUMNS, features.tolist())),
                       placement={c: float(v) * 0.006 for c, v in zip(PLACEMENT, placement)},
                       phase_end_s=ends, extras={"alpha_stabilized_rad": 1.5 + 0.01 * rng.normal()})


def test_guess_variants_are_parsed_planned_once_and_an_unknown_guess_is_refused_by_name(capsys):
    from workbench.commands.cli import main
    from workbench.learning.ablate import GUESS_GROUP, GUESS_PREFIX, guess_changes
    from workbench.learning.ablate import _Collector
    from workbench.learning.guesses import GUESSES

    assert (GUESS_GROUP, GUESS_PREFIX) == ("guesses", "guess:")
    assert parse_variants("guesses, guess:tendon_stiffness") == ("guesses", "guess:tendon_stiffness")
    with pytest.raises(ConfigError, match=r"unknown guess 'guess:tendon_stifness'; expected guess:NAME with NAME "
                                          r"one of operator_spread, encoder_noise, tendon_stiffness"):
        parse_variants("layers,guess:tendon_stifness")
    with pytest.raises(ConfigError, match=r"unknown 'guess'; .*guesses, or guess:NAME"):
        parse_variants("guess")
    assert main(["ablate", "--variants", "guess:nope", "--out", "never-written"]) == 2
    assert "unknown guess 'guess:nope'" in capsys.readouterr().err
    assert not (Path.cwd() / "never-written").exists()
    base = TrialConfig()
    plan = planned_collections(AblationSettings(variants=("guesses",)), base)
    assert [name for name, _, _ in plan] == ["full"] + [f"guess_{n}_{level}" for n in GUESSES
                                                        for level in ("half", "double")]
    # with the noise and placement groups: each distinct collection once. Double the taxel noise is the sweep's
    # 2 counts, half the operator's spread the placement's narrow spread; one guess named again adds nothing
    settings = AblationSettings(variants=("noise", "placement", "guesses", "guess:cover_spread"))
    plan = planned_collections(settings, base)
    names = [name for name, _, _ in plan]
    keys = [_Collector.key(condition, config) for _, condition, config in plan]
    assert len(set(keys)) == len(keys) == 1 + 10 + 1 + 2 * len(GUESSES) - 2
    assert "noise_taxel_2counts" in names and "guess_taxel_noise_double" not in names
    assert "placement_narrow" in names and "guess_operator_spread_half" not in names
    assert {_Collector.key("stabilized", c.config(base)) for c in guess_changes()} <= set(keys)


@pytest.mark.slow
def test_guess_levels_run_on_the_same_placements_and_report_half_default_double(tmp_path):
    from workbench.core.formatting import percent_of
    from workbench.data.schema import read_dataset
    from workbench.learning.ablate import guess_changes
    from workbench.learning.experiments import evaluate, mcnemar
    from workbench.web.ablation_view import ablation_markdown, read_ablation

    LEAF_CALLS.clear()
    lines: list[str] = []
    settings = AblationSettings(objects="apple,orange,tennis_ball", trials=8, workers=1,
                                variants=("guess:tendon_stiffness", "guess:operator_spread", "encoders_ideal"))
    data = ablate(settings, out=tmp_path, progress=False, trial_fn=leafwise_trial, echo=lines.append)
    changes = [*guess_changes(["tendon_stiffness", "operator_spread"]), SINGLE_CHANGES["encoders_ideal"]]
    assert lines[0].startswith("expected run time: about ") and "144 trials left of 144" in lines[0]
    assert data["estimate"]["collections"] == ["full", *(c.name for c in changes)]
    # every trial (the timed one included) ran with full's settings or one level's, on the same 24 placements
    base = TrialConfig()
    seen = {}
    for key, obj, seed in LEAF_CALLS:
        seen.setdefault(key, set()).add((obj, seed))
    assert set(seen) == {_settings_key("stabilized", base)} | {_settings_key("stabilized", c.config(base))
                                                               for c in changes}
    assert len(set(map(frozenset, seen.values()))) == 1 and len(next(iter(seen.values()))) == 24
    # each level is scored on its own collection, McNemar against full's predictions
    full = evaluate(read_dataset(tmp_path / "trials" / "full.parquet"), seed=0, curve_repeats=0,
                    feature_sets=list(settings.feature_sets)).table_i["stabilized"]
    groups = data["single_changes"]
    tendon = groups["guess:tendon_stiffness"]
    assert [(r["level"], r["value"]) for r in tendon["rows"]] == [("half", 1.5), ("double", 6.0)]
    spread = groups["guess:operator_spread"]["rows"]
    assert spread[0]["value"]["lateral_range_m"] == 0.003 and spread[1]["value"]["yaw_range_deg"] == 30.0
    assert spread[0]["default"]["lateral_range_m"] == 0.006 and spread[0]["value"]["informed"] is True
    for row in (*tendon["rows"], *spread):
        cv = evaluate(read_dataset(tmp_path / "trials" / f"{row['name']}.parquet"), seed=0, curve_repeats=0,
                      feature_sets=list(settings.feature_sets)).table_i["stabilized"]
        for fs in settings.feature_sets:
            assert row["accuracy"][fs]["mean"] == cv[fs].mean, (row["name"], fs)
        assert row["mcnemar_vs_full_all"] == mcnemar(full["all"], cv["all"])
    assert [e["name"] for e in tendon["guesses"]] == ["tendon_stiffness"]
    assert groups["encoders_ideal"]["rows"][0]["value"] == {"noise_deg": 0.0, "levels": 0}
    assert "guesses" not in groups["encoders_ideal"]
    # the text: section 5 holds the single change, section 6 the guesses with their status, at half / default /
    # double, the default being full's row
    text = format_ablation(data)
    five, six = text.split("5. Single changes", 1)[1].split("6. What hangs on a guess", 1)
    assert "encoders_ideal" in five and "guess_" not in five
    assert "tendon_stiffness: the elastic tendons' stiffness, world.hand.tendon.stiffness_n_m_per_rad (stated " \
           "reason: no published stiffness found" in six
    assert "operator_spread: the operator's placement range" in six and "(none: no source" in six
    rows = {line.split()[0] + line.rstrip().rsplit("  ", 1)[-1]: line for line in six.splitlines()
            if line.startswith("    ") and not line.strip().startswith("note")}
    reported_full = tendon["full"]["accuracy"]
    assert reported_full["all"]["mean"] == full["all"].mean and reported_full["tau"]["mean"] == full["tau"].mean
    assert percent_of(reported_full["all"]) in rows["default3 N m/rad"]
    assert percent_of(reported_full["tau"]) in rows["default3 N m/rad"]
    assert percent_of(tendon["rows"][0]["accuracy"]["all"]) in rows["half1.5 N m/rad"]
    assert "half" + "lateral 3 mm, axial 3 mm, roll 10 deg, pitch 5 deg, yaw 7.5 deg" in rows
    assert "144 trials" in six.splitlines()[1] and "5 collections of 600 trials" in six
    # the web view's markdown, from the JSON as written
    (tmp_path / "ablation.json").write_text(json.dumps(data, allow_nan=False))
    markdown = ablation_markdown(read_ablation(tmp_path / "ablation.json"))
    assert "**5. Single changes**" in markdown and "**6. What hangs on a guess**" in markdown
    assert "| `tendon_stiffness` | stated reason | half | 1.5 N m/rad | 100 |" in markdown
    assert "|  |  | default | 3 N m/rad | 100 |" in markdown
    assert "- `operator_spread` (`operator`, none): the operator's placement range" in markdown
    assert {p.name for p in write_ablation_plots(data, tmp_path / "plots")} == {"ablation_single_changes.png"}
