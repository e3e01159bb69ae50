"""The feature space of a dataset in two dimensions: each ok trial's feature set projected onto a plane (PCA, or
t-SNE), for the UI's feature-space view.

A pure function (`project`): the dataset's rows, a feature set, a method and a seed in; one (x, y) per trial id
out. The features enter as the learning sees them (`workbench.protocol.features.feature_matrix`, tau z-scored
within each trial by default), then standardized (scikit-learn's `StandardScaler`) so that no joint or taxel
dominates by its units, as the cross-validation's pipeline does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd

from workbench.core.errors import ConfigError
from workbench.protocol.features import FEATURE_SETS, TAU_NORMALIZATIONS, TauNormalization, feature_matrix
from workbench.protocol.results import CONDITIONS

Method = Literal["pca", "tsne"]
METHODS: tuple[str, ...] = ("pca", "tsne")


def trial_id(object_key: str, condition: str, trial: int) -> str:
    """A dataset trial's id: "<object>/<condition>/<trial>" (the key columns of `workbench.data.schema`)."""
    return f"{object_key}/{condition}/{int(trial)}"


@dataclass(frozen=True)
class FeatureSpace:
    """The 2-D coordinates of a dataset's ok trials.

    Attributes:
        feature_set: the projected feature set (a name of `FEATURE_SETS`).
        method: "pca" or "tsne".
        seed: the seed of the projection (t-SNE's initialization; PCA's randomized solver is not used).
        trial_ids: one per point, "<object>/<condition>/<trial>", in the dataset's row order.
        objects: each point's object key, shape (n_trials,).
        xy: the coordinates, shape (n_trials, 2), in standardized feature units for PCA (arbitrary for t-SNE).
        explained: for PCA, the fraction of the standardized variance each axis explains, shape (2,); None for t-SNE.
    """

    feature_set: str
    method: str
    seed: int
    trial_ids: tuple[str, ...]
    objects: tuple[str, ...]
    xy: np.ndarray
    explained: np.ndarray | None

    def coordinates(self) -> dict[str, tuple[float, float]]:
        """trial id -> (x, y)."""
        return {t: (float(x), float(y)) for t, (x, y) in zip(self.trial_ids, self.xy)}


def project(df: pd.DataFrame, *, feature_set: str, method: Method = "pca", seed: int = 0,
            condition: str | None = None, tau: TauNormalization = "zscore") -> FeatureSpace:
    """Project a dataset's ok trials onto a plane.

    Args:
        df: one row per trial (a validated dataset, `workbench.data.schema.read_dataset`); failed rows are left out.
        feature_set: a name of `FEATURE_SETS` ("all", "tau", ...).
        method: "pca" (deterministic) or "tsne" (scikit-learn's TSNE, seeded; perplexity below the trial count).
        seed: the projection's seed (>= 0).
        condition: only this condition's trials (None: every condition; the two conditions' trials then share
            the plane).
        tau: how the taxels enter (`feature_matrix`).

    Returns:
        The coordinates per trial id.

    Raises:
        ConfigError: an unknown feature set, method, condition or tau normalization, a negative seed, or fewer
            than 3 ok trials to project.
    """
    if feature_set not in FEATURE_SETS:
        raise ConfigError(f"unknown feature set {feature_set!r}; expected one of {', '.join(FEATURE_SETS)}")
    if method not in METHODS:
        raise ConfigError(f"unknown projection {method!r}; expected one of {', '.join(METHODS)}")
    if condition is not None and condition not in CONDITIONS:
        raise ConfigError(f"unknown condition {condition!r}; expected one of {', '.join(CONDITIONS)} (or None: all)")
    if tau not in TAU_NORMALIZATIONS:
        raise ConfigError(f"tau normalization {tau!r}; expected one of {', '.join(TAU_NORMALIZATIONS)}")
    if int(seed) < 0:
        raise ConfigError(f"seed must be >= 0; got {seed}")
    rows = df[df["status"] == "ok"]
    if condition is not None:
        rows = rows[rows["condition"] == condition]
    if len(rows) < 3:
        where = f" in condition {condition!r}" if condition else ""
        raise ConfigError(f"the feature space needs at least 3 ok trials{where}; the dataset has {len(rows)}")
    from sklearn.preprocessing import StandardScaler

    X = StandardScaler().fit_transform(feature_matrix(rows, feature_set, tau=tau))
    explained = None
    if method == "pca":
        from sklearn.decomposition import PCA

        pca = PCA(n_components=2, svd_solver="full")
        xy = pca.fit_transform(X)
        explained = np.asarray(pca.explained_variance_ratio_, dtype=float)
        # a component's sign is arbitrary: fix it so that the largest loading is positive (same data, same plot)
        flip = np.sign(pca.components_[np.arange(2), np.abs(pca.components_).argmax(axis=1)])
        xy = xy * np.where(flip == 0, 1.0, flip)
    else:
        from sklearn.manifold import TSNE

        perplexity = float(min(30.0, max(1.0, (len(rows) - 1) / 3.0)))
        xy = TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=int(seed)).fit_transform(X)
    ids = tuple(trial_id(o, c, t) for o, c, t in zip(rows["object"], rows["condition"], rows["trial"]))
    return FeatureSpace(feature_set=feature_set, method=method, seed=int(seed), trial_ids=ids,
                        objects=tuple(str(o) for o in rows["object"]), xy=np.asarray(xy, dtype=float),
                        explained=explained)
