"""The dataset's schema: its columns, the one reader of a dataset file, and the validator every consumer uses.

A dataset is one row per (object, condition, trial): the identity columns, the 45 features, the placement, the
phase timings and the `x_*` diagnostics (`docs/dataset.md` lists every column). `read_dataset` is the one reader:
what `workbench collect` wrote (Parquet or its CSV copy, with the collection manifest) or any table of trials (a
Parquet file or directory, or CSV), for `collect`, `evaluate`, `analyze` and the web UI alike; `validate_dataset`,
the one validator, checks a table can be evaluated (the reader calls it; `evaluate()` and `analyze()` call it on
the frames they are given).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from workbench.core.errors import DatasetError
from workbench.protocol.features import FEATURE_COLUMNS
from workbench.objects.catalog import SOURCES
from workbench.protocol.results import CONDITIONS, TrialResult


#: A dataset row's key.
KEY_COLUMNS: tuple[str, ...] = ("object", "condition", "trial")

#: The dataset's row order.
SORT_COLUMNS: tuple[str, ...] = ("condition", "object", "trial")

#: Diagnostic columns (`TrialResult.extras`) carry this prefix; their set depends on the trial function.
EXTRA_PREFIX = "x_"

#: A collected dataset's text and integer columns (the others are floats).
STRING_COLUMNS: tuple[str, ...] = ("object", "condition", "source", "status", "message")
INT_COLUMNS: tuple[str, ...] = ("trial", "seed")

#: Identity and bookkeeping columns every dataset row carries (besides the 45 features).
IDENTITY_COLUMNS: tuple[str, ...] = ("object", "source", "condition", "trial", "seed", "status")
#: The identity columns that hold text.
IDENTITY_STRING_COLUMNS: tuple[str, ...] = ("object", "source", "condition", "status")
#: The columns `validate_dataset` requires.
REQUIRED_COLUMNS: tuple[str, ...] = IDENTITY_COLUMNS + FEATURE_COLUMNS

#: The file suffixes a dataset may have: Parquet (a file, or a directory of them) or CSV.
PARQUET_SUFFIXES: tuple[str, ...] = (".parquet", ".pq")
DATASET_SUFFIXES: tuple[str, ...] = PARQUET_SUFFIXES + (".csv",)

#: The Parquet schema-metadata key under which a dataset carries its collection manifest.
MANIFEST_META = b"workbench.manifest"


def _base_columns() -> tuple[str, ...]:
    names = [k for k in TrialResult(object_key="", condition="", seed=0, status="ok").to_row()]
    names = [k for k in names if not k.startswith(EXTRA_PREFIX)]
    at = names.index("condition") + 1
    return tuple(names[:at] + ["trial", "source"] + names[at:])


#: Every dataset's fixed columns, in order; `x_*` diagnostics (sorted by name) follow.
BASE_COLUMNS: tuple[str, ...] = _base_columns()
FLOAT_COLUMNS: tuple[str, ...] = tuple(c for c in BASE_COLUMNS if c not in STRING_COLUMNS + INT_COLUMNS)


def dataset_columns(extras: Iterable[str] = ()) -> list[str]:
    """The dataset's column order: `BASE_COLUMNS`, then the `x_*` diagnostic columns sorted by name.

    Args:
        extras: the diagnostic column names present (with their `x_` prefix).

    Returns:
        The ordered column names.
    """
    return list(BASE_COLUMNS) + sorted(set(extras))


def csv_path(out: str | os.PathLike[str]) -> Path:
    """The CSV copy of a dataset path: `x.parquet` -> `x.csv`."""
    return Path(out).with_suffix(".csv")


def series_path(out: str | os.PathLike[str]) -> Path:
    """The time-series table of a dataset path: `x.parquet` -> `x_series.parquet`."""
    out = Path(out)
    return out.with_name(f"{out.stem}_series.parquet")


def read_dataset(path: str | os.PathLike[str], *, ok_only: bool = False) -> pd.DataFrame:
    """Read a dataset of trials and validate it: the one reader of `collect`, `evaluate`, `analyze` and the UI.

    The known columns present get the schema's dtypes (text `str`, `trial`/`seed` int64, the others float64),
    so the table `collect` returns, its CSV copy read back and any other table of trials look alike.

    Args:
        path: a `.parquet`/`.pq` file or a directory of Parquet files, or a `.csv` file (`collect`'s CSV copy
            or any table of trials).
        ok_only: keep only the rows whose status is "ok".

    Returns:
        The table, one row per trial, columns as in `docs/dataset.md` (at least `REQUIRED_COLUMNS`);
        `attrs["workbench"]` holds the collection manifest (seed, config, versions) when the file carries it.

    Raises:
        DatasetError: the path does not exist, is not Parquet or CSV, cannot be read, has a column of the wrong
            type, or fails `validate_dataset`; the message names the file.
    """
    p = Path(path)
    if not p.exists():
        raise DatasetError(f"dataset {p} does not exist; expected a Parquet (.parquet, .pq) or CSV (.csv) file, "
                           "such as `workbench collect` writes")
    suffix = p.suffix.lower()
    if p.is_dir():
        if not any(p.rglob("*.parquet")):
            raise DatasetError(f"dataset directory {p} holds no .parquet files; expected a Parquet dataset")
        kind = "parquet"
    elif suffix in PARQUET_SUFFIXES:
        kind = "parquet"
    elif suffix == ".csv":
        kind = "csv"
    else:
        raise DatasetError(f"dataset {p} has suffix {suffix!r}; expected {', '.join(DATASET_SUFFIXES)}")
    manifest = None
    try:
        if kind == "csv":
            frame = pd.read_csv(p, keep_default_na=False, na_values=[""], dtype={c: str for c in STRING_COLUMNS})
        else:
            table = pq.read_table(p)
            raw = (table.schema.metadata or {}).get(MANIFEST_META)
            manifest = json.loads(raw) if raw else None
            frame = table.to_pandas()
    except Exception as exc:  # pyarrow, json and the csv parser raise many types; all mean "not readable"
        raise DatasetError(f"cannot read {p} as a dataset ({kind}): {exc}") from None
    try:
        frame = _with_schema_dtypes(frame)
        validate_dataset(frame)
    except DatasetError as exc:
        raise DatasetError(f"{p}: {exc}") from None
    if ok_only:
        frame = frame[frame["status"] == "ok"].reset_index(drop=True)
    if manifest is not None:
        frame.attrs["workbench"] = manifest
    return frame


def _with_schema_dtypes(frame: pd.DataFrame) -> pd.DataFrame:
    """The known columns present, cast to the schema's dtypes; a column that cannot be is refused by name.

    Only a column whose dtype (or, for `message`, whose missing values) must change is replaced: a file already
    in the schema keeps the memory layout its reader gave it, so a result that depends on that layout in the
    last bit (a matrix product over taxel columns, `workbench.learning.analysis`) is the same whichever way it is read.
    """
    def cast(c: str, to: Any) -> None:
        column = frame[c]
        new = column.fillna("").astype(to) if c == "message" else column.astype(to)
        if new.dtype != column.dtype or (c == "message" and column.isna().any()):
            frame[c] = new

    for c in STRING_COLUMNS:
        if c in frame.columns:
            cast(c, "str")
    for c in INT_COLUMNS:
        if c in frame.columns:
            if not pd.api.types.is_integer_dtype(frame[c]):
                raise DatasetError(f"column {c!r} has dtype {frame[c].dtype}, expected int64")
            cast(c, "int64")
    for c in FLOAT_COLUMNS + tuple(c for c in frame.columns if c.startswith(EXTRA_PREFIX)):
        if c in frame.columns:
            if not pd.api.types.is_numeric_dtype(frame[c]):
                raise DatasetError(f"column {c!r} has dtype {frame[c].dtype}, expected float64")
            cast(c, "float64")
    return frame


def read_series(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read the time-series table of a dataset (`x_series.parquet`, or pass the dataset path `x.parquet`).

    Args:
        path: the series file, or the dataset file beside it.

    Returns:
        One row per control tick, keyed by (object, condition, trial).

    Raises:
        DatasetError: no series file, or it is unreadable.
    """
    path = Path(path)
    if not path.stem.endswith("_series"):
        path = series_path(path)
    if not path.is_file():
        raise DatasetError(f"no series table at {path}; collect with --series to record one")
    try:
        return pq.read_table(path).to_pandas()
    except (OSError, pa.ArrowException) as exc:
        raise DatasetError(f"cannot read {path} as a series table: {exc}") from None


