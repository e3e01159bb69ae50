"""The experiments the paper could not run: `workbench ablate [--quick] [--out DIR] [--workers N]`
(`workbench.commands.ablate`).

Every variant is collected with `workbench.data.dataset.collect` on the same seeds, hence the same operator
placements (a trial's seed depends on the collection seed, the object and the trial index only), so variants
differ only in what is ablated. Collections land in `DIR/trials/<variant>.parquet` and are resumable.

1. Layers of the stabilizer (`layers`): `full` (the stabilized condition); `gmm_off` (the paper's benchmark);
   `benchmark_model_mean` (the benchmark with Theta_np at the stable-grasp model's mean, so that it differs from
   the stabilizer in alpha_o^r and in Theta_np's dependence on d only); `high_level_off` (fixed force set-points,
   no object-position control); `position_pinch` (the force loops replaced by a position-controlled pinch).
2. Sensor noise (`noise`): the stabilized condition with the taxel noise (`world.tactile.noise_counts`) and the
   encoder noise (`ENCODER_NOISE_PATH`) swept from 0; each level is a full collection.
3. Classifiers (`classifiers`): kernel RLS (the paper's), an RBF SVM, a random forest, k-NN and logistic
   regression, each behind a StandardScaler, on the same 4 folds of the `full` collection, with their fit times
   (wall clock, machine dependent). Hyper-parameters are chosen by an inner 3-fold grid search on the training
   folds only (kernel RLS by its own leave-out selection).
4. Placement generalisation (`placement`): the stabilized condition collected with a narrow operator spread
   (every range of `OperatorConfig` halved) and the default, wide one: 4-fold CV within each, and trained on
   the narrow trials of the training folds, tested on the wide trials of the test fold (so no trial index is on
   both sides).

5. Single-change experiments (`--variants`, issue 28): each changes exactly one setting of the base `TrialConfig`
   (`SINGLE_CHANGES`), stabilized, against `full` on the same placements: `encoders_ideal` (the encoders exact,
   the taxels as they are), `taxels_ideal` (every taxel imperfection off, the encoders as they are),
   `cover_spread` (the cover's spread swept over `COVER_SPREADS_M`, with the force estimate's error over the pad
   at each level, `force_estimate_error`: no trial), `uninformed_operator` (`OperatorConfig.informed` off) and
   `move_at_contact` (`ProtocolConfig.reference_move_start` "contact": protocol 8 without the move after release).
6. What hangs on a guess (`--variants guesses`, or `guess:NAME` for one; issue 28): every parameter without a
   measured source (`workbench.learning.guesses.GUESSES`) at half and double its default, each level a single
   change (`guess_changes`) against `full` on the same placements; the report's section 6 shows All, tau and
   Theta_grasp_init at half / default / double beside each parameter's source status.

`workbench ablate` runs groups 1-4 (`DEFAULT_GROUPS`) unless `--variants` names others (`GROUPS`); before it
starts it prints its expected run time (the trials it has left, one trial timed now:
`workbench.learning.replicate.expected_run_s`).

Variants (1), (2), (5) and (6) are scored by 4-fold CV of kernel RLS (`workbench.learning.experiments.evaluate`),
with McNemar's exact test against `full` on the trials ok in both (paired by object and trial index).

The report's text tables and plots are `workbench.learning.ablation_report`'s.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench.core.errors import ConfigError
from workbench.data.trial_function import TrialFunction
from workbench.learning.guesses import GUESSES, LEVELS, Guess, guess_table, parse_guess_names

#: Where the encoder noise lives in `TrialConfig` (the hall-effect encoder model's noise, deg). If the field is
#: missing from this version of the hand model, the encoder sweep is skipped with a warning.
ENCODER_NOISE_PATH = "world.hand.encoder.noise_deg"
TAXEL_NOISE_PATH = "world.tactile.noise_counts"
TAXEL_NOISE_COUNTS: tuple[float, ...] = (0.0, 2.0, 5.0, 10.0, 20.0)
ENCODER_NOISE_DEG: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0, 4.0)
#: Feature sets each variant is scored on.
SCORED_SETS: tuple[str, ...] = ("theta_grasp_init", "tau", "all")
CLASSIFIER_SETS: tuple[str, ...] = ("theta_all", "tau", "all")
#: Reliable objects spanning the softness classes and shapes, for `--quick`.
QUICK_OBJECTS: tuple[str, ...] = ("apple", "tennis_ball", "sponge", "golf_ball", "racquetball", "foam_brick")
QUICK_TRIALS = 8
TEXT_NAME = "ablation.txt"
JSON_NAME = "ablation.json"

#: name -> (condition, ProtocolConfig overrides, what it ablates)
LAYER_VARIANTS: dict[str, tuple[str, dict[str, Any], str]] = {
    "full": ("stabilized", {}, "the full stabilizer"),
    "gmm_off": ("benchmark", {}, "stable-grasp model off (the paper's benchmark)"),
    "benchmark_model_mean": ("benchmark", {"benchmark_theta_np": "model_mean"},
                             "benchmark with Theta_np at the model's mean"),
    "high_level_off": ("stabilized", {"high_level": False}, "object-position controller off (fixed set-points)"),
    "position_pinch": ("stabilized", {"pinch": "position"}, "force loops replaced by a position-controlled pinch"),
}


#: The cover spreads (m) the `cover_spread` variant sweeps: the half-space spread through the cover (1 mm), the
#: model's 2.5 mm (`TactileConfig.cover_spread_m`) and values between and above.
COVER_SPREADS_M: tuple[float, ...] = (0.0010, 0.0015, 0.0025, 0.0035)
COVER_SPREAD_PATH = "world.tactile.cover_spread_m"


@dataclasses.dataclass(frozen=True)
class SingleChange:
    """One single-change experiment: the stabilized condition with one setting of the base config changed.

    Attributes:
        name: the variant's name (its collection is `trials/<name>.parquet`).
        path: the dotted path of the one setting it changes (`with_setting`).
        value: the new value, from the base config's value at `path` (a function of it).
        what: what it changes, in words.
        size: the size it is meant to run at: "full" (the settings' objects and trials, 30 x 20 by default: the
            effect it measures is a few points); `--quick` or `--objects`/`--trials` run it smaller, and the
            report says at what size it ran.
    """

    name: str
    path: str
    value: Any
    what: str
    size: str = "full"

    def config(self, base: Any) -> Any:
        """The base config with this variant's one setting changed."""
        return with_setting(base, self.path, self.value(_get(base, self.path)))


