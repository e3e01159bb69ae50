"""Live recognition in the Trial tab: the top objects of the trial just run, after each phase, from a dataset.

- `RecognizerCache`: one `workbench.learning.recognition.Recognizer` per dataset and condition, fitted in a background
  thread (a fit takes seconds), once per dataset file (its path, size and modification time); every tab that
  uses the same dataset shares it.
- `recognition_markdown`: the panel of one trial: for each phase that has ended (stabilize, squeeze, wrap) the
  feature set it completed and the top 5 objects with their scores; it says plainly when the trial's object
  or condition is not in the dataset.

The phase features come from the trial worker (`workbench.web.trial_worker.TrialRecording.phase_features`), shown once the
playback reaches the end of their phase. Nothing here imports viser (tests/test_web_live.py).
"""

from __future__ import annotations

import collections
import os
import threading
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from workbench.core.errors import ConfigError, WorkbenchError
from workbench.protocol.features import FEATURE_SET_SYMBOLS, FEATURE_SETS
from workbench.learning.recognition import PHASE_FEATURE_SETS, Recognizer
from workbench.protocol.results import CONDITIONS

TOP_K = 5

FitState = Literal["fitting", "ready", "failed"]


@dataclass
class FittedDataset:
    """The recognizers of one dataset file, or why there are none (yet).

    Attributes:
        path: the dataset file.
        state: "fitting", "ready" or "failed".
        message: why it failed ("" otherwise).
        recognizers: condition -> fitted `Recognizer` (conditions with fewer than 2 objects are left out).
        skipped: condition -> why it has no recognizer.
        fit_s: wall time of loading and fitting (s).
    """

    path: Path
    state: FitState = "fitting"
    message: str = ""
    recognizers: dict[str, Recognizer] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    fit_s: float = 0.0
    _done: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def labels(self) -> tuple[str, ...]:
        """Every object some condition's recognizer knows, sorted."""
        return tuple(sorted({o for r in self.recognizers.values() for o in r.labels}))

    def wait(self, timeout_s: float) -> bool:
        """Block until the fit ended; returns whether it did within `timeout_s`."""
        return self._done.wait(timeout_s)

    def describe(self) -> str:
        """One line for the panel: which dataset, how many objects, per condition."""
        name = f"`{self.path}`"
        if self.state == "fitting":
            return f"Fitting the recognizer on {name} …"
        if self.state == "failed":
            return f"⚠ No recognizer for {name}: {self.message}"
        parts = [f"{c}: {len(r.labels)} objects, {sum(r.n_trials.values())} ok trials"
                 for c, r in self.recognizers.items()]
        parts += [f"{c}: none ({why})" for c, why in self.skipped.items()]
        return f"Recognizer fitted on {name} ({'; '.join(parts)}; {self.fit_s:.1f} s)."


def _fit(entry: FittedDataset, load: Any) -> None:
    t0 = time.perf_counter()
    try:
        df = load(entry.path)
        for condition in CONDITIONS:
            if not (df["condition"] == condition).any():
                entry.skipped[condition] = "no trials in this condition"
                continue
            try:
                entry.recognizers[condition] = Recognizer.fit(df, condition=condition)
            except WorkbenchError as exc:
                entry.skipped[condition] = str(exc)
        if entry.recognizers:
            entry.state = "ready"
        else:
            entry.state = "failed"
            entry.message = "; ".join(f"{c}: {why}" for c, why in entry.skipped.items())
    except WorkbenchError as exc:
        entry.state, entry.message = "failed", str(exc)
    except Exception as exc:  # noqa: BLE001 - the panel says what went wrong, the server goes on
        traceback.print_exc()
        entry.state, entry.message = "failed", f"{type(exc).__name__}: {exc}"
    finally:
        entry.fit_s = time.perf_counter() - t0
        entry._done.set()


