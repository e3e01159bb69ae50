"""Checks of what a user types into the web UI; each refusal says what was expected and what arrived.

Every function takes the raw widget value (usually a string) and returns the parsed value or raises
`workbench.core.errors.ConfigError` (or `UnknownObjectError`), whose message the UI shows as it is.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from workbench.web.access import confine
from workbench.core.errors import ConfigError, DatasetError, UnknownObjectError
from workbench.protocol.results import CONDITIONS
from workbench.data.schema import DATASET_SUFFIXES

#: Playback speeds offered (label -> simulated seconds per wall second).
SPEEDS: dict[str, float] = {
    "real time (1x)": 1.0,
    "0.25x (slow motion)": 0.25,
    "0.5x": 0.5,
    "2x": 2.0,
    "4x": 4.0,
    "as fast as simulated": math.inf,
}
#: Condition choices of the batch form.
BATCH_CONDITIONS: dict[str, tuple[str, ...]] = {
    "both": CONDITIONS,
    "stabilized": ("stabilized",),
    "benchmark": ("benchmark",),
}
#: Seeds up to 2^32 - 1: the range of a dataset's trial seeds (`workbench.data.dataset.trial_seed`), so any trial of
#: a dataset can be replayed here.
MAX_SEED = 2**32 - 1
MAX_TRIALS = 1000


def _text(value: Any) -> str:
    return "" if value is None else str(value).strip()


def parse_int(name: str, value: Any, *, minimum: int, maximum: int) -> int:
    """An integer typed as text (or a number), in [minimum, maximum].

    Raises:
        ConfigError: not a whole number, or out of range.
    """
    if isinstance(value, bool):
        raise ConfigError(f"{name} must be a whole number; got {value!r}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        number = float(value)
        if not math.isfinite(number) or number != int(number):
            raise ConfigError(f"{name} must be a whole number; got {value!r}")
        result = int(number)
    else:
        text = _text(value)
        if not re.fullmatch(r"[+-]?\d+", text):
            got = repr(text) if text else "an empty field"
            raise ConfigError(f"{name} must be a whole number; got {got}")
        result = int(text)
    if not minimum <= result <= maximum:
        raise ConfigError(f"{name} must be between {minimum} and {maximum}; got {result}")
    return result


def parse_seed(value: Any) -> int:
    """A trial or collection seed: a whole number in [0, 2^32 - 1]."""
    return parse_int("seed", value, minimum=0, maximum=MAX_SEED)


def parse_trials(value: Any) -> int:
    """Trials per object and condition: a whole number in [1, 1000]."""
    return parse_int("trials", value, minimum=1, maximum=MAX_TRIALS)


def parse_workers(value: Any) -> int:
    """Worker processes of a batch: 1 .. the number of CPUs."""
    return parse_int("workers", value, minimum=1, maximum=max(1, os.cpu_count() or 1))


def parse_object(value: Any, known: Sequence[str]) -> str:
    """An object key the catalog lists."""
    key = _text(value)
    if key not in known:
        raise UnknownObjectError(key, known)
    return key


def parse_condition(value: Any) -> str:
    text = _text(value)
    if text not in CONDITIONS:
        raise ConfigError(f"unknown condition {text!r}; expected one of {', '.join(CONDITIONS)}")
    return text


def parse_speed(value: Any) -> float:
    """A playback speed label of `SPEEDS` -> simulated seconds per wall second."""
    text = _text(value)
    if text not in SPEEDS:
        raise ConfigError(f"unknown speed {text!r}; expected one of {', '.join(SPEEDS)}")
    return SPEEDS[text]


def parse_objects(value: Any, catalog: Any) -> tuple[str, ...]:
    """A batch's objects: "all", "ycb", "extra", or comma-separated keys -> keys (catalog order for groups).

    Raises:
        ConfigError: an empty selection or a key named twice.
        UnknownObjectError: a key the catalog does not list.
    """
    text = _text(value)
    if not text:
        raise ConfigError("objects: choose 'all', 'ycb', 'extra' or type object keys separated by commas; "
                          "got nothing")
    return tuple(spec.key for spec in catalog.select(text))


def parse_batch_conditions(value: Any) -> tuple[str, ...]:
    text = _text(value)
    if text not in BATCH_CONDITIONS:
        raise ConfigError(f"unknown conditions {text!r}; expected one of {', '.join(BATCH_CONDITIONS)}")
    return BATCH_CONDITIONS[text]


def parse_dataset_path(value: Any, *, base: Path | None = None, within: Sequence[Path] | None = None,
                       also: Sequence[Path] = ()) -> Path:
    """An existing dataset file (.parquet or .csv, or a dataset directory), relative paths from `base`.

    Args:
        value: the typed path.
        base: the directory of relative paths (None: the working directory).
        within: the directories the path must lie in (None: anywhere), checked before the path is looked at.
        also: files allowed outside `within`.

    Raises:
        DatasetError: empty, missing, or not a dataset file.
        AccessError: outside `within` (nothing is said about whether it exists).
    """
    text = _text(value)
    if not text:
        raise DatasetError("dataset: type the path of a .parquet or .csv file (or collect one in the batch tab)")
    path = Path(text).expanduser()
    if not path.is_absolute() and base is not None:
        path = base / path
    if within is not None:
        path = confine(path, within, also=also)
    if not path.exists():
        raise DatasetError(f"dataset {str(path)!r} does not exist")
    if path.is_file() and path.suffix.lower() not in DATASET_SUFFIXES:
        raise DatasetError(f"dataset {str(path)!r} is not a .parquet or .csv file")
    return path