#: The single-change experiments issue 28 lists, by `--variants` name; `cover_spread` is a sweep of
#: `COVER_SPREADS_M` (one `SingleChange` per level, `cover_spread_changes`).
SINGLE_CHANGES: dict[str, SingleChange] = {
    "encoders_ideal": SingleChange(
        "encoders_ideal", "world.hand.encoder", lambda encoder: encoder.exact(),
        "the encoders exact (no noise, no quantization), the taxels as they are"),
    "taxels_ideal": SingleChange(
        "taxels_ideal", "world.tactile", lambda tactile: tactile.noise_free(),
        "every taxel imperfection off (noise, offset, drift, gain spread, threshold), the encoders as they are"),
    "uninformed_operator": SingleChange(
        "uninformed_operator", "operator.informed", lambda _: False,
        "the operator does not know the object: principal-axis pinch, assumed friction, no weight or stiffness"),
    "move_at_contact": SingleChange(
        "move_at_contact", "protocol.reference_move_start", lambda _: "contact",
        "protocol 8 without the move after release: the references move from contact, the operator holding"),
}


@dataclasses.dataclass(frozen=True)
class GuessChange(SingleChange):
    """One level of a guessed parameter (`workbench.learning.guesses.Guess`): a single change.

    Attributes:
        guess: the guess's name.
        level: "half" or "double".
    """

    guess: str = ""
    level: str = ""


def guess_changes(names: Sequence[str] | None = None) -> list[GuessChange]:
    """The `guesses` group: each named guess (None: every one) at its half and double levels, in that order.

    Raises:
        ConfigError: a name that is not one of `GUESSES`.
    """
    def change(g: Guess, level: str) -> GuessChange:
        return GuessChange(f"guess_{g.name}_{level}", g.path, lambda value, g=g, level=level: g.scaled(value, level),
                           f"{g.label} x{g.factor(level):g} ({g.status})", guess=g.name, level=level)

    return [change(GUESSES[n], level) for n in parse_guess_names(names) for level in LEVELS]


def cover_spread_changes(spreads_m: Sequence[float] = COVER_SPREADS_M) -> list[SingleChange]:
    """The `cover_spread` sweep: one single change of `TactileConfig.cover_spread_m` per level."""
    return [SingleChange(f"cover_spread_{1000 * v:g}mm", COVER_SPREAD_PATH, (lambda _, v=float(v): v),
                         f"cover spread {1000 * v:g} mm") for v in spreads_m]


