"""One trial of a dataset, named: `TrialId` (dataset, object, condition, trial), and its key "object/condition/trial".

The same id names a trial wherever one is reopened or cited: `workbench trial --from DATASET --object KEY
--condition C --trial N`, the evaluation JSON's per-trial predictions (`"trial_id": "<object>/<condition>/<trial>"`),
the web UI's address of a trial, and `workbench.data.reopen` (`rerun`, `replay`). `trial` is the value in the
dataset's `trial` column (0 .. trials-1 of a collection).

    tid = TrialId.parse_key("runs/d.parquet", "tennis_ball/stabilized/3")
    frame, row = tid.load()       # the dataset (validated, with its manifest) and the trial's row
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.core.errors import ConfigError, DatasetError
from workbench.data.schema import read_dataset
from workbench.protocol.results import CONDITIONS

__all__ = ["KEY_SEPARATOR", "TrialId"]

#: Separates object, condition and trial in a key ("tennis_ball/stabilized/3").
KEY_SEPARATOR = "/"


def _ranges(values: list[int]) -> str:
    """Sorted integers as ranges: [0, 1, 2, 5] -> "0-2, 5"."""
    out: list[str] = []
    start = prev = None
    for v in sorted(set(values)):
        if start is None:
            start = prev = v
        elif v == prev + 1:
            prev = v
        else:
            out.append(str(start) if start == prev else f"{start}-{prev}")
            start = prev = v
    if start is not None:
        out.append(str(start) if start == prev else f"{start}-{prev}")
    return ", ".join(out)


@dataclass(frozen=True)
class TrialId:
    """One trial of a dataset.

    Attributes:
        dataset: the dataset file (`workbench collect`'s `.parquet`).
        object: the object's catalog key.
        condition: "stabilized" or "benchmark".
        trial: the trial's index, the value in the dataset's `trial` column (>= 0).

    Raises (on construction):
        ConfigError: an empty object key or one holding the key separator "/", an unknown condition, or a trial
            index that is not an integer >= 0.
    """

    dataset: Path
    object: str
    condition: str
    trial: int

    def __post_init__(self) -> None:
        if not isinstance(self.dataset, Path):
            if not isinstance(self.dataset, (str, os.PathLike)):
                raise ConfigError.out_of_range("dataset", self.dataset, "a path to a dataset file")
            object.__setattr__(self, "dataset", Path(self.dataset))
        if not isinstance(self.object, str) or not self.object or KEY_SEPARATOR in self.object:
            raise ConfigError.out_of_range("object", self.object, f"a catalog key (text without {KEY_SEPARATOR!r})")
        if self.condition not in CONDITIONS:
            raise ConfigError(f"unknown condition {self.condition!r}; known: {', '.join(CONDITIONS)}")
        trial = self.trial
        if isinstance(trial, bool) or not isinstance(trial, int):
            try:
                as_int = int(trial)  # numpy integers, and floats that are whole numbers
            except (TypeError, ValueError):
                as_int = None
            if as_int is None or isinstance(trial, bool) or as_int != trial:
                raise ConfigError.out_of_range("trial", trial, "a trial index: an integer >= 0")
            object.__setattr__(self, "trial", as_int)
        if self.trial < 0:
            raise ConfigError.out_of_range("trial", self.trial, "a trial index: an integer >= 0")

    @property
    def key(self) -> str:
        """"object/condition/trial", e.g. "tennis_ball/stabilized/3" (the evaluation JSON's `trial_id`)."""
        return KEY_SEPARATOR.join((self.object, self.condition, str(self.trial)))

    @classmethod
    def parse_key(cls, dataset: str | os.PathLike[str], key: str) -> TrialId:
        """The id of trial `key` ("object/condition/trial") of `dataset`.

        Raises:
            ConfigError: `key` is not three parts "object/condition/trial" with a known condition and an integer
                trial index >= 0.
        """
        parts = key.split(KEY_SEPARATOR) if isinstance(key, str) else []
        if len(parts) != 3:
            raise ConfigError.out_of_range("trial_id", key, "'object/condition/trial', e.g. 'tennis_ball/stabilized/3'")
        object_key, condition, trial = parts
        if not trial.isdigit() or not trial.isascii():
            raise ConfigError(f"invalid setting trial_id={key!r}: the trial index {trial!r} is not an integer >= 0; "
                              "expected 'object/condition/trial', e.g. 'tennis_ball/stabilized/3'")
        return cls(Path(dataset), object_key, condition, int(trial))

    def check(self, frame: pd.DataFrame, *, need_manifest: bool = True) -> dict[str, Any]:
        """This trial's row of `frame` (a dataset as `read_dataset` returns it).

        Args:
            frame: the dataset.
            need_manifest: refuse a dataset without its collection manifest (`attrs["workbench"]`): without it the
                trial cannot be re-simulated (its config, seed and versions are unknown).

        Returns:
            The row, column -> value (plain Python numbers and text).

        Raises:
            DatasetError: no manifest (with `need_manifest`), the object or the condition is not in the dataset
                (the message lists those that are), or the trial index is not (it lists the indices there are).
        """
        where = str(self.dataset)
        if need_manifest and not isinstance(frame.attrs.get("workbench"), dict):
            raise DatasetError(
                f"dataset {where} carries no collection manifest (its config, seed and versions), so its trials "
                "cannot be reopened; expected a .parquet dataset written by `workbench collect` (a CSV copy or "
                "another table of trials has none)"
            )
        objects = sorted(set(frame["object"]))
        if self.object not in objects:
            raise DatasetError(f"object {self.object!r} is not in dataset {where}; it holds: {', '.join(objects)}")
        of_object = frame[frame["object"] == self.object]
        conditions = sorted(set(of_object["condition"]))
        if self.condition not in conditions:
            raise DatasetError(f"condition {self.condition!r} of object {self.object!r} is not in dataset {where}; "
                               f"it holds: {', '.join(conditions)}")
        of_condition = of_object[of_object["condition"] == self.condition]
        match = of_condition[of_condition["trial"] == self.trial]
        if match.empty:
            trials = [int(t) for t in of_condition["trial"]]
            raise DatasetError(
                f"trial {self.trial} of {self.object!r} ({self.condition}) is not in dataset {where}; its trials "
                f"are {_ranges(trials)}"
            )
        row = match.iloc[0].to_dict()
        return {k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()}

    def load(self, *, need_manifest: bool = True) -> tuple[pd.DataFrame, dict[str, Any]]:
        """Read the dataset (`read_dataset`) and this trial's row of it (`check`).

        Returns:
            (the dataset, the row).

        Raises:
            DatasetError: the dataset cannot be read, or `check` refuses.
        """
        frame = read_dataset(self.dataset)
        return frame, self.check(frame, need_manifest=need_manifest)
