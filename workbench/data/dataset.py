"""Batch headless collection of trials into a dataset: parallel, resumable, one Parquet table.

`collect()` runs every (object, condition, trial) of a request through the trial function
(`workbench.protocol.trial.run_trial`), on worker processes or Ray, and writes one row per trial
(`TrialResult.to_row()` plus the trial index and the object's source). The schema, the seed derivation and
the resume semantics are documented in `docs/dataset.md`.

Files, for `out = runs/x.parquet`:

- `x.parquet`: the dataset, sorted by (condition, object, trial), written atomically at the end.
- `x.csv` (with `csv=True`): the same table as CSV.
- `x_series.parquet` (with `series=True`): one row per control tick, keyed by (object, condition, trial).
- `x.parquet.parts/`: one small file per finished trial (written to a temp name, fsynced, renamed), and
  `manifest.json` with the settings that determine results. Rerunning the same request resumes from it;
  asking for more trials or objects extends it; different result-determining settings are refused.

Seeds are derived per (seed, object, trial), not per condition (`workbench.core.seeds.trial_seed`): trial i of an
object gets the same operator placement under both conditions (the trials ok in both are the pairs of McNemar's test
in `workbench.learning.experiments`). A domain tag keeps the stable-grasp demonstrations' placements apart from these.

The schema and the readers are in `workbench.data.schema`, the parts and the manifest in `workbench.data.parts`, what
the manifest records in `workbench.data.provenance`; the names the README's Python API uses (`collect`,
`read_dataset`), the schema's public names and `trial_seed` are importable from here. `workbench collect` is
`workbench.commands.collect`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.core.atomic import write_atomic
from workbench.core.errors import ConfigError, DatasetError, WorkbenchError
from workbench.core.seeds import SEED_DOMAINS, check_int_at_least, check_seed, trial_seed
from workbench.data.backends import BACKENDS, TrialRunner, TrialTask, run_tasks
from workbench.data.parts import (
    MANIFEST_NAME,
    ROW_SUFFIX,
    Parts,
    check_manifest,
    check_overwrite,
    completed_trials,
    locked,
    make_row,
    parts_dir,
    read_manifest,
    rows_frame,
    write_dataset,
    write_manifest,
    write_series,
)
from workbench.data.provenance import collection_manifest, environment  # noqa: F401  (environment: its former home)
from workbench.data.schema import (
    BASE_COLUMNS,
    EXTRA_PREFIX,
    KEY_COLUMNS,
    SORT_COLUMNS,
    csv_path,
    dataset_columns,
    read_dataset,
    read_series,
    series_path,
)
from workbench.data.trial_function import TrialFunction, check_trial_fn, load_trial_fn, trial_fn_name
from workbench.protocol.features import FEATURE_COLUMNS
from workbench.protocol.results import CONDITIONS, STATUSES, TrialResult

#: The public names of the dataset's schema and parts, kept importable from `workbench.data.dataset` (the seeds'
#: `trial_seed` and `SEED_DOMAINS` live in `workbench.core.seeds`).
__all__ = [
    "BASE_COLUMNS", "EXTRA_PREFIX", "KEY_COLUMNS", "SEED_DOMAINS", "SORT_COLUMNS", "CollectionStats", "collect",
    "collect_with_stats", "completed_trials", "csv_path", "dataset_columns", "load_trial_fn", "parts_dir",
    "read_dataset", "read_series", "series_path", "trial_seed",
]


def _check_out(out: Any) -> Path:
    try:
        path = Path(out)
    except TypeError:
        raise ConfigError.out_of_range("out", out, "a path ending in .parquet") from None
    if path.is_dir():
        raise ConfigError(f"invalid setting out={str(out)!r}: it is a directory; expected a .parquet file path")
    if path.suffix != ".parquet" or path.name == ".parquet":
        raise ConfigError.out_of_range("out", str(out), "a path ending in .parquet (the dataset file)")
    ancestor = path.parent.absolute()
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ConfigError(f"invalid setting out={str(out)!r}: cannot create {path.parent}, {ancestor} is a file")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ConfigError(f"invalid setting out={str(out)!r}: cannot create files in {ancestor} (not writable)")
    parts = parts_dir(path)
    if parts.exists() and not parts.is_dir():
        raise ConfigError(f"invalid setting out={str(out)!r}: {parts} exists and is not a directory")
    for other in (csv_path(path), series_path(path)):
        if other.is_dir():
            raise ConfigError(f"invalid setting out={str(out)!r}: {other} is a directory")
    return path


# --------------------------------------------------------------------------------------------- trial results


def _check_result(task: TrialTask, result: Any) -> None:
    """A trial function's result must belong to its task and be valid if it says ok."""
    where = f"trial {task.describe()}"
    if not isinstance(result, TrialResult):
        raise WorkbenchError(f"the trial function returned {type(result).__name__} for {where}; expected TrialResult")
    got = (result.object_key, result.condition, int(result.seed))
    if got != (task.object_key, task.condition, task.seed):
        raise WorkbenchError(f"the trial function returned a result for {got} for {where}")
    if result.status not in STATUSES:
        raise WorkbenchError(
            f"the trial function returned status {result.status!r} for {where}; expected one of {', '.join(STATUSES)}"
        )
    if result.ok:
        bad = [c for c in FEATURE_COLUMNS if not math.isfinite(float(result.features.get(c, math.nan)))]
        if bad:
            raise WorkbenchError(
                f"the trial function returned status 'ok' for {where} with {len(bad)} missing or non-finite "
                f"features ({', '.join(bad[:3])}{', ...' if len(bad) > 3 else ''}); an ok trial carries all 45"
            )