#: What `--variants` can name: the four ablations of the default run and the single changes; besides them
#: `GUESS_GROUP` (every guessed parameter at half and double) and `GUESS_PREFIX` + a name of `GUESSES` (one, e.g.
#: `guess:tendon_stiffness`).
DEFAULT_GROUPS: tuple[str, ...] = ("layers", "noise", "classifiers", "placement")
GROUPS: tuple[str, ...] = DEFAULT_GROUPS + ("encoders_ideal", "taxels_ideal", "cover_spread", "uninformed_operator",
                                            "move_at_contact")
GUESS_GROUP = "guesses"
GUESS_PREFIX = "guess:"


def parse_variants(text: str | None) -> tuple[str, ...]:
    """`--variants a,b,...` as group names (None or "": `DEFAULT_GROUPS`); `guess:NAME` names one guessed
    parameter (`GUESSES`).

    Raises:
        ConfigError: a name that is not one of `GROUPS` or `GUESS_GROUP`, or a `guess:` name that is not one of
            `GUESSES` (the message names it and lists what is expected).
    """
    if not text:
        return DEFAULT_GROUPS
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    guesses = [n for n in names if n.startswith(GUESS_PREFIX)]
    unknown = [n for n in names if n not in (*GROUPS, GUESS_GROUP) and n not in guesses]
    if unknown or not names:
        raise ConfigError(f"invalid --variants {text!r}: unknown {', '.join(map(repr, unknown)) or 'empty list'}; "
                          f"expected a comma-separated list of {', '.join(GROUPS)}, {GUESS_GROUP}, or "
                          f"{GUESS_PREFIX}NAME")
    bad = [n for n in guesses if n.removeprefix(GUESS_PREFIX) not in GUESSES]
    if bad:
        raise ConfigError(f"invalid --variants {text!r}: unknown guess {', '.join(map(repr, bad))}; expected "
                          f"{GUESS_PREFIX}NAME with NAME one of {', '.join(GUESSES)}")
    return names


def force_estimate_error(config: Any, *, force_n: float = 2.0) -> dict[str, Any]:
    """The taxel model's force estimate against the applied force over the pad: no trial.

    Each hard probe of `workbench.sim.taxel_response.PROBES` (a box face, a box edge, spheres of 30 and 75 mm)
    pushes `force_n` at the 5 x 5 grid of pad points of tests/test_tactile.py (x from -10.3 to -14.1 mm along
    the finger, -30 to 30 deg about it), noise-free; the ratio is `force_estimate_n` / `force_n`.

    Args:
        config: a `TactileConfig`.
        force_n: the push (N).

    Returns:
        {"force_n", "n_points", "ratio_min", "ratio_max", "max_abs_error" (max |ratio - 1|), "by_probe":
        {probe: {"ratio_min", "ratio_max"}}}.
    """
    from workbench.sim.taxel_response import PROBES, force_estimate_n, probe_counts

    ideal = config.noise_free()
    by_probe, ratios = {}, []
    for kind in PROBES:
        r = [float(force_estimate_n(probe_counts(kind, force_n, ideal, x, angle), ideal)) / force_n
             for x in (-0.0103, -0.0112, -0.0122, -0.0131, -0.0141) for angle in np.radians([-30, -15, 0, 15, 30])]
        by_probe[kind] = {"ratio_min": min(r), "ratio_max": max(r)}
        ratios += r
    return {"force_n": force_n, "n_points": len(ratios), "ratio_min": min(ratios), "ratio_max": max(ratios),
            "max_abs_error": max(abs(r - 1.0) for r in ratios), "by_probe": by_probe}


def with_setting(config: Any, path: str, value: Any) -> Any:
    """A copy of a (nested, frozen) config dataclass with the field at a dotted path replaced.

    Args:
        config: e.g. a `TrialConfig`.
        path: e.g. "world.tactile.noise_counts".
        value: the new value (validated by the dataclass's `__post_init__`).

    Raises:
        ConfigError: a path component names no field; the message lists the fields there.
    """
    head, _, rest = path.partition(".")
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        raise ConfigError(f"invalid setting path {path!r}: {type(config).__name__} is not a config dataclass")
    names = [f.name for f in dataclasses.fields(config)]
    if head not in names:
        raise ConfigError(f"invalid setting path {path!r}: {type(config).__name__} has no field {head!r}; "
                          f"fields: {', '.join(names)}")
    new = with_setting(getattr(config, head), rest, value) if rest else value
    return dataclasses.replace(config, **{head: new})


