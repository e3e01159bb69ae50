"""Recognition of one trial as it runs: the top objects after each phase, from the features read so far.

    recognizer = Recognizer.fit(read_dataset("reproduce/dataset.parquet"))
    recognizer.after_phase("stabilize", result.features)   # [(object, score), ...] best first

A phase makes features available (paper, Section II-C): Theta_grasp^init after `stabilize`, Theta_grasp^fin and
tau after `squeeze`, Theta_wrap after `wrap`. Each phase is scored with the largest feature set it completes:
`stabilize` -> theta_grasp_init, `squeeze` -> theta_grasp, `wrap` -> all (`PHASE_FEATURE_SETS`). One model per
feature set, StandardScaler + kernel RLS as in the experiments (`workbench.learning.experiments`), fitted on every ok
trial of one condition; the score of an object is its kernel RLS output (the one-vs-all regression of +-1
targets: the predicted object has the largest).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from workbench.core.errors import ConfigError, DatasetError
from workbench.protocol.features import FEATURE_SETS, feature_matrix, feature_rows
from workbench.protocol.results import CONDITIONS

#: phase -> the feature set complete at its end.
PHASE_FEATURE_SETS: dict[str, str] = {"stabilize": "theta_grasp_init", "squeeze": "theta_grasp", "wrap": "all"}


@dataclass
class Recognizer:
    """Fitted models, one per feature set, over the objects of one condition.

    Attributes:
        condition: the condition whose ok trials trained the models.
        labels: the object keys, sorted.
        models: feature set -> fitted `Pipeline(StandardScaler, KernelRLSClassifier)`.
        n_trials: ok trials per object used for training.
    """

    condition: str
    labels: tuple[str, ...]
    models: dict[str, Any] = field(default_factory=dict)
    n_trials: dict[str, int] = field(default_factory=dict)

    @classmethod
    def fit(cls, df: pd.DataFrame, *, condition: str = "stabilized",
            feature_sets: Sequence[str] = tuple(dict.fromkeys(PHASE_FEATURE_SETS.values())),
            seed: int = 0) -> "Recognizer":
        """Fit one model per feature set on the ok trials of a condition.

        Args:
            df: a dataset of trials (`workbench.data.schema.validate_dataset`).
            condition: "stabilized" or "benchmark".
            feature_sets: names in `FEATURE_SETS`.
            seed: kernel RLS's hold-out seed.

        Raises:
            ConfigError: unknown condition or feature set.
            DatasetError: fewer than 2 objects with ok trials in that condition.
        """
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from threadpoolctl import threadpool_limits

        from workbench.data.schema import validate_dataset
        from workbench.learning.krls import KernelRLSClassifier

        if condition not in CONDITIONS:
            raise ConfigError(f"unknown condition {condition!r}; expected one of {', '.join(CONDITIONS)}")
        unknown = [f for f in feature_sets if f not in FEATURE_SETS]
        if unknown or not feature_sets:
            raise ConfigError.out_of_range("feature_sets", list(feature_sets),
                                           f"a non-empty subset of {', '.join(FEATURE_SETS)}")
        validate_dataset(df)
        ok = df[(df["status"] == "ok") & (df["condition"] == condition)]
        labels = tuple(sorted(str(o) for o in ok["object"].unique()))
        if len(labels) < 2:
            raise DatasetError(f"{len(labels)} object(s) with ok {condition} trials; expected at least 2 to "
                               "recognize between")
        y = ok["object"].astype(str).to_numpy()
        models = {}
        for name in feature_sets:
            model = make_pipeline(StandardScaler(), KernelRLSClassifier(random_state=seed))
            with threadpool_limits(limits=1, user_api="blas"):
                models[name] = model.fit(feature_matrix(ok, name), y)
        counts = ok["object"].astype(str).value_counts()
        return cls(condition=condition, labels=labels, models=models,
                   n_trials={o: int(counts[o]) for o in labels})

    def scores(self, features: Mapping[str, float], *, feature_set: str) -> list[tuple[str, float]]:
        """Every object's score for one trial's features, best first.

        Args:
            features: feature name -> value (e.g. `TrialResult.features`; extra names are ignored).
            feature_set: the model to use (one of `self.models`).

        Raises:
            ConfigError: a feature set without a model, or a feature of that set missing or not finite.
        """
        if feature_set not in self.models:
            raise ConfigError(f"no model for feature set {feature_set!r}; fitted: {', '.join(self.models)}")
        columns = FEATURE_SETS[feature_set]
        missing = [c for c in columns if c not in features or not np.isfinite(features[c])]
        if missing:
            shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
            raise ConfigError(f"feature set {feature_set!r} needs {len(columns)} finite features; missing or "
                              f"not finite: {shown}")
        model = self.models[feature_set]
        x = feature_rows([[float(features[c]) for c in columns]], columns)
        out = np.asarray(model.decision_function(x), float)
        classes = [str(c) for c in model[-1].classes_]
        values = np.stack([-out, out], axis=1)[0] if out.ndim == 1 else out[0]  # 2 classes: opposite outputs
        return sorted(zip(classes, values.tolist()), key=lambda item: -item[1])

    def top_k(self, features: Mapping[str, float], *, feature_set: str, k: int = 5) -> list[tuple[str, float]]:
        """The k best-scoring objects (fewer if there are fewer objects)."""
        if k < 1:
            raise ConfigError.out_of_range("k", k, "an integer >= 1")
        return self.scores(features, feature_set=feature_set)[:k]

    def after_phase(self, phase: str, features: Mapping[str, float], *, k: int = 5) -> list[tuple[str, float]]:
        """The top k objects once `phase` has ended, with the features it completed.

        Raises:
            ConfigError: a phase that completes no feature set (known: stabilize, squeeze, wrap).
        """
        if phase not in PHASE_FEATURE_SETS:
            raise ConfigError(f"phase {phase!r} completes no feature set; expected one of "
                              f"{', '.join(PHASE_FEATURE_SETS)}")
        return self.top_k(features, feature_set=PHASE_FEATURE_SETS[phase], k=k)
