"""A collection's parts directory and manifest: one small file per finished trial, the settings that decide
results, and their consolidation into the dataset's files.

For `out = runs/x.parquet`, `x.parquet.parts/` holds one row file (JSON, exact floats) and optionally one series
file (Parquet) per finished trial, each written atomically, and `manifest.json` with the settings that determine
results (`RESULT_SETTINGS`). `workbench.data.dataset.collect` resumes from it, extends it, or refuses a request whose
result-determining settings differ; `docs/dataset.md` describes the semantics.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import os
import zlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from workbench.core.atomic import TMP_SUFFIX, jsonable, write_atomic
from workbench.data.backends import TrialTask
from workbench.core.errors import ConfigError, DatasetError, WorkbenchError
from workbench.protocol.results import TrialResult
from workbench.data.trial_function import canonical_trial_fn_name
from workbench.data.schema import (
    EXTRA_PREFIX,
    INT_COLUMNS,
    KEY_COLUMNS,
    MANIFEST_META,
    SORT_COLUMNS,
    STRING_COLUMNS,
    dataset_columns,
)


#: Version of the parts/manifest layout; a change refuses to resume older parts.
FORMAT_VERSION = 2  # 2: trial seeds carry the domain tag (`trial_seed`)

PARTS_SUFFIX = ".parts"
MANIFEST_NAME = "manifest.json"
LOCK_NAME = ".lock"
ROW_SUFFIX = ".row.json"
_SERIES_SUFFIX = ".series.parquet"

#: A row part's "series" entry: "recorded", "none" (the trial gave none) or "no" (not asked for).
_SERIES_STATES = ("recorded", "none", "no")

#: The settings in the manifest that decide results, in the order they are checked.
RESULT_SETTINGS: tuple[str, ...] = (
    "format", "seed", "trial_fn", "protocol_version", "provenance", "catalog_version", "config",
)


def parts_dir(out: str | os.PathLike[str]) -> Path:
    """The sidecar directory of a dataset path: `x.parquet` -> `x.parquet.parts/`."""
    out = Path(out)
    return out.with_name(out.name + PARTS_SUFFIX)


def completed_trials(out: str | os.PathLike[str]) -> int:
    """How many trials of the collection writing `out` are finished and persisted (for progress displays).

    Safe to call while the collection runs, from another process: it counts the parts directory's row files.
    """
    try:
        return sum(1 for p in parts_dir(out).iterdir() if p.name.endswith(ROW_SUFFIX))
    except FileNotFoundError:
        return 0


def _part_stem(key: tuple[str, str, int]) -> str:
    object_key, condition, trial = key
    return f"{condition}__{quote(object_key, safe='')}__{trial:06d}"


def _write_table(path: Path, table: pa.Table, *, sync_dir: bool = True) -> None:
    write_atomic(path, lambda tmp: pq.write_table(table, tmp), sync_dir=sync_dir)


def config_dict(config: Any) -> dict[str, Any] | None:
    """A trial config as the manifest records it (plain JSON types, keys sorted), or None."""
    if config is None:
        return None
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        raise ConfigError(f"invalid setting config={config!r}; expected a TrialConfig (a dataclass) or None")
    try:
        return json.loads(json.dumps(dataclasses.asdict(config), default=jsonable, sort_keys=True))
    except TypeError as exc:
        raise ConfigError(f"invalid setting config: {exc}") from None


#: Catalog fields that label an object without changing its simulation (left out of its fingerprint).
_LABEL_FIELDS = frozenset({"name", "paper_name", "notes"})


def entry_fingerprint(entry: Any) -> str | None:
    """A digest of an object's catalog entry: every field but the labels, paths by file name only (so it is
    machine independent). None for an entry that is not a dataclass (then it is not checked)."""
    if not (dataclasses.is_dataclass(entry) and not isinstance(entry, type)):
        return None

    def portable(value: Any) -> Any:
        if isinstance(value, Path):
            return value.name
        return jsonable(value)

    try:
        fields = {k: v for k, v in dataclasses.asdict(entry).items() if k not in _LABEL_FIELDS}
        text = json.dumps(fields, default=portable, sort_keys=True)
    except TypeError:
        return None
    return f"{zlib.crc32(text.encode('utf-8')):08x}"


def _first_difference(old: Any, new: Any, where: str) -> tuple[str, Any, Any] | None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            if key not in old and new[key] is None:
                continue  # a setting added since, left unset (None: the behaviour from before it existed)
            if key not in old or key not in new:
                return (f"{where}.{key}", old.get(key, "<absent>"), new.get(key, "<absent>"))
            found = _first_difference(old[key], new[key], f"{where}.{key}")
            if found:
                return found
        return None
    return None if old == new else (where, old, new)


def _current_names(manifest: dict[str, Any]) -> dict[str, Any]:
    """A saved manifest with its trial function under its current name (a function that moved since is the same
    function: `workbench.data.trial_function.MOVED_TRIAL_FNS`)."""
    name = manifest.get("trial_fn")
    return {**manifest, "trial_fn": canonical_trial_fn_name(name)} if isinstance(name, str) else manifest


def check_manifest(saved: dict[str, Any], wanted: dict[str, Any], parts: Path) -> None:
    """Refuse to resume `parts` when a result-determining setting or an object's catalog entry differs."""
    advice = f"collect to another --out, or delete {parts} to start over"
    saved = _current_names(saved)
    for name in RESULT_SETTINGS:
        found = _first_difference(saved.get(name), wanted.get(name), name)
        if found:
            where, old, new = found
            raise ConfigError(
                f"cannot resume {parts}: setting {where} differs; the saved trials were collected with "
                f"{old!r}, this run asks for {new!r}; {advice}"
            )
    saved_objects = saved.get("objects") or {}
    for key, fingerprint in (wanted.get("objects") or {}).items():
        if key in saved_objects and saved_objects[key] != fingerprint:
            raise ConfigError(
                f"cannot resume {parts}: the catalog entry of object {key!r} differs from the one its saved "
                f"trials were collected with (fingerprint {saved_objects[key]} -> {fingerprint}); {advice}"
            )