def has_setting(config: Any, path: str) -> bool:
    try:
        with_setting(config, path, _get(config, path))
    except (ConfigError, AttributeError):
        return False
    return True


def _get(config: Any, path: str) -> Any:
    for part in path.split("."):
        config = getattr(config, part)
    return config


@dataclasses.dataclass(frozen=True)
class AblationSettings:
    """What `ablate` runs.

    Attributes:
        objects: catalog selection ("all", "ycb" or keys).
        trials: trials per object and variant (>= 4: 4-fold CV).
        seed: the collection seed (placements) and the folds' seed.
        workers: worker processes per collection.
        taxel_noise_counts: taxel noise levels (counts), from 0.
        encoder_noise_deg: encoder noise levels (deg), from 0.
        narrow_factor: the narrow operator spread's ranges as a fraction of the default ones.
        feature_sets: the feature sets every variant is scored on (kernel RLS).
        classifier_sets: the feature sets the classifiers are compared on.
        variants: the groups to run (`GROUPS`; default `DEFAULT_GROUPS`, the four ablations).
        cover_spreads_m: the `cover_spread` variant's levels (m).
    """

    objects: str = "all"
    trials: int = 20
    seed: int = 0
    workers: int = 2
    taxel_noise_counts: tuple[float, ...] = TAXEL_NOISE_COUNTS
    encoder_noise_deg: tuple[float, ...] = ENCODER_NOISE_DEG
    narrow_factor: float = 0.5
    feature_sets: tuple[str, ...] = SCORED_SETS
    classifier_sets: tuple[str, ...] = CLASSIFIER_SETS
    variants: tuple[str, ...] = DEFAULT_GROUPS
    cover_spreads_m: tuple[float, ...] = COVER_SPREADS_M

    def __post_init__(self) -> None:
        parse_variants(",".join(self.variants) if self.variants else "-")
        if not self.cover_spreads_m or any(not 0 < v <= 0.01 for v in self.cover_spreads_m):
            raise ConfigError.out_of_range("cover_spreads_m", self.cover_spreads_m, "levels in (0, 0.01] m")
        if not (isinstance(self.trials, int) and self.trials >= 4):
            raise ConfigError.out_of_range("trials", self.trials, "an integer >= 4 (4-fold cross-validation)")
        if not (isinstance(self.workers, int) and self.workers >= 1):
            raise ConfigError.out_of_range("workers", self.workers, "an integer >= 1")
        for name in ("taxel_noise_counts", "encoder_noise_deg"):
            levels = getattr(self, name)
            if len(levels) < 2 or levels[0] != 0 or any(b <= a for a, b in zip(levels, levels[1:])):
                raise ConfigError.out_of_range(name, levels, "increasing levels starting at 0")
        if not 0 < self.narrow_factor < 1:
            raise ConfigError.out_of_range("narrow_factor", self.narrow_factor, "in (0, 1)")
        from workbench.protocol.features import FEATURE_SETS

        for name in ("feature_sets", "classifier_sets"):
            sets = getattr(self, name)
            if not sets or any(f not in FEATURE_SETS for f in sets):
                raise ConfigError.out_of_range(name, sets, f"a non-empty subset of {', '.join(FEATURE_SETS)}")

    @classmethod
    def quick(cls, **overrides: Any) -> "AblationSettings":
        """6 objects x 8 trials, 4 noise levels each: about 700 trials (measured in the README)."""
        base = dict(objects=",".join(QUICK_OBJECTS), trials=QUICK_TRIALS, taxel_noise_counts=(0.0, 5.0, 10.0, 20.0),
                    encoder_noise_deg=(0.0, 1.0, 2.0, 4.0))
        return cls(**{**base, **overrides})


class _Collector:
    """Collects each distinct (condition, config) once into `trials/<name>.parquet`."""

    def __init__(self, out: Path, settings: AblationSettings, progress: bool, trial_fn: TrialFunction | None = None):
        self.out, self.settings, self.progress, self.trial_fn = out, settings, progress, trial_fn
        self.done: dict[str, tuple[str, pd.DataFrame]] = {}
        self.wall_s: dict[str, float] = {}

    @staticmethod
    def key(condition: str, config: Any) -> str:
        """What makes two collections the same: the condition and every setting."""
        return f"{condition}:{dataclasses.asdict(config)!r}"

    def __call__(self, name: str, condition: str, config: Any) -> pd.DataFrame:
        from workbench.data.dataset import collect

        key = self.key(condition, config)
        if key in self.done:
            return self.done[key][1]
        t0 = time.perf_counter()
        df = collect(objects=self.settings.objects, trials=self.settings.trials, conditions=condition,
                     out=self.out / "trials" / f"{name}.parquet", workers=self.settings.workers,
                     seed=self.settings.seed, config=config, progress=self.progress, trial_fn=self.trial_fn)
        self.wall_s[name] = time.perf_counter() - t0
        self.done[key] = (name, df)
        return df