# --------------------------------------------------------------------------------------------- collection


def _parse_list(name: str, value: Any) -> list[str]:
    items = value.split(",") if isinstance(value, str) else list(value)
    out: list[str] = []
    for item in items:
        if not isinstance(item, str):
            raise ConfigError.out_of_range(name, value, "a comma-separated string or a list of strings")
        item = item.strip()
        if item and item not in out:
            out.append(item)
    return out


def _resolve_catalog(catalog: Any, config: Any) -> tuple[Any, Any]:
    """The catalog the collection selects from, and the config that makes every trial use the same one.

    `catalog` may be a Catalog, a user catalog path, or None (then the config's `catalog`, else the built-in
    set). A user catalog given here is written into the config (`TrialConfig.catalog`), so that the trials, in
    whatever process or Ray worker they run, look objects up in it, and the manifest records it.
    """
    from workbench.core import paths
    from workbench.objects.catalog import Catalog, catalog_file, open_catalog

    config_catalog = getattr(config, "catalog", None)
    if catalog is None:
        return open_catalog(config_catalog), config
    if not isinstance(catalog, Catalog):
        catalog = open_catalog(catalog)
    location = catalog.path
    if location is None or Path(location).resolve() == Path(paths.CATALOG).resolve():
        return catalog, config  # the built-in set (or an in-memory catalog for a custom trial function)
    if config_catalog is not None and catalog_file(config_catalog) != Path(location).resolve():
        raise ConfigError(f"invalid setting catalog={str(location)!r}: the config names another catalog "
                          f"({config_catalog!r}); give one of them")
    if dataclasses.is_dataclass(config) and any(f.name == "catalog" for f in dataclasses.fields(config)):
        config = dataclasses.replace(config, catalog=str(location))
    return catalog, config


def _select_objects(catalog: Any, objects: Any) -> list[str]:
    names = _parse_list("objects", objects)
    if not names:
        raise ConfigError.out_of_range("objects", objects, "'all', 'ycb' or comma-separated object keys")
    selected = catalog.select(",".join(names))
    keys: list[str] = []
    for item in selected:
        key = item if isinstance(item, str) else item.key
        if key not in keys:
            keys.append(key)
    if not keys:
        raise ConfigError.out_of_range("objects", objects, "a selection with at least one object")
    return keys


def _order_tasks(tasks: list[TrialTask], done_rows: Sequence[dict[str, Any]]) -> list[TrialTask]:
    """Longest expected first: mean wall time of the saved trials of the same object and condition (those
    never seen go first), then round-robin over objects by trial index so no object's trials bunch at the end."""
    totals: dict[tuple[str, str], list[float]] = {}
    for row in done_rows:
        if math.isfinite(row["wall_time_s"]):
            totals.setdefault((row["object"], row["condition"]), []).append(row["wall_time_s"])
    mean = {k: sum(v) / len(v) for k, v in totals.items()}

    def key(task: TrialTask) -> tuple[Any, ...]:
        expected = mean.get((task.object_key, task.condition))
        return (expected is not None, -(expected or 0.0), task.trial, task.condition, task.object_key)

    return sorted(tasks, key=key)


@dataclasses.dataclass
class CollectionStats:
    """What one `collect` call did.

    Attributes:
        n_rows: rows in the dataset.
        n_resumed: trials taken from saved parts.
        n_run: trials run by this call.
        run_wall_s: wall time spent running (and persisting) the new trials (s).
        total_wall_s: wall time of the whole call (s).
        status_counts: rows per status.
        files: the files written.
    """

    n_rows: int = 0
    n_resumed: int = 0
    n_run: int = 0
    run_wall_s: float = 0.0
    total_wall_s: float = 0.0
    status_counts: dict[str, int] = dataclasses.field(default_factory=dict)
    files: list[Path] = dataclasses.field(default_factory=list)


