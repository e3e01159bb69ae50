"""Files the workbench writes: atomically (a reader sees the old file or the new one, never a torn one), and
values converted to plain JSON types.

Every file the package writes for a user goes through `write_atomic` (datasets, parts and manifests, reports,
models, plots' JSON): a temporary file beside the target, fsynced, renamed over it with `os.replace`.
"""

from __future__ import annotations

import enum
import json
import math
import os
import secrets
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path, PurePath
from typing import Any

import numpy as np

#: Temporary files are `.<name>.<pid>.<random>` + this suffix, beside their target (`dataset` sweeps stale ones).
TMP_SUFFIX = ".tmp"


def _fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | os.PathLike, write: Callable[[Path], None], *, sync_dir: bool = True) -> Path:
    """Write through `write(tmp)` to a temp file beside `path`, fsync it, rename it over `path`.

    A reader sees the old file or the new one, never a torn one, whenever the writer dies.

    Args:
        path: the destination; its directory must exist.
        write: writes the whole content to the path it is given.
        sync_dir: also fsync the directory so the rename itself survives a power loss (a dataset's parts skip
            it: a part lost that way is simply redone).

    Returns:
        `path`, as a Path.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}{TMP_SUFFIX}")
    try:
        write(tmp)
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if sync_dir:
        _fsync_dir(path.parent)
    return path


def write_text_atomic(path: str | os.PathLike, text: str, *, sync_dir: bool = True) -> Path:
    """Write a UTF-8 text file atomically, creating its parent directories.

    Returns:
        `path`, as a Path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"), sync_dir=sync_dir)


def write_bytes_atomic(path: str | os.PathLike, content: bytes, *, sync_dir: bool = True) -> Path:
    """Write a binary file atomically, creating its parent directories.

    Returns:
        `path`, as a Path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(path, lambda tmp: tmp.write_bytes(content), sync_dir=sync_dir)


def write_json(data: Mapping[str, Any], path: str | os.PathLike) -> Path:
    """Write JSON atomically (indent 2, a final newline), creating the parent directories.

    Args:
        data: JSON-able mapping (NaN not allowed: pass it through `jsonable` first).
        path: destination.

    Returns:
        The written path.

    Raises:
        ValueError: `data` holds NaN or an infinity.
    """
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    return write_text_atomic(path, text)


def write_report(out_dir: str | os.PathLike, *, text_name: str, text: str, json_name: str, data: Mapping[str, Any],
                 plots: Callable[[Mapping[str, Any], Path], Iterable[Path]], echo: bool = True) -> list[Path]:
    """Write a report into a directory: its text, its JSON and its plots, each atomically, in that order.

    Args:
        out_dir: the directory (created if missing).
        text_name, text: the text file's name and content (a final newline is added).
        json_name, data: the JSON file's name and its JSON-able content (`write_json`).
        plots: writes the plots of `data` into the directory it is given and returns their paths.
        echo: print "wrote PATH" for each file as it is written (the commands' output).

    Returns:
        The paths written: the text, the JSON, then the plots.
    """
    out = Path(out_dir)
    written: list[Path] = []

    def wrote(path: Path) -> None:
        written.append(path)
        if echo:
            print(f"wrote {path}")

    write_text_atomic(out / text_name, text + "\n")
    wrote(out / text_name)
    wrote(write_json(data, out / json_name))
    for path in plots(data, out):
        wrote(path)
    return written


def jsonable(value: Any) -> Any:
    """`value` in plain JSON types, recursively; NaN and infinities become None (JSON has no NaN).

    Mappings become dicts with string keys; lists, tuples and numpy arrays lists; sets sorted lists; numpy
    scalars Python numbers; paths strings; enums their value. Also usable as `json.dumps(..., default=jsonable)`,
    which calls it only for what JSON cannot hold itself.

    Raises:
        TypeError: a value JSON cannot hold (an arbitrary object).
    """
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (set, frozenset)):
        return [jsonable(v) for v in sorted(value)]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, enum.Enum):
        return jsonable(value.value)
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as JSON")