def _score(df: pd.DataFrame, condition: str, seed: int, sets: Sequence[str] = SCORED_SETS) -> dict[str, Any]:
    """Kernel RLS, 4-fold CV per feature set; empty when fewer than 2 objects have 4 ok trials (a variant that
    fails most trials has no accuracy, its ok rate says why)."""
    from workbench.core.errors import DatasetError
    from workbench.learning.experiments import evaluate

    try:
        report = evaluate(df, seed=seed, curve_repeats=0, feature_sets=list(sets))
    except DatasetError:
        return {}
    return report.table_i.get(condition, {})


def _variant_row(df: pd.DataFrame, condition: str, cv: Mapping[str, Any], reference: Mapping[str, Any] | None):
    from workbench.learning.experiments import mcnemar

    ok = df[df["status"] == "ok"]
    if "x_alpha_stabilized_rad" in ok.columns:
        alpha = ok.groupby("object", observed=True)["x_alpha_stabilized_rad"].std(ddof=1).dropna()
    else:
        alpha = pd.Series(dtype=float)
    row: dict[str, Any] = {
        "condition": condition,
        "n_trials": int(len(df)),
        "ok_rate": float(len(ok) / len(df)) if len(df) else float("nan"),
        "alpha_std_median_rad": float(alpha.median()) if len(alpha) else float("nan"),
        "accuracy": {name: {"mean": r.mean, "std": r.std, "n_objects": len(r.labels), "n_trials": int(r.y_true.size)}
                     for name, r in cv.items()},
    }
    if reference is not None and "all" in cv and "all" in reference:
        row["mcnemar_vs_full_all"] = mcnemar(reference["all"], cv["all"])
    return row


def run_layers(collector: _Collector, settings: AblationSettings, base: Any) -> dict[str, Any]:
    """Ablation (1): the stabilizer's layers, on the same placements."""
    rows: dict[str, Any] = {}
    reference = None
    for name, (condition, overrides, what) in LAYER_VARIANTS.items():
        config = dataclasses.replace(base, protocol=dataclasses.replace(base.protocol, **overrides))
        df = collector(name, condition, config)
        cv = _score(df, condition, settings.seed, settings.feature_sets)
        if name == "full":
            reference = cv
        rows[name] = {"what": what, **_variant_row(df, condition, cv, None if name == "full" else reference)}
    return rows


def run_noise(collector: _Collector, settings: AblationSettings, base: Any, warnings: list[str]) -> dict[str, Any]:
    """Ablation (2): taxel and encoder noise sweeps, stabilized condition."""
    out: dict[str, Any] = {}
    full = _score(collector("full", "stabilized", base), "stabilized", settings.seed, settings.feature_sets)
    for sweep, path, levels, unit in (("taxel", TAXEL_NOISE_PATH, settings.taxel_noise_counts, "counts"),
                                      ("encoder", ENCODER_NOISE_PATH, settings.encoder_noise_deg, "deg")):
        if not has_setting(base, path):
            warnings.append(f"{sweep} noise sweep skipped: TrialConfig has no setting {path!r} "
                            f"(workbench.learning.ablate.{sweep.upper()}_NOISE_PATH)")
            continue
        rows = []
        for level in levels:
            name = f"noise_{sweep}_{level:g}{unit}"
            df = collector(name, "stabilized", with_setting(base, path, float(level)))
            cv = _score(df, "stabilized", settings.seed, settings.feature_sets)
            rows.append({"level": float(level), **_variant_row(df, "stabilized", cv, full)})
        out[sweep] = {"path": path, "unit": unit, "default": float(_get(base, path)), "levels": rows}
    return out


def _classifiers(seed: int) -> dict[str, tuple[Any, dict[str, list]]]:
    """name -> (estimator, inner grid), every one behind a StandardScaler."""
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.svm import SVC

    from workbench.learning.krls import KernelRLSClassifier

    return {
        "kernel_rls": (KernelRLSClassifier(random_state=seed), {}),
        "svm_rbf": (SVC(kernel="rbf"), {"clf__C": [1.0, 10.0, 100.0]}),
        "random_forest": (RandomForestClassifier(n_estimators=200, random_state=seed), {}),
        "knn": (KNeighborsClassifier(), {"clf__n_neighbors": [1, 3, 5]}),
        "logistic_regression": (LogisticRegression(max_iter=5000), {"clf__C": [0.1, 1.0, 10.0]}),
    }