def _dataset_manifest(path: Path) -> dict[str, Any] | None:
    """The collection manifest a Parquet file carries, or None (not Parquet, or not written by `collect`)."""
    try:
        raw = (pq.read_schema(path).metadata or {}).get(MANIFEST_META)
        manifest = json.loads(raw) if raw else None
    except (OSError, ValueError, pa.ArrowException):
        return None
    return manifest if isinstance(manifest, dict) else None


def check_overwrite(path: Path, manifest: dict[str, Any], companions: Sequence[Path], force: bool) -> None:
    """Refuse to replace files that are not this collection's outputs, unless `force`.

    The dataset file may be replaced when it is a dataset written by `collect` with the same result-determining
    settings (a resumed or extended collection). Its companions (the CSV copy, the series table) may be
    replaced only together with such a dataset. Anything else that exists (an unrelated file, another
    collection's dataset) is left alone: overwriting it needs `force`.
    """
    if force:
        return
    existing = [p for p in (path, *companions) if p.exists()]
    if not existing:
        return
    ours = False
    if path.exists():
        saved = _dataset_manifest(path)
        saved = None if saved is None else _current_names(saved)
        if saved is None:
            why = "it is not a dataset written by `workbench collect`"
        else:
            diff = next((d for n in RESULT_SETTINGS if (d := _first_difference(saved.get(n), manifest.get(n), n))),
                        None)
            ours = diff is None
            why = "" if ours else (f"it is another collection's dataset (setting {diff[0]} was {diff[1]!r}, "
                                   f"this run asks for {diff[2]!r})")
    else:
        why = f"{path} does not exist, so they are not this collection's outputs"
    if ours:
        return
    target = existing[0]
    raise ConfigError(
        f"refusing to overwrite {target}: {why if target == path else why.replace('it is', f'{path} is')}; "
        "choose another --out, or pass --force (force=True) to replace it"
    )


