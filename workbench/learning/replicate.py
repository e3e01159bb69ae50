"""The paper's comparison over independent collections: `workbench replicate`.

    workbench replicate [--collections K] [--objects ...] [--trials N] [--workers N] [--seed-base S] --out DIR

K collections (seeds S, S + 1, ..., S + K - 1: disjoint seed streams, none a development seed
(`workbench.core.seeds.DEVELOPMENT_SEEDS`), none in the stable-grasp demonstrations' domain), each collected and
evaluated as `workbench reproduce` does (`DIR/seed-<s>/dataset.parquet` and `report.json`), then summarized with
the collection as the unit:

- `summary/<condition>/<feature set>`: the mean over the collections of Table I's accuracy and its 95 % t
  interval (`mean_ci95`); `ycb_only/<condition>/<feature set>` the same for Table II (the YCB objects alone), when
  every collection holds them;
- `difference/<feature set>`: stabilized minus benchmark, mean, 95 % t interval and the paired t-test's p across
  collections (`paired_t`), beside each collection's corrected resampled t-test (Nadeau and Bengio 2003,
  `corrected_resampled_t`) over `cv_repeats` repeated 4-fold splits within it;
- `paper_confusions` summed over the collections (`workbench.learning.paper_confusions`), `provenance`.

It resumes like `collect`: a collection's finished trials are kept, a finished collection's report is read back
(its settings checked), and the settings of the replicate itself are checked against `DIR/replicate.manifest.json`
(the git commit is recorded, never checked). docs/howto/replicate.md explains the statistics.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats

from workbench.core.atomic import jsonable, write_json, write_text_atomic
from workbench.core.errors import ConfigError
from workbench.core.seeds import REPLICATE_SEED_BASE, check_int_at_least, check_seed, development_uses, trial_seed
from workbench.protocol.features import FEATURE_SET_LABELS, FEATURE_SETS
from workbench.protocol.results import CONDITIONS

__all__ = ["JSON_NAME", "MANIFEST_NAME", "ReplicateSettings", "TEXT_NAME", "corrected_resampled_t", "format_replicate",
           "mean_ci95", "paired_t", "replicate", "repeated_cv_differences"]

JSON_NAME = "replicate.json"
TEXT_NAME = "replicate.txt"
MANIFEST_NAME = "replicate.manifest.json"
#: The settings a resume checks (the manifest's other entries are recorded only).
CHECKED = ("objects", "trials", "seed_base", "cv_repeats", "curve_repeats", "trial_fn", "config_sha256")


@dataclass(frozen=True)
class ReplicateSettings:
    """What `replicate` runs.

    Attributes:
        collections: independent collections K (>= 2: the collection is the unit of the statistics).
        objects: catalog selection ("all", "ycb", "extra" or keys).
        trials: trials per object and condition (>= 4: 4-fold cross-validation).
        seed_base: the first collection's seed; collection k has seed_base + k.
        workers: worker processes of the collections and the fits (None: all cores).
        cv_repeats: repeated 4-fold splits per collection for the corrected resampled t-test (>= 5; the first is
            the evaluation's own split).
        curve_repeats: the evaluation's learning-curve repeats (reproduce's 10; 0: no curve).
    """

    collections: int = 5
    objects: str = "all"
    trials: int = 20
    seed_base: int = REPLICATE_SEED_BASE
    workers: int | None = None
    cv_repeats: int = 5
    curve_repeats: int = 10

    def __post_init__(self) -> None:
        if isinstance(self.collections, bool) or not isinstance(self.collections, int) or self.collections < 2:
            raise ConfigError.out_of_range("collections", self.collections,
                                           "an integer >= 2 (the statistics take the collection as their unit)")
        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or self.trials < 4:
            raise ConfigError.out_of_range("trials", self.trials, "an integer >= 4 (4-fold cross-validation)")
        check_seed(self.seed_base, "seed_base")
        check_seed(self.seed_base + self.collections - 1, "seed_base + collections - 1")
        used = development_uses(self.seeds)
        if used:
            seed, why = used[0]
            raise ConfigError(
                f"invalid setting seed_base={self.seed_base}: collection seeds {self.seeds.start}.."
                f"{self.seeds.stop - 1} include development seed {seed} ({why}); a replicate draws only held-out "
                f"seeds: expected a base whose {self.collections} seeds avoid workbench.core.seeds.DEVELOPMENT_SEEDS "
                f"(default {REPLICATE_SEED_BASE})")
        if isinstance(self.cv_repeats, bool) or not isinstance(self.cv_repeats, int) or self.cv_repeats < 5:
            raise ConfigError.out_of_range("cv_repeats", self.cv_repeats, "an integer >= 5")
        check_int_at_least("curve_repeats", self.curve_repeats)
        if self.workers is not None:
            check_int_at_least("workers", self.workers, 1)

    @property
    def seeds(self) -> range:
        """The collections' seeds."""
        return range(self.seed_base, self.seed_base + self.collections)