def run_classifiers(df: pd.DataFrame, settings: AblationSettings) -> dict[str, Any]:
    """Ablation (3): classifiers on the same folds of the full (stabilized) collection."""
    from sklearn.base import clone
    from sklearn.model_selection import GridSearchCV, StratifiedKFold
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from threadpoolctl import threadpool_limits

    from workbench.protocol.features import feature_matrix

    ok = df[df["status"] == "ok"]
    counts = ok["object"].value_counts()
    ok = ok[ok["object"].isin(list(counts.index[counts >= 4]))].sort_values(["object", "trial"])
    labels = sorted(ok["object"].unique())
    y = ok["object"].map({o: i for i, o in enumerate(labels)}).to_numpy(int)
    folds = list(StratifiedKFold(4, shuffle=True, random_state=settings.seed).split(np.zeros((y.size, 1)), y))
    out: dict[str, Any] = {"n_objects": len(labels), "n_trials": int(y.size), "results": {}}
    for name, (estimator, grid) in _classifiers(settings.seed).items():
        per_set = {}
        for fs in settings.classifier_sets:
            X = feature_matrix(ok, fs)
            accs, fit_s = [], []
            for train, test in folds:
                model = Pipeline([("scale", StandardScaler()), ("clf", clone(estimator))])
                inner = int(min(3, np.bincount(y[train]).min()))
                # k-NN's k cannot exceed an inner training fold (tiny --objects/--trials settings)
                fold_size = (len(train) * (inner - 1)) // max(inner, 1)
                grid_here = {k: [v for v in vals if k != "clf__n_neighbors" or v <= fold_size]
                             for k, vals in grid.items()}
                if grid_here and inner >= 2 and all(grid_here.values()):
                    model = GridSearchCV(model, grid_here, cv=StratifiedKFold(inner, shuffle=True,
                                                                              random_state=settings.seed))
                t0 = time.perf_counter()
                with threadpool_limits(limits=1, user_api="blas"):
                    model.fit(X[train], y[train])
                fit_s.append(time.perf_counter() - t0)
                accs.append(float(np.mean(model.predict(X[test]) == y[test])))
            per_set[fs] = {"mean": float(np.mean(accs)), "std": float(np.std(accs, ddof=1)), "folds": accs,
                           "fit_time_s": float(np.mean(fit_s))}
        out["results"][name] = per_set
    return out


def _narrow_config(base: Any, factor: float) -> Any:
    """The base config with every range of the operator's spread times `factor`."""
    op = base.operator
    return dataclasses.replace(base, operator=dataclasses.replace(
        op, lateral_range_m=factor * op.lateral_range_m, axial_range_m=factor * op.axial_range_m,
        roll_range_deg=factor * op.roll_range_deg, pitch_range_deg=factor * op.pitch_range_deg,
        yaw_range_deg=factor * op.yaw_range_deg))


def _single_changes(group: str, settings: AblationSettings) -> list[SingleChange]:
    if group == "cover_spread":
        return cover_spread_changes(settings.cover_spreads_m)
    if group == GUESS_GROUP:
        return list(guess_changes())
    if group.startswith(GUESS_PREFIX):
        return list(guess_changes([group.removeprefix(GUESS_PREFIX)]))
    return [SINGLE_CHANGES[group]]


def _plain(value: Any) -> Any:
    """A setting's value as the report holds it: a config dataclass as its fields (JSON has no dataclasses)."""
    return dataclasses.asdict(value) if dataclasses.is_dataclass(value) and not isinstance(value, type) else value