def short_list(columns: Sequence[str], limit: int = 10) -> str:
    """The first `limit` names, comma-separated, and how many more there are."""
    shown = ", ".join(columns[:limit])
    return shown if len(columns) <= limit else f"{shown} and {len(columns) - limit} more"


def validate_dataset(df: pd.DataFrame) -> None:
    """Check that a table of trials can be evaluated.

    Args:
        df: one row per trial, columns `REQUIRED_COLUMNS` (more are allowed).

    Raises:
        DatasetError: missing columns, wrong dtypes, unknown conditions or sources, an object listed under two
            sources, duplicated (object, condition, trial) rows, or NaN/infinite features in an ok row. The
            message names the columns (and the number of rows).
    """
    if not isinstance(df, pd.DataFrame):
        raise DatasetError(f"expected a pandas DataFrame of trials; got {type(df).__name__}")
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise DatasetError(
            f"dataset is missing {len(missing)} required column(s): {short_list(missing)}; expected "
            f"{', '.join(IDENTITY_COLUMNS)} and the 45 feature columns of workbench.protocol.features.FEATURE_COLUMNS"
        )
    wrong: list[str] = []
    for c in IDENTITY_STRING_COLUMNS:
        s = df[c]
        is_text = isinstance(s.dtype, pd.CategoricalDtype) or pd.api.types.is_string_dtype(s.dtype)
        if not is_text or s.isna().any() or not s.astype(object).map(lambda v: isinstance(v, str)).all():
            wrong.append(f"{c} ({s.dtype}, expected strings without missing values)")
    for c in INT_COLUMNS:
        dtype = df[c].dtype
        if not pd.api.types.is_integer_dtype(dtype) or pd.api.types.is_bool_dtype(dtype) or df[c].isna().any():
            wrong.append(f"{c} ({dtype}, expected integers)")
    bad_features = [
        c for c in FEATURE_COLUMNS
        if not pd.api.types.is_numeric_dtype(df[c].dtype) or pd.api.types.is_bool_dtype(df[c].dtype)
    ]
    if bad_features:
        kinds = sorted({str(df[c].dtype) for c in bad_features})
        wrong.append(f"{short_list(bad_features)} ({'/'.join(kinds)}, expected float features)")
    if wrong:
        raise DatasetError(f"dataset columns with wrong dtypes: {'; '.join(wrong)}")

    for column, allowed in (("condition", CONDITIONS), ("source", SOURCES)):
        bad = ~df[column].isin(allowed)
        if bad.any():
            values = sorted(set(df.loc[bad, column]))
            raise DatasetError(
                f"column {column!r} has {int(bad.sum())} row(s) with unknown value(s) {values}; "
                f"expected one of {', '.join(allowed)}"
            )
    sources = df.groupby("object", sort=False, observed=True)["source"].nunique()
    if (sources > 1).any():
        raise DatasetError(
            f"object(s) listed under both sources: {short_list(list(sources.index[sources > 1]))}; "
            "expected one source per object"
        )
    duplicated = df.duplicated(list(KEY_COLUMNS), keep=False)
    if duplicated.any():
        first = df.loc[duplicated, list(KEY_COLUMNS)].iloc[0].tolist()
        raise DatasetError(
            f"{int(duplicated.sum())} rows share an (object, condition, trial) with another row, e.g. {first}; "
            "expected one row per trial"
        )
    ok = df["status"] == "ok"
    values = df.loc[ok, list(FEATURE_COLUMNS)].to_numpy(dtype=float)
    bad_cells = ~np.isfinite(values)
    if bad_cells.any():
        per_column = bad_cells.sum(axis=0)
        columns = [f"{c} ({int(k)} rows)" for c, k in zip(FEATURE_COLUMNS, per_column) if k]
        raise DatasetError(
            f"NaN or infinite features in {int(bad_cells.any(axis=1).sum())} ok row(s), column(s) "
            f"{short_list(columns)}; expected finite features wherever status is 'ok'"
        )