def collect(
    *,
    objects: str | Sequence[str],
    trials: int,
    conditions: str | Sequence[str] = CONDITIONS,
    out: str | os.PathLike[str],
    workers: int | None = None,
    seed: int = 0,
    backend: str = "local",
    address: str | None = None,
    csv: bool = False,
    series: bool = False,
    config: Any = None,
    progress: bool = True,
    trial_fn: TrialFunction | str | None = None,
    clean_parts: bool = False,
    catalog: Any = None,
    force: bool = False,
) -> pd.DataFrame:
    """Collect `trials` trials of every selected object under every condition into one dataset.

    Resumes from `out`'s parts directory when it exists (see the module docstring and `docs/dataset.md`).

    Args:
        objects: "all", "ycb", or object keys (comma-separated string or list).
        trials: trials per object and condition (>= 1); trial indices 0..trials-1.
        conditions: "stabilized", "benchmark", or both (comma-separated string or list).
        out: the dataset path, ending in `.parquet`; its parent is created.
        workers: worker processes (local) or CPUs of a local Ray instance; None = `os.cpu_count()`.
            One worker runs in this process.
        seed: the collection seed (>= 0); trial seeds derive from it (`trial_seed`).
        backend: "local" (processes) or "ray".
        address: Ray cluster address (ray only); None starts a local Ray instance.
        csv: also write `out` with a `.csv` suffix.
        series: also record every trial's time series into `<stem>_series.parquet`.
        config: the `TrialConfig` passed to every trial (None: the protocol's default, recorded in the manifest).
        progress: show a progress bar on stderr.
        trial_fn: the trial function, or "module:function"; None = `workbench.protocol.trial.run_trial`.
        clean_parts: delete the parts directory after writing the dataset (a later extension then starts over).
        catalog: the object catalog: a Catalog, or a user catalog folder (extending the built-in set; see
            `workbench.objects.catalog.open_catalog`); None = the config's `catalog`, else the built-in set. A user
            catalog travels to every trial in `config.catalog` and is recorded in the manifest.
        force: replace `out` (and its CSV/series companions) even when it is not this collection's dataset
            (an unrelated file, or a dataset collected with other settings). Without it that is refused.

    Returns:
        The dataset, as `read_dataset(out)` returns it: one row per (object, condition, trial), sorted by
        (condition, object, trial).

    Raises:
        ConfigError: an invalid argument, or resuming parts collected with different result-determining settings.
        UnknownObjectError: an object key the catalog does not list.
        WorkbenchError: another collection holds the parts directory, or the trial function broke its contract.
    """
    frame, _ = collect_with_stats(
        objects=objects, trials=trials, conditions=conditions, out=out, workers=workers, seed=seed,
        backend=backend, address=address, csv=csv, series=series, config=config, progress=progress,
        trial_fn=trial_fn, clean_parts=clean_parts, catalog=catalog, force=force,
    )  # fmt: skip
    return frame