# ------------------------------------------------------------------------------------------------ statistics


def mean_ci95(values: Sequence[float]) -> dict[str, Any]:
    """Mean and 95 % t interval over independent units (the collections).

    Args:
        values: one value per unit, n >= 2.

    Returns:
        {"mean", "ci95": [low, high] (mean -/+ t_{0.975, n-1} s / sqrt(n), s the sample std), "std", "n", "values"}.
    """
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        raise ValueError(f"mean_ci95 needs at least 2 values; got {x.size}")
    m, s = float(x.mean()), float(x.std(ddof=1))
    half = float(scipy.stats.t.ppf(0.975, x.size - 1)) * s / math.sqrt(x.size)
    return {"mean": m, "ci95": [m - half, m + half], "std": s, "n": int(x.size), "values": x.tolist()}


def paired_t(a: Sequence[float], b: Sequence[float]) -> dict[str, Any]:
    """Paired t-test of a - b across units (scipy's `ttest_rel`); p None when every difference is equal."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if d.size < 2:
        raise ValueError(f"paired_t needs at least 2 pairs; got {d.size}")
    if np.ptp(d) == 0:
        return {"t": None, "p": None, "df": int(d.size - 1)}
    r = scipy.stats.ttest_rel(a, b)
    return {"t": float(r.statistic), "p": float(r.pvalue), "df": int(d.size - 1)}


def corrected_resampled_t(differences: Sequence[float], test_train_ratio: float) -> dict[str, Any]:
    """Nadeau and Bengio's (2003) corrected resampled t-test of J differences measured on resampled splits.

    The splits share training trials, so the differences are correlated and the naive variance s^2 / J is too
    small; the correction replaces 1 / J by 1 / J + n_test / n_train:

        t = mean(d) / sqrt((1 / J + n_test / n_train) s^2),  J - 1 degrees of freedom, two-sided p.

    Args:
        differences: one difference per split (accuracy stabilized minus benchmark), shape (J,), J >= 2.
        test_train_ratio: n_test / n_train of a split (4-fold: 1/3).

    Returns:
        {"mean", "t", "p", "df", "n_splits"}; t and p None when the differences have no variance.
    """
    d = np.asarray(differences, dtype=float)
    if d.size < 2:
        raise ValueError(f"corrected_resampled_t needs at least 2 splits; got {d.size}")
    m, var = float(d.mean()), float(d.var(ddof=1))
    if np.ptp(d) == 0:
        return {"mean": m, "t": None, "p": None, "df": int(d.size - 1), "n_splits": int(d.size)}
    t = m / math.sqrt((1.0 / d.size + test_train_ratio) * var)
    p = float(2.0 * scipy.stats.t.sf(abs(t), d.size - 1))
    return {"mean": m, "t": t, "p": p, "df": int(d.size - 1), "n_splits": int(d.size)}


def split_seed(seed: int, repeat: int) -> int:
    """The split seed of repeat `repeat` of a collection seeded `seed` (repeat 0: `seed`, the evaluation's split)."""
    if repeat == 0:
        return seed
    return int(np.random.SeedSequence([seed, 0x5EED, repeat]).generate_state(1, dtype=np.uint32)[0])


def repeated_cv_differences(df, *, seed: int, repeats: int, n_jobs: int = 1,
                            first: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
    """Fold accuracies of both conditions over repeated stratified 4-fold splits, and their differences.

    Args:
        df: a collection's dataset (both conditions).
        seed: the collection's seed; repeat r splits with `split_seed(seed, r)`.
        repeats: the repeats R (>= 2).
        n_jobs: joblib workers for the fits.
        first: the evaluation's Table I (condition -> feature set -> CrossValidationResult) for repeat 0, which
            is the same split (None: computed here).

    Returns:
        feature set -> {"stabilized": [R * 4 fold accuracies], "benchmark": [...], "differences": [...],
        "test_train_ratio", and the `corrected_resampled_t` entries}.
    """
    from workbench.core.errors import DatasetError
    from workbench.data.schema import IDENTITY_STRING_COLUMNS
    from workbench.learning.crossval import EvaluationSettings, cross_validate, prepare_conditions

    df = df.assign(**{c: df[c].astype(object) for c in IDENTITY_STRING_COLUMNS})
    folds: dict[str, dict[str, list[float]]] = {n: {c: [] for c in CONDITIONS} for n in FEATURE_SETS}
    for r in range(repeats):
        settings = EvaluationSettings(seed=split_seed(seed, r), n_jobs=n_jobs, curve_repeats=0)
        if r == 0 and first is not None:
            table = first
        else:
            _, _, data, _, _ = prepare_conditions(df, settings)
            if set(data) != set(CONDITIONS):
                raise DatasetError(f"collection seed {seed}: both conditions need 2 objects with at least 4 ok "
                                   f"trials; evaluated: {', '.join(data) or 'none'}")
            table = {c: cross_validate(d, FEATURE_SETS, objects=None, settings=settings) for c, d in data.items()}
        for name in FEATURE_SETS:
            for c in CONDITIONS:
                folds[name][c] += table[c][name].fold_accuracies.tolist()
    out = {}
    ratio = 1.0 / (EvaluationSettings().n_folds - 1)
    for name in FEATURE_SETS:
        d = np.array(folds[name]["stabilized"]) - np.array(folds[name]["benchmark"])
        out[name] = {"stabilized": folds[name]["stabilized"], "benchmark": folds[name]["benchmark"],
                     "differences": d.tolist(), "test_train_ratio": ratio, **corrected_resampled_t(d, ratio)}
    return out


# ------------------------------------------------------------------------------------------------ the run


def _manifest(settings: ReplicateSettings, trial_fn: Any, config: Any) -> dict[str, Any]:
    from workbench.data.trial_function import trial_fn_name
    from workbench.learning.provenance import config_digest
    from workbench.protocol.config import TrialConfig

    return {
        "objects": settings.objects, "trials": settings.trials, "seed_base": settings.seed_base,
        "cv_repeats": settings.cv_repeats, "curve_repeats": settings.curve_repeats,
        "trial_fn": trial_fn_name(trial_fn) if trial_fn is not None and not isinstance(trial_fn, str) else
        (trial_fn or "workbench.protocol.trial:run_trial"),
        "config_sha256": config_digest(config if config is not None else TrialConfig(), source="given")["sha256"],
        "collections": settings.collections,
    }


def _check_out(out: Path, manifest: dict[str, Any]) -> None:
    """Refuse a folder that is not this replicate's: foreign files, or a replicate with other settings."""
    path = out / MANIFEST_NAME
    if path.exists():
        try:
            saved = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ConfigError(f"invalid --out {str(out)!r}: its {MANIFEST_NAME} is unreadable ({exc}); expected a "
                              "replicate's folder, or a new or empty one") from None
        for key in CHECKED:
            if saved.get(key) != manifest[key]:
                raise ConfigError(
                    f"invalid --out {str(out)!r}: it holds a replicate with {key}={saved.get(key)!r}, not "
                    f"{manifest[key]!r}; expected the same settings to resume (or another --out)")
        return
    if out.exists() and not out.is_dir():
        raise ConfigError(f"invalid --out {str(out)!r}: a file; expected a folder (new, empty, or a replicate's)")
    if out.is_dir() and any(out.iterdir()):
        names = sorted(p.name for p in out.iterdir())[:5]
        raise ConfigError(f"invalid --out {str(out)!r}: a folder with other files ({', '.join(names)}) and no "
                          f"{MANIFEST_NAME}; expected a new or empty folder, or a replicate's to resume")


def _estimate(settings: ReplicateSettings, out: Path, trial_fn: Any, config: Any, catalog: Any,
              echo: Callable[[str], None]) -> dict[str, Any]:
    """Time one trial (the first the first unfinished collection runs) and project the trials left."""
    from workbench.data.parts import completed_trials
    from workbench.objects.catalog import open_catalog

    cat = catalog if catalog is not None and not isinstance(catalog, (str, os.PathLike)) else open_catalog(catalog)
    keys = [s.key for s in cat.select(settings.objects)]
    per_collection = len(keys) * settings.trials * len(CONDITIONS)
    done = sum(completed_trials(out / f"seed-{s}" / "dataset.parquet") for s in settings.seeds)
    left = settings.collections * per_collection - done
    workers = settings.workers or os.cpu_count() or 1
    if left == 0:
        echo(f"expected run time: no trial left of {settings.collections * per_collection}; each collection's "
             "finished report is read back")
        return {"trials_left": 0, "trials_total": settings.collections * per_collection, "per_trial_s": None,
                "workers": workers, "trials_s": 0.0}
    per_trial, trials_s = expected_run_s(trial_fn, keys[0], trial_seed(settings.seed_base, keys[0], 0), config=config,
                                         trials_left=left, workers=workers)
    echo(f"expected run time: about {duration_text(trials_s)} for the {left} trials left of "
         f"{settings.collections * per_collection} ({per_trial:.2f} s per trial, one measured now, warm, on {workers} "
         f"workers), plus each collection's evaluation and {settings.cv_repeats - 1} more 4-fold repeats (about "
         f"{settings.cv_repeats + 1} times a 68 s evaluation at the paper's size, docs/experiments.md Speed)")
    return {"trials_left": left, "trials_total": settings.collections * per_collection, "per_trial_s": per_trial,
            "workers": workers, "trials_s": trials_s}


def expected_run_s(trial_fn: Any, object_key: str, seed: int, *, config: Any, trials_left: int,
                   workers: int) -> tuple[float, float]:
    """Time one stabilized trial now, warm, and project the trials left over the workers.

    The trial runs twice and the second run is timed: the first one in a process pays its one-time costs
    (the imports of the mesh libraries, the object's signed distance and hulls), which a worker pays once per
    collection, not per trial (timed cold, a default replicate's first trial took 2.47 s against about 1.1 s
    for a warm one, and the projection doubled).

    Args:
        trial_fn: the trial function, a "module:function" name, or None (`workbench.protocol.trial.run_trial`).
        object_key, seed: the trial timed (one the run would run anyway, so its time is representative).
        config: the `TrialConfig` it runs with.
        trials_left: how many trials the run has left.
        workers: worker processes.

    Returns:
        (seconds per trial, expected seconds for the trials left).
    """
    from workbench.data.trial_function import load_trial_fn

    fn = load_trial_fn(trial_fn) if isinstance(trial_fn, str) else trial_fn
    if fn is None:
        from workbench.protocol.trial import run_trial as fn
    fn(object_key, "stabilized", seed, config=config)
    t0 = time.perf_counter()
    fn(object_key, "stabilized", seed, config=config)
    per_trial = time.perf_counter() - t0
    return per_trial, per_trial * trials_left / min(workers, max(trials_left, 1))


def duration_text(seconds: float) -> str:
    """A run time as the expected-run-time lines print it: seconds under 2 minutes, else minutes."""
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def _collection(seed: int, settings: ReplicateSettings, out: Path, *, trial_fn: Any, config: Any, catalog: Any,
                progress: bool, echo: Callable[[str], None]) -> dict[str, Any]:
    """Collect and evaluate one collection (or read back its finished report); its entry of replicate.json."""
    from workbench.data.dataset import collect_with_stats
    from workbench.learning.experiments import evaluate

    folder = out / f"seed-{seed}"
    report_path = folder / "report.json"
    if report_path.exists():
        data = json.loads(report_path.read_text(encoding="utf-8"))
        if data.get("replicate", {}).get("settings") == _collection_settings(seed, settings):
            echo(f"collection seed {seed}: finished before, report read back from {report_path}")
            return data
    t0 = time.perf_counter()
    df, stats = collect_with_stats(objects=settings.objects, trials=settings.trials, conditions=list(CONDITIONS),
                                   out=folder / "dataset.parquet", workers=settings.workers, seed=seed,
                                   progress=progress, config=config, catalog=catalog, trial_fn=trial_fn)
    t_collect = time.perf_counter() - t0
    n_jobs = settings.workers or os.cpu_count() or 1
    t1 = time.perf_counter()
    report = evaluate(df, seed=seed, curve_repeats=settings.curve_repeats, n_jobs=n_jobs)
    cv = repeated_cv_differences(df, seed=seed, repeats=settings.cv_repeats, n_jobs=n_jobs, first=report.table_i)
    data = report.to_dict()
    data["replicate"] = {"seed": seed, "settings": _collection_settings(seed, settings), "repeated_cv": cv,
                         "n_rows": int(len(df)), "n_resumed": stats.n_resumed, "n_run": stats.n_run,
                         "collection_s": t_collect, "evaluation_s": time.perf_counter() - t1}
    data = jsonable(data)
    write_json(data, report_path)
    echo(f"collection seed {seed}: {stats.n_run} trials run, {stats.n_resumed} resumed; "
         f"{t_collect:.0f} s collecting, {time.perf_counter() - t1:.0f} s evaluating; wrote {report_path}")
    return data


def _collection_settings(seed: int, settings: ReplicateSettings) -> dict[str, Any]:
    return {"seed": seed, "objects": settings.objects, "trials": settings.trials, "cv_repeats": settings.cv_repeats,
            "curve_repeats": settings.curve_repeats}


def summarize(reports: Sequence[Mapping[str, Any]], settings: ReplicateSettings) -> dict[str, Any]:
    """replicate.json's statistics from the collections' reports (their `report.json` with a "replicate" entry)."""
    from workbench.learning.paper_confusions import aggregate_paper_confusions

    summary = {c: {n: mean_ci95([r[c][n]["mean"] for r in reports]) for n in FEATURE_SETS} for c in CONDITIONS}
    # Table II (the YCB objects alone) as the paper has it, when every collection has it (not a subset without YCB)
    ycb = [r.get("ycb_only") or {} for r in reports]
    ycb_only = {c: {n: mean_ci95([y[c][n]["mean"] for y in ycb]) for n in FEATURE_SETS}
                for c in CONDITIONS if all(n in y.get(c, {}) for y in ycb for n in FEATURE_SETS)}
    difference = {}
    for n in FEATURE_SETS:
        s = [r["stabilized"][n]["mean"] for r in reports]
        b = [r["benchmark"][n]["mean"] for r in reports]
        entry = mean_ci95(np.subtract(s, b))
        test = paired_t(s, b)
        entry.update(p=test["p"], t=test["t"], df=test["df"], p_unit="collection (paired t across collections)")
        entry["nadeau_bengio"] = [
            {"seed": r["replicate"]["seed"], **{k: r["replicate"]["repeated_cv"][n][k]
                                                for k in ("mean", "t", "p", "df", "n_splits")}} for r in reports]
        difference[n] = entry
    return {"collections": [r["replicate"]["seed"] for r in reports], "summary": summary, "ycb_only": ycb_only,
            "difference": difference,
            "paper_confusions": aggregate_paper_confusions([r["paper_confusions"] for r in reports]),
            "paper": reports[0].get("paper"), "settings": asdict(settings)}


def replicate(settings: ReplicateSettings, *, out: str | os.PathLike, trial_fn: Any = None, config: Any = None,
              catalog: Any = None, progress: bool = True,
              echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Collect and evaluate `settings.collections` independent collections; write replicate.json and its text.

    Args:
        settings: collections, objects, trials, seeds, workers, repeats.
        out: the folder (new, empty, or this replicate's to resume).
        trial_fn: the trial function or "module:function" (None: `workbench.protocol.trial.run_trial`).
        config: the TrialConfig of every trial (None: the defaults).
        catalog: a user catalog folder (None: the config's, else the built-in objects).
        progress: the collections' progress bars on stderr.
        echo: where the expected run time and each collection's line go.

    Returns:
        The content of replicate.json: "collections", "summary", "difference", "paper_confusions", "settings",
        "provenance", "estimate", "timings".

    Raises:
        ConfigError: a foreign --out, or a replicate there with other settings; and `collect`'s errors.
    """
    from workbench.learning.provenance import report_provenance

    out = Path(out)
    manifest = _manifest(settings, trial_fn, config)
    _check_out(out, manifest)
    out.mkdir(parents=True, exist_ok=True)
    provenance = report_provenance(config=config, catalog=catalog)
    write_json({**manifest, "recorded": {"git": provenance["git"], "workbench_version": provenance[
        "workbench_version"]}}, out / MANIFEST_NAME)
    t0 = time.perf_counter()
    estimate = _estimate(settings, out, trial_fn, config, catalog, echo)
    reports = [_collection(s, settings, out, trial_fn=trial_fn, config=config, catalog=catalog, progress=progress,
                           echo=echo) for s in settings.seeds]
    data = summarize(reports, settings)
    data["provenance"] = provenance
    data["estimate"] = estimate
    data["timings"] = {"total_s": time.perf_counter() - t0}
    data = jsonable(data)
    write_json(data, out / JSON_NAME)
    write_text_atomic(out / TEXT_NAME, format_replicate(data) + "\n")
    return data


def _p(value: Any) -> str:
    return "-" if value is None else (f"{value:.2g}" if value < 0.001 else f"{value:.3f}")


def format_replicate(data: Mapping[str, Any]) -> str:
    """replicate.json as text: the summary, the differences with both tests, the paper's pairs, the provenance."""
    from workbench.learning.paper_confusions import format_paper_confusions
    from workbench.learning.provenance import format_provenance

    seeds = data["collections"]
    lines = [f"Replicate: {len(seeds)} independent collections (seeds {', '.join(map(str, seeds))}); accuracy (%) of "
             "Table I, mean and 95 % t interval over the collections", ""]
    names = list(data["difference"])
    rows = [(c, per_set) for c, per_set in data["summary"].items()]
    rows += [(f"YCB only, {c}", per_set) for c, per_set in (data.get("ycb_only") or {}).items()]
    width = max(12, *(len(c) + 1 for c, _ in rows))
    lines.append(" " * width + "".join(f"{FEATURE_SET_LABELS[n]:>22}" for n in names))
    for c, per_set in rows:
        cells = [f"{100 * e['mean']:.1f} [{100 * e['ci95'][0]:.1f}, {100 * e['ci95'][1]:.1f}]"
                 for e in (per_set[n] for n in names)]
        lines.append(f"{c:{width}}" + "".join(f"{x:>22}" for x in cells))
    lines += ["", "Stabilized minus benchmark (points): mean [95 % t interval]; p of the paired t across collections "
              "(the unit: a collection); Nadeau-Bengio corrected resampled t within each collection "
              f"({data['settings']['cv_repeats']} repeats of 4-fold CV): p per collection"]
    for n in names:
        d = data["difference"][n]
        nb = ", ".join(_p(x["p"]) for x in d["nadeau_bengio"])
        lines.append(f"  {FEATURE_SET_LABELS[n]:14} {100 * d['mean']:6.1f} [{100 * d['ci95'][0]:.1f}, "
                     f"{100 * d['ci95'][1]:.1f}]  paired t p {_p(d['p']):>7}   Nadeau-Bengio p {nb}")
    lines += ["", *format_paper_confusions(data["paper_confusions"]), "", *format_provenance(data.get("provenance"))]
    return "\n".join(lines)