def planned_collections(settings: AblationSettings, base: Any) -> list[tuple[str, str, Any]]:
    """Every collection the selected groups run, as (name, condition, config), each once (the order they run)."""
    plan: list[tuple[str, str, Any]] = []
    for group in settings.variants:
        if group == "layers":
            plan += [(name, condition, dataclasses.replace(base, protocol=dataclasses.replace(base.protocol, **ov)))
                     for name, (condition, ov, _) in LAYER_VARIANTS.items()]
        elif group == "noise":
            plan.append(("full", "stabilized", base))
            for sweep, path, levels, unit in (("taxel", TAXEL_NOISE_PATH, settings.taxel_noise_counts, "counts"),
                                              ("encoder", ENCODER_NOISE_PATH, settings.encoder_noise_deg, "deg")):
                if has_setting(base, path):
                    plan += [(f"noise_{sweep}_{level:g}{unit}", "stabilized", with_setting(base, path, float(level)))
                             for level in levels]
        elif group == "classifiers":
            plan.append(("full", "stabilized", base))
        elif group == "placement":
            plan += [("full", "stabilized", base),
                     ("placement_narrow", "stabilized", _narrow_config(base, settings.narrow_factor))]
        else:
            plan.append(("full", "stabilized", base))
            plan += [(c.name, "stabilized", c.config(base)) for c in _single_changes(group, settings)]
    seen, out = set(), []
    for name, condition, config in plan:
        key = _Collector.key(condition, config)
        if key not in seen:
            seen.add(key)
            out.append((name, condition, config))
    return out


def run_single_change(collector: _Collector, settings: AblationSettings, base: Any, group: str) -> dict[str, Any]:
    """Ablation (5): one single-change experiment (or the cover spread's sweep), stabilized, against `full`;
    (6): a guess group (`guesses`, `guess:NAME`), whose rows carry their `guess` and `level` and whose result
    also holds the table of its guesses (`workbench.learning.guesses.guess_table` of the base config)."""
    full_df = collector("full", "stabilized", base)
    full = _score(full_df, "stabilized", settings.seed, settings.feature_sets)
    rows = []
    for change in _single_changes(group, settings):
        config = change.config(base)
        df = collector(change.name, "stabilized", config)
        cv = _score(df, "stabilized", settings.seed, settings.feature_sets)
        row = {"name": change.name, "path": change.path, "value": _plain(_get(config, change.path)),
               "default": _plain(_get(base, change.path)), "what": change.what, "size": change.size,
               **_variant_row(df, "stabilized", cv, full)}
        if group == "cover_spread":
            row["force_estimate"] = force_estimate_error(_get(config, "world.tactile"))
        if isinstance(change, GuessChange):
            row.update(guess=change.guess, level=change.level)
        rows.append(row)
    result = {"full": _variant_row(full_df, "stabilized", full, None), "rows": rows}
    guessed = list(dict.fromkeys(r["guess"] for r in rows if "guess" in r))
    if guessed:
        result["guesses"] = guess_table(base, guessed)
    return result


def run_placement(collector: _Collector, settings: AblationSettings, base: Any) -> dict[str, Any]:
    """Ablation (4): trained on a narrow operator spread, tested on the wide (default) one."""
    from sklearn.model_selection import StratifiedKFold

    from workbench.learning.crossval import fit_predict
    from workbench.protocol.features import feature_matrix

    op, narrow_config = base.operator, _narrow_config(base, settings.narrow_factor)
    narrow_op = narrow_config.operator
    wide = collector("full", "stabilized", base)
    narrow = collector("placement_narrow", "stabilized", narrow_config)
    out: dict[str, Any] = {"narrow_operator": dataclasses.asdict(narrow_op), "wide_operator": dataclasses.asdict(op)}
    for name, df in (("narrow_cv", narrow), ("wide_cv", wide)):
        cv = _score(df, "stabilized", settings.seed, settings.feature_sets)
        out[name] = {fs: {"mean": r.mean, "std": r.std, "n_objects": len(r.labels)} for fs, r in cv.items()}
    # narrow -> wide on the wide collection's folds: test on wide trials of fold k, train on narrow trials of the
    # other folds' (object, trial) indices
    w = wide[wide["status"] == "ok"]
    n = narrow[narrow["status"] == "ok"]
    # objects with enough ok wide trials for 4 folds, and ok narrow trials to train on
    wide_counts = w["object"].value_counts()
    both = sorted(set(wide_counts.index[wide_counts >= 4]) & set(n["object"]))
    w = w[w["object"].isin(both)].sort_values(["object", "trial"]).reset_index(drop=True)
    index = {o: i for i, o in enumerate(both)}
    y_w = w["object"].map(index).to_numpy(int)
    if len(both) < 2:
        out["narrow_to_wide"] = None
        return out
    folds = list(StratifiedKFold(4, shuffle=True, random_state=settings.seed).split(np.zeros((y_w.size, 1)), y_w))
    transfer = {}
    for fs in settings.feature_sets:
        accs = []
        for _, test in folds:
            held = set(zip(w.loc[test, "object"], w.loc[test, "trial"]))
            keep = np.array([(o, t) not in held for o, t in zip(n["object"], n["trial"])], dtype=bool)
            train = n[keep & n["object"].isin(both).to_numpy()]
            pred, _, _ = fit_predict(feature_matrix(train, fs), train["object"].map(index).to_numpy(int),
                                      feature_matrix(w.loc[test], fs), settings.seed)
            accs.append(float(np.mean(pred == y_w[test])))
        transfer[fs] = {"mean": float(np.mean(accs)), "std": float(np.std(accs, ddof=1)), "folds": accs,
                        "n_objects": len(both)}
    out["narrow_to_wide"] = transfer
    return out