def collect_with_stats(
    *,
    objects: str | Sequence[str],
    trials: int,
    conditions: str | Sequence[str] = CONDITIONS,
    out: str | os.PathLike[str],
    workers: int | None = None,
    seed: int = 0,
    backend: str = "local",
    address: str | None = None,
    csv: bool = False,
    series: bool = False,
    config: Any = None,
    progress: bool = True,
    trial_fn: TrialFunction | str | None = None,
    clean_parts: bool = False,
    catalog: Any = None,
    force: bool = False,
) -> tuple[pd.DataFrame, CollectionStats]:
    """`collect`, and what the call did (resumed, run, wall times, files): what `workbench collect` reports.

    Takes `collect`'s arguments and raises its errors.

    Returns:
        (the dataset as `collect` returns it, the call's `CollectionStats`).
    """
    started = time.perf_counter()
    # ---- validate everything before touching the disk
    trials = check_int_at_least("trials", trials, minimum=1)
    seed = check_seed(seed)
    workers = check_int_at_least("workers", (os.cpu_count() or 1) if workers is None else workers, minimum=1)
    if backend not in BACKENDS:
        raise ConfigError.out_of_range("backend", backend, f"one of {', '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ConfigError(f"invalid setting address={address!r}: an address applies only to backend 'ray'")
    condition_list = _parse_list("conditions", conditions)
    if not condition_list:
        raise ConfigError.out_of_range("conditions", conditions, f"one or more of {', '.join(CONDITIONS)}")
    for condition in condition_list:
        if condition not in CONDITIONS:
            raise ConfigError(f"unknown condition {condition!r}; known: {', '.join(CONDITIONS)}")
    path = _check_out(out)
    if isinstance(trial_fn, str):
        trial_fn = load_trial_fn(trial_fn)
    if trial_fn is None:
        from workbench.protocol.trial import TrialConfig, run_trial

        trial_fn = run_trial
        config = TrialConfig() if config is None else config
    else:
        check_trial_fn(trial_fn)
    catalog, config = _resolve_catalog(catalog, config)
    object_keys = _select_objects(catalog, objects)
    fn_name = trial_fn_name(trial_fn)
    if backend == "local" and workers > 1 and "<" in fn_name:
        raise ConfigError(
            f"invalid setting trial_fn={fn_name!r}: worker processes import the trial function by name, so it "
            "must be a module-level function (or use workers=1)"
        )
    manifest = collection_manifest(seed=seed, trial_fn=trial_fn, config=config, catalog=catalog,
                                   object_keys=object_keys)
    sources = {k: "ycb" if catalog[k].is_ycb else "extra" for k in object_keys}
    tasks = [
        TrialTask(object_key=k, condition=c, trial=i, seed=trial_seed(seed, k, i))
        for k in object_keys
        for c in condition_list
        for i in range(trials)
    ]
    # a resume with other settings is explained by the parts' manifest (checked again under the lock below)
    if parts_dir(path).is_dir() and (saved := read_manifest(parts_dir(path))) is not None:
        check_manifest(saved, manifest, parts_dir(path))
    companions = ([csv_path(path)] if csv else []) + ([series_path(path)] if series else [])
    check_overwrite(path, manifest, companions, force)

    # ---- open (or create) the parts directory and check it against this request
    parts = Parts(parts_dir(path))
    parts.directory.mkdir(parents=True, exist_ok=True)
    stats = CollectionStats()
    with locked(parts.directory):
        saved = read_manifest(parts.directory)
        if saved is None:
            if any(parts.directory.glob("*" + ROW_SUFFIX)):
                raise DatasetError(
                    f"{parts.directory} holds trial parts but no {MANIFEST_NAME}; delete it to start over"
                )
        else:
            check_manifest(saved, manifest, parts.directory)
            manifest["objects"] = {**(saved.get("objects") or {}), **manifest["objects"]}
        write_manifest(parts.directory, manifest)
        parts.remove_temps()

        rows: dict[tuple[str, str, int], dict[str, Any]] = {}
        todo: list[TrialTask] = []
        for task in tasks:
            row = parts.read(task, want_series=series)
            if row is None:
                todo.append(task)
            else:
                rows[task.key] = row
        stats.n_resumed = len(rows)
        todo = _order_tasks(todo, list(rows.values()))

        # ---- run what is missing, persisting each trial as it finishes
        run_started = time.perf_counter()
        if todo:
            from tqdm import tqdm

            failed = Counter()
            bar = tqdm(
                total=len(tasks), initial=len(rows), unit="trial", file=sys.stderr, disable=not progress,
                desc=f"collect {path.name}", dynamic_ncols=True, smoothing=0.05,
            )  # fmt: skip
            try:
                runner = TrialRunner(trial_fn, config=config, record_series=series)
                results = run_tasks(todo, runner, backend=backend, workers=min(workers, len(todo)), address=address)
                for task, result in results:
                    _check_result(task, result)
                    row = make_row(task, result, sources[task.object_key])
                    parts.write(task, row, result.series, want_series=series)
                    rows[task.key] = row
                    stats.n_run += 1
                    if not result.ok:
                        failed[result.status] += 1
                        bar.set_postfix_str(", ".join(f"{s} {n}" for s, n in sorted(failed.items())), refresh=False)
                    bar.update(1)
            finally:
                bar.close()
        stats.run_wall_s = time.perf_counter() - run_started

        # ---- consolidate
        frame = rows_frame([rows[t.key] for t in tasks])
        provenance = {k: v for k, v in manifest.items() if k != "objects"}
        # each object's catalog fingerprint stays with the dataset, so a trial can be re-simulated (and a changed
        # catalog entry refused) after the parts are gone (`workbench.data.reopen`)
        provenance.update(objects=object_keys, conditions=condition_list, trials=trials,
                          object_fingerprints={k: manifest["objects"].get(k) for k in object_keys})
        path.parent.mkdir(parents=True, exist_ok=True)
        write_dataset(frame, path, provenance)
        stats.files.append(path)
        if csv:
            target = csv_path(path)
            write_atomic(target, lambda tmp: frame.to_csv(tmp, index=False))
            stats.files.append(target)
        if series:
            ordered = [tuple(k) for k in frame[list(KEY_COLUMNS)].itertuples(index=False, name=None)]
            write_series(parts, ordered, series_path(path))
            stats.files.append(series_path(path))
    if clean_parts:
        import shutil

        shutil.rmtree(parts.directory)
    result = read_dataset(path)
    stats.n_rows = len(result)
    stats.status_counts = dict(Counter(result["status"]))
    stats.total_wall_s = time.perf_counter() - started
    return result, stats