def read_manifest(parts: Path) -> dict[str, Any] | None:
    """The parts directory's manifest, or None if it has none yet."""
    path = parts / MANIFEST_NAME
    if not path.exists():
        return None
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DatasetError(f"cannot read {path}: {exc}; delete {parts} to start over") from None
    if not isinstance(manifest, dict):
        raise DatasetError(f"{path} is not a JSON object; delete {parts} to start over")
    return manifest


def write_manifest(parts: Path, manifest: dict[str, Any]) -> None:
    """Write the parts directory's manifest atomically."""
    text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    write_atomic(parts / MANIFEST_NAME, lambda tmp: tmp.write_text(text, encoding="utf-8"))


@contextlib.contextmanager
def locked(parts: Path) -> Iterator[None]:
    """Hold an exclusive lock on the parts directory (released by the OS even on kill -9)."""
    with open(parts / LOCK_NAME, "a+b") as handle:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise WorkbenchError(
                f"another collection is writing to {parts}; wait for it to finish or use another --out"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def make_row(task: TrialTask, result: TrialResult, source: str) -> dict[str, Any]:
    """A trial's dataset row: its result's row plus the trial index and the object's source, in column order."""
    row = result.to_row()
    row["trial"] = task.trial
    row["source"] = source
    extras = sorted(k for k in row if k.startswith(EXTRA_PREFIX))
    return {c: row[c] for c in dataset_columns(extras)}


def _series_table(task: TrialTask, series: pd.DataFrame) -> pa.Table:
    if not isinstance(series, pd.DataFrame):
        raise WorkbenchError(
            f"the trial function returned series of type {type(series).__name__} for trial {task.describe()}; "
            "expected a pandas DataFrame or None"
        )
    frame = series
    if not (isinstance(frame.index, pd.RangeIndex) and frame.index.name is None):
        frame = frame.reset_index()
    clash = [c for c in KEY_COLUMNS if c in frame.columns]
    if clash:
        raise WorkbenchError(f"the series of trial {task.describe()} has key column(s) {clash} of its own")
    table = pa.Table.from_pandas(frame, preserve_index=False).replace_schema_metadata(None)
    n = table.num_rows
    keys = [
        pa.array([task.object_key] * n, pa.string()),
        pa.array([task.condition] * n, pa.string()),
        pa.array([task.trial] * n, pa.int64()),
    ]
    for i, (name, values) in enumerate(zip(KEY_COLUMNS, keys)):
        table = table.add_column(i, name, values)
    return table


class Parts:
    """The sidecar directory: one row file (and optionally one series file) per finished trial.

    A row part is JSON, `{"row": {column: value}, "series": state}`: small, fast, and exact (floats are
    written with `repr`, NaN as `NaN`). A series part is Parquet.
    """

    def __init__(self, directory: Path):
        self.directory = directory

    def row_path(self, key: tuple[str, str, int]) -> Path:
        return self.directory / (_part_stem(key) + ROW_SUFFIX)

    def series_path(self, key: tuple[str, str, int]) -> Path:
        return self.directory / (_part_stem(key) + _SERIES_SUFFIX)

    def remove_temps(self) -> int:
        """Delete temp files left by an interrupted write (safe: the caller holds the lock)."""
        stale = [p for p in self.directory.iterdir() if p.name.startswith(".") and p.name.endswith(TMP_SUFFIX)]
        for path in stale:
            path.unlink(missing_ok=True)
        return len(stale)

    def write(self, task: TrialTask, row: dict[str, Any], series: pd.DataFrame | None, *, want_series: bool) -> None:
        """Persist one trial; the series file (if any) goes first, the row file marks the trial finished."""
        state = "no"
        if want_series:
            state = "none"
            if series is not None:
                _write_table(self.series_path(task.key), _series_table(task, series), sync_dir=False)
                state = "recorded"
        text = json.dumps({"row": row, "series": state})
        write_atomic(self.row_path(task.key), lambda tmp: tmp.write_text(text, encoding="utf-8"), sync_dir=False)

    def read(self, task: TrialTask, *, want_series: bool) -> dict[str, Any] | None:
        """The saved row of a trial, or None if it must be (re)run: missing, unreadable, or lacking its series."""
        path = self.row_path(task.key)
        if not path.exists():
            return None
        try:
            part = json.loads(path.read_text(encoding="utf-8"))
            row, state = part["row"], part["series"]
            if not isinstance(row, dict) or state not in _SERIES_STATES:
                raise ValueError("not a row part")
        except (OSError, ValueError, KeyError, TypeError):
            path.unlink(missing_ok=True)  # a damaged part is redone, never trusted
            return None
        if (row.get("object"), row.get("condition"), row.get("trial"), row.get("seed")) != (
            task.object_key,
            task.condition,
            task.trial,
            task.seed,
        ):
            raise DatasetError(
                f"{path} holds {row.get('object')!r}/{row.get('condition')!r}/trial {row.get('trial')} with seed "
                f"{row.get('seed')}, expected {task.describe()}; delete {self.directory} to start over"
            )
        if want_series and (state == "no" or (state == "recorded" and not self._series_readable(task.key))):
            return None
        return row

    def _series_readable(self, key: tuple[str, str, int]) -> bool:
        path = self.series_path(key)
        try:
            pq.read_schema(path)
        except (OSError, pa.ArrowException):
            return False
        return True


def rows_frame(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """The dataset table of the finished rows: the schema's columns and dtypes, in the dataset's row order."""
    extras = {k for row in rows for k in row if k.startswith(EXTRA_PREFIX)}
    columns = dataset_columns(extras)
    frame = pd.DataFrame.from_records(list(rows), columns=columns)
    dtypes = {c: ("str" if c in STRING_COLUMNS else "int64" if c in INT_COLUMNS else "float64") for c in columns}
    frame = frame.astype(dtypes)
    return frame.sort_values(list(SORT_COLUMNS), kind="stable").reset_index(drop=True)


def write_series(parts: Parts, keys: Sequence[tuple[str, str, int]], path: Path) -> int:
    """Stream the recorded series parts, in dataset order, into one table; returns its row count."""
    files = [parts.series_path(k) for k in keys if parts.series_path(k).exists()]
    schemas = [pq.read_schema(f).remove_metadata() for f in files]
    if schemas:
        schema = pa.unify_schemas(schemas, promote_options="permissive")
    else:
        schema = pa.schema([("object", pa.string()), ("condition", pa.string()), ("trial", pa.int64())])

    def write(tmp: Path) -> None:
        with pq.ParquetWriter(tmp, schema) as writer:
            for file in files:
                table = pq.read_table(file).replace_schema_metadata(None)
                for name in schema.names:
                    if name not in table.column_names:
                        table = table.append_column(name, pa.nulls(table.num_rows, schema.field(name).type))
                writer.write_table(table.select(schema.names).cast(schema))
            if not files:
                writer.write_table(schema.empty_table())

    write_atomic(path, write)
    return sum(pq.read_metadata(f).num_rows for f in files)


def write_dataset(frame: pd.DataFrame, path: Path, manifest: dict[str, Any]) -> None:
    """Write the dataset as Parquet atomically, its manifest in the schema metadata."""
    table = pa.Table.from_pandas(frame, preserve_index=False)
    metadata = dict(table.schema.metadata or {})
    metadata[MANIFEST_META] = json.dumps(manifest, sort_keys=True).encode("utf-8")
    _write_table(path, table.replace_schema_metadata(metadata))
