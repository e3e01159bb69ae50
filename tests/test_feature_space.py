"""The feature-space projection (`workbench.learning.feature_space`): what it keeps, what it computes, its seed."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from conftest import OBJECTS, write_dataset
from workbench.core.errors import ConfigError
from workbench.data.schema import read_dataset
from workbench.learning.feature_space import project, trial_id
from workbench.protocol.features import FEATURE_SETS


@pytest.fixture(scope="module")
def df(tmp_path_factory):
    frame = read_dataset(write_dataset(tmp_path_factory.mktemp("fs") / "d.parquet", n_trials=5))
    frame.loc[(frame["object"] == "apple") & (frame["trial"] == 2), "status"] = "dropped"
    return frame


def test_every_ok_trial_has_a_point_and_failed_ones_none(df):
    space = project(df, feature_set="all", condition="stabilized")
    ok = df[(df["status"] == "ok") & (df["condition"] == "stabilized")]
    assert len(space.trial_ids) == len(ok) == space.xy.shape[0] == 4 * 5 - 1
    assert space.xy.shape == (len(ok), 2)
    assert "apple/stabilized/2" not in space.trial_ids
    assert set(space.objects) == set(OBJECTS)
    assert space.trial_ids[0] == trial_id(ok["object"].iloc[0], "stabilized", ok["trial"].iloc[0])
    both = project(df, feature_set="tau")
    assert len(both.trial_ids) == int((df["status"] == "ok").sum())


def test_pca_is_the_standardized_principal_plane(df):
    """The coordinates are those of a by-hand PCA of the standardized features (up to each axis' sign)."""
    space = project(df, feature_set="theta_grasp", condition="benchmark")
    rows = df[(df["status"] == "ok") & (df["condition"] == "benchmark")]
    X = rows[list(FEATURE_SETS["theta_grasp"])].to_numpy(float)
    Z = (X - X.mean(0)) / X.std(0)
    _, s, vt = np.linalg.svd(Z, full_matrices=False)
    by_hand = Z @ vt[:2].T
    for k in range(2):
        assert np.allclose(np.abs(space.xy[:, k]), np.abs(by_hand[:, k]), atol=1e-9)
    assert np.allclose(space.explained, s[:2] ** 2 / (s ** 2).sum())
    # the trials of one object sit together: each object's mean is nearer its own points than the others' are
    means = {o: space.xy[np.array(space.objects) == o].mean(0) for o in OBJECTS}
    spread = np.mean([np.linalg.norm(p - means[o]) for p, o in zip(space.xy, space.objects)])
    apart = np.mean([np.linalg.norm(means[a] - means[b]) for a in OBJECTS for b in OBJECTS if a < b])
    assert apart > spread


def test_same_data_same_coordinates(df):
    a, b = project(df, feature_set="all"), project(df, feature_set="all")
    assert np.array_equal(a.xy, b.xy)
    assert a.coordinates()[a.trial_ids[3]] == (float(a.xy[3, 0]), float(a.xy[3, 1]))


@pytest.mark.slow  # scikit-learn's t-SNE took 74 s on this busy 2-core machine, for 19 points
def test_tsne_is_seeded(df):
    a = project(df, feature_set="all", method="tsne", seed=4, condition="stabilized")
    b = project(df, feature_set="all", method="tsne", seed=4, condition="stabilized")
    assert np.array_equal(a.xy, b.xy) and a.explained is None and a.xy.shape == (19, 2)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"feature_set": "nope"}, "unknown feature set 'nope'; expected one of theta_grasp_init"),
    ({"feature_set": "all", "method": "umap"}, "unknown projection 'umap'; expected one of pca, tsne"),
    ({"feature_set": "all", "condition": "other"}, "unknown condition 'other'"),
    ({"feature_set": "all", "seed": -1}, "seed must be >= 0; got -1"),
])
def test_bad_arguments_are_named(df, kwargs, message):
    with pytest.raises(ConfigError, match=message):
        project(df, **kwargs)


def test_too_few_trials_is_refused(df):
    few = pd.concat([df[df["status"] == "ok"].head(2), df[df["status"] != "ok"]])
    with pytest.raises(ConfigError, match="at least 3 ok trials; the dataset has 2"):
        project(few, feature_set="all")