def estimate(settings: AblationSettings, out: Path, base: Any, trial_fn: TrialFunction | None,
             echo: Callable[[str], None]) -> dict[str, Any]:
    """The trials the run has left and its expected run time, printed before it starts
    (`workbench.learning.replicate.expected_run_s`: one trial timed now); no trial is timed when none is left."""
    from workbench.data.parts import completed_trials
    from workbench.learning.replicate import duration_text, expected_run_s
    from workbench.core.seeds import trial_seed
    from workbench.objects.catalog import open_catalog

    keys = [spec.key for spec in open_catalog(base.catalog).select(settings.objects)]
    plan = planned_collections(settings, base)
    per_collection = len(keys) * settings.trials
    left = sum(max(0, per_collection - completed_trials(out / "trials" / f"{name}.parquet")) for name, _, _ in plan)
    result = {"collections": [name for name, _, _ in plan], "trials_total": per_collection * len(plan),
              "trials_left": left, "per_trial_s": None, "trials_s": 0.0, "workers": settings.workers}
    if left:
        per_trial, trials_s = expected_run_s(trial_fn, keys[0], trial_seed(settings.seed, keys[0], 0), config=base,
                                             trials_left=left, workers=settings.workers)
        result.update(per_trial_s=per_trial, trials_s=trials_s)
        echo(f"expected run time: about {duration_text(trials_s)} for the {left} trials left of "
             f"{result['trials_total']} ({len(plan)} collections of {len(keys)} objects x {settings.trials} trials; "
             f"{per_trial:.2f} s per trial, one measured now, warm, on {settings.workers} workers)")
    else:
        echo(f"expected run time: every trial of the {len(plan)} collections is collected; scoring only")
    return result


def ablate(settings: AblationSettings, *, out: str | os.PathLike, base_config: Any = None,
           progress: bool = True, trial_fn: TrialFunction | None = None,
           echo: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the selected ablations (module docstring; `settings.variants`) and return their JSON-able report.

    Args:
        settings: objects, trials, seeds, workers, noise levels, the groups to run.
        out: directory for the collections (`trials/`); created.
        base_config: the `TrialConfig` every variant starts from (None: the default).
        progress: progress bars of the collections on stderr.
        trial_fn: the trial function (None: `workbench.protocol.trial.run_trial`; tests pass a stand-in).
        echo: where the expected run time goes (None: stdout).

    Returns:
        {"settings", "layers", "noise", "classifiers", "placement" (each present when its group ran),
        "single_changes" (group -> `run_single_change`, when one ran), "estimate", "warnings",
        "collection_wall_s", "total_wall_s", "provenance" (`workbench.learning.provenance.report_provenance` of
        the base config)}.
    """
    from workbench.core.atomic import jsonable
    from workbench.learning.provenance import report_provenance
    from workbench.protocol.trial import TrialConfig

    base = TrialConfig() if base_config is None else base_config
    provenance = report_provenance(config=base)
    out = Path(out)
    echo = echo or (lambda line: print(line, flush=True))
    expected = estimate(settings, out, base, trial_fn, echo)
    collector = _Collector(out, settings, progress, trial_fn)
    warnings: list[str] = []
    t0 = time.perf_counter()
    data: dict[str, Any] = {"settings": dataclasses.asdict(settings)}
    single: dict[str, Any] = {}
    for group in settings.variants:
        if group == "layers":
            data["layers"] = run_layers(collector, settings, base)
        elif group == "noise":
            data["noise"] = run_noise(collector, settings, base, warnings)
        elif group == "classifiers":
            data["classifiers"] = run_classifiers(collector("full", "stabilized", base), settings)
        elif group == "placement":
            data["placement"] = run_placement(collector, settings, base)
        else:
            single[group] = run_single_change(collector, settings, base, group)
    if single:
        data["single_changes"] = single
    return jsonable({
        **data, "estimate": expected, "warnings": warnings, "collection_wall_s": dict(collector.wall_s),
        "total_wall_s": time.perf_counter() - t0, "provenance": provenance,
    })