class RecognizerCache:
    """Recognizers per dataset, each fitted once, in a background thread.

    Args:
        load: reads a dataset path into a validated DataFrame (default `workbench.data.schema.read_dataset`).
        max_datasets: datasets kept (the least recently requested is forgotten first; a tab still using it
            keeps its own reference).
    """

    def __init__(self, *, load: Any = None, max_datasets: int = 8):
        if load is None:
            from workbench.data.schema import read_dataset as load
        if max_datasets < 1:
            raise ConfigError.out_of_range("max_datasets", max_datasets, ">= 1")
        self._load = load
        self.max_datasets = max_datasets
        self._lock = threading.Lock()
        self._entries: collections.OrderedDict[tuple[str, int, int], FittedDataset] = collections.OrderedDict()
        self.fits = 0  # fits started, for the tests and the log

    @staticmethod
    def _key(path: Path) -> tuple[str, int, int]:
        real = os.path.realpath(path)
        try:
            st = os.stat(real)
            return real, st.st_size, st.st_mtime_ns
        except OSError:
            return real, -1, -1

    def request(self, path: str | os.PathLike) -> FittedDataset:
        """The recognizers of a dataset: the cached ones, or a fit started now in a background thread."""
        p = Path(path)
        key = self._key(p)
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None:
                self._entries.move_to_end(key)
                return entry
            entry = FittedDataset(path=p)
            self._entries[key] = entry
            while len(self._entries) > self.max_datasets:
                self._entries.popitem(last=False)
            self.fits += 1
        threading.Thread(target=_fit, args=(entry, self._load), name="recognizer-fit", daemon=True).start()
        return entry


def phase_top(entry: FittedDataset, condition: str, phase: str, features: Mapping[str, float]
              ) -> tuple[list[tuple[str, float]], str]:
    """The top objects after a phase, or why there are none.

    Returns:
        ([(object, score), ...] best first, "") or ([], the reason).
    """
    recognizer = entry.recognizers.get(condition)
    if recognizer is None:
        why = entry.skipped.get(condition, "no trials in this condition")
        return [], f"the dataset has no {condition} recognizer ({why})"
    try:
        return recognizer.after_phase(phase, features, k=TOP_K), ""
    except WorkbenchError as exc:
        return [], str(exc)


def recognition_markdown(entry: FittedDataset | None, *, object_key: str | None, condition: str,
                         phase_features: Mapping[str, Mapping[str, float]]) -> str:
    """The live recognition panel of one trial.

    Args:
        entry: the fitted dataset (None: no dataset evaluated or given yet).
        object_key: the trial's object (None: no trial yet).
        condition: the trial's condition.
        phase_features: phase -> the features available at its end, for the phases shown so far.

    Returns:
        Markdown: the dataset line, a plain warning if the object or condition is unknown to it, and one top-5
        table per phase.
    """
    if entry is None:
        return ("_Evaluate a dataset in the Results tab (or start the server with `--dataset`) to see the top "
                f"{TOP_K} objects after each phase here._")
    lines = [entry.describe()]
    if entry.state != "ready":
        return "\n\n".join(lines)
    if object_key is None:
        lines.append(f"_Run a trial: the top {TOP_K} appear after stabilize (Θ_grasp^init), squeeze (Θ_grasp) "
                     "and wrap (All)._")
        return "\n\n".join(lines)
    recognizer = entry.recognizers.get(condition)
    if recognizer is None:
        have = ", ".join(entry.recognizers)
        lines.append(f"⚠ **This dataset cannot recognize {condition} trials** "
                     f"({entry.skipped.get(condition, 'no trials in this condition')}); it has: {have}.")
        return "\n\n".join(lines)
    if object_key not in recognizer.labels:
        lines.append(f"⚠ **{object_key} is not in this dataset** ({condition}: {', '.join(recognizer.labels)}): "
                     "the recognizer can only name the objects it knows, so none of its answers can be right.")
    if not phase_features:
        lines.append(f"_the top {TOP_K} appear after stabilize (Θ_grasp^init), squeeze (Θ_grasp) and wrap (All)_")
    for phase, name in PHASE_FEATURE_SETS.items():
        features = phase_features.get(phase)
        if features is None:
            continue
        head = f"**After {phase}: {FEATURE_SET_SYMBOLS.get(name, name)}** ({len(FEATURE_SETS[name])} features)"
        top, why = phase_top(entry, condition, phase, features)
        if not top:
            lines.append(f"{head}: no answer: {why}")
            continue
        rows = [f"| {k} | {'**' + o + '** ✓' if o == object_key else o} | {s:+.3f} |"
                for k, (o, s) in enumerate(top, start=1)]
        lines.append(head + "\n\n| rank | object | score |\n|---:|---|---:|\n" + "\n".join(rows))
    return "\n\n".join(lines)
