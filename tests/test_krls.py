"""Kernel RLS: scikit-learn contract, equality with KernelRidge, GURLS grids and the selection."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.kernel_ridge import KernelRidge
from sklearn.utils.estimator_checks import parametrize_with_checks

from workbench.core.errors import ConfigError
from workbench.learning.krls import (
    EIGENVALUE_FLOOR,
    KernelRLSClassifier,
    lambda_guesses,
    macro_accuracy,
    sigma_guesses,
    squared_distances,
    stratified_holdout,
)


_CONTRACT = parametrize_with_checks([KernelRLSClassifier(), KernelRLSClassifier(sigma=2.0, lam=1e-3)]).mark
#: scikit-learn's checks that fit on thousands of samples (tens of seconds with the grid search): full suite only.
_SLOW_CHECKS = ("check_classifiers_train", "check_positive_only_tag_during_fit")


def _contract_param(estimator, check):
    slow = _CONTRACT.kwargs["ids"](check).startswith(_SLOW_CHECKS)
    return pytest.param(estimator, check, marks=pytest.mark.slow if slow else ())


@pytest.mark.parametrize(_CONTRACT.args[0], [_contract_param(*ec) for ec in _CONTRACT.args[1]],
                         ids=_CONTRACT.kwargs["ids"])
def test_sklearn_contract(estimator, check):
    check(estimator)


def _blobs(*, n_classes: int, per_class: int, d: int, spread: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    centres = rng.normal(scale=4.0, size=(n_classes, d))
    X = np.concatenate([c + spread * rng.normal(size=(per_class, d)) for c in centres])
    y = np.repeat(np.arange(n_classes), per_class)
    return X, y


def test_fixed_parameters_match_kernel_ridge_on_one_vs_all_targets():
    X, y = _blobs(n_classes=4, per_class=15, d=5, spread=1.5, seed=1)
    X_test, _ = _blobs(n_classes=4, per_class=5, d=5, spread=1.5, seed=2)
    sigma, lam = 2.7, 3e-3
    clf = KernelRLSClassifier(sigma=sigma, lam=lam).fit(X, y)
    targets = np.where(y[:, None] == np.arange(4)[None, :], 1.0, -1.0)
    n = X.shape[0]
    ridge = KernelRidge(alpha=n * lam, kernel="rbf", gamma=1.0 / sigma**2).fit(X, targets)
    np.testing.assert_allclose(clf.decision_function(X_test), ridge.predict(X_test), atol=1e-8, rtol=0)
    np.testing.assert_allclose(clf.coef_, ridge.dual_coef_, atol=1e-8, rtol=0)
    np.testing.assert_array_equal(clf.predict(X_test), np.argmax(ridge.predict(X_test), axis=1))
    assert clf.sigma_ == sigma and clf.lam_ == lam and clf.selection_scores_ is None


def test_binary_decision_is_the_second_class_output():
    X, y = _blobs(n_classes=2, per_class=20, d=3, spread=2.0, seed=3)
    labels = np.array(["apple", "orange"])[y]
    clf = KernelRLSClassifier(sigma=3.0, lam=1e-2).fit(X, labels)
    targets = np.where(y == 1, 1.0, -1.0)
    ridge = KernelRidge(alpha=X.shape[0] * 1e-2, kernel="rbf", gamma=1 / 9.0).fit(X, targets)
    np.testing.assert_allclose(clf.decision_function(X), ridge.predict(X), atol=1e-8, rtol=0)
    np.testing.assert_array_equal(clf.predict(X), np.where(ridge.predict(X) > 0, "orange", "apple"))


def test_selection_finds_a_good_model_on_separable_data():
    X_all, y_all = _blobs(n_classes=6, per_class=25, d=8, spread=0.8, seed=4)
    test = np.tile(np.arange(25) >= 15, 6)  # 15 training, 10 test samples per class
    X, y, X_test, y_test = X_all[~test], y_all[~test], X_all[test], y_all[test]
    clf = KernelRLSClassifier().fit(X, y)
    assert clf.selection_scores_.shape == (25, 20)
    assert clf.lambda_grid_.shape == (25, 20) and clf.sigma_grid_.shape == (25,)
    assert np.all(np.diff(clf.sigma_grid_) > 0) and np.all(np.diff(clf.lambda_grid_, axis=1) > 0)
    assert clf.selection_scores_.max() == 1.0
    assert clf.sigma_ in clf.sigma_grid_ and clf.lam_ in clf.lambda_grid_
    assert clf.score(X_test, y_test) >= 0.98


@pytest.mark.slow
def test_selection_is_close_to_the_best_of_its_grid_on_overlapping_classes():
    X_all, y_all = _blobs(n_classes=6, per_class=60, d=8, spread=3.0, seed=4)
    test = np.tile(np.arange(60) >= 15, 6)  # 15 training, 45 test samples per class
    X, y, X_test, y_test = X_all[~test], y_all[~test], X_all[test], y_all[test]
    clf = KernelRLSClassifier().fit(X, y)
    assert clf.selection_scores_.min() < clf.selection_scores_.max()  # the grid spans bad to good
    oracle = np.array(
        [
            [KernelRLSClassifier(sigma=s, lam=lam).fit(X, y).score(X_test, y_test) for lam in clf.lambda_grid_[i]]
            for i, s in enumerate(clf.sigma_grid_)
        ]
    )
    assert clf.score(X_test, y_test) >= oracle.max() - 0.03
    assert clf.score(X_test, y_test) >= np.median(oracle)


def test_selection_shapes_with_one_parameter_fixed():
    X, y = _blobs(n_classes=3, per_class=10, d=4, spread=1.0, seed=5)
    only_lam = KernelRLSClassifier(sigma=3.0, n_lambda=7).fit(X, y)
    assert only_lam.selection_scores_.shape == (1, 7) and only_lam.sigma_ == 3.0
    only_sigma = KernelRLSClassifier(lam=1e-3, n_sigma=9).fit(X, y)
    assert only_sigma.selection_scores_.shape == (9, 1) and only_sigma.lam_ == 1e-3


def test_selection_ties_prefer_the_larger_lambda_then_sigma():
    X, y = _blobs(n_classes=3, per_class=20, d=4, spread=0.2, seed=6)  # trivially separable: many ties
    clf = KernelRLSClassifier(n_sigma=8, n_lambda=6).fit(X, y)
    best = clf.selection_scores_ == clf.selection_scores_.max()
    assert clf.lam_ == clf.lambda_grid_[best].max()
    tied_lams = np.isclose(clf.lambda_grid_, clf.lam_, rtol=0, atol=0) & best
    assert clf.sigma_ == clf.sigma_grid_[np.nonzero(tied_lams)[0]].max()


def test_same_seed_same_model_and_different_seed_different_split():
    X, y = _blobs(n_classes=4, per_class=12, d=3, spread=2.5, seed=7)
    a = KernelRLSClassifier(random_state=3).fit(X, y)
    b = KernelRLSClassifier(random_state=3).fit(X, y)
    np.testing.assert_array_equal(a.selection_scores_, b.selection_scores_)
    np.testing.assert_array_equal(a.coef_, b.coef_)
    c = KernelRLSClassifier(random_state=4).fit(X, y)
    assert not np.array_equal(a.selection_scores_, c.selection_scores_)


def test_sigma_grid_follows_gurls_percentiles():
    rng = np.random.default_rng(8)
    X = rng.normal(size=(30, 3))
    sq = squared_distances(X, X)
    grid = sigma_guesses(sq, 25)
    lower = np.sort(sq[np.tril_indices(30, -1)])
    # MATLAB: D(round(0.01 * numel(D) + 0.5)), 1-based
    expected_min = np.sqrt(lower[int(np.floor(0.01 * lower.size + 1.0)) - 1])
    assert grid[0] == pytest.approx(expected_min)
    assert grid[-1] == pytest.approx(np.sqrt(lower[-1]))
    np.testing.assert_allclose(grid[1:] / grid[:-1], (grid[-1] / grid[0]) ** (1 / 24))
    # duplicates: the 1st percentile of the positive distances, never 0
    dup = np.repeat(X[:3], 20, axis=0)
    assert sigma_guesses(squared_distances(dup, dup), 5)[0] > 0


def test_lambda_grid_floor_and_range():
    e = np.array([1e-14, 0.5, 3.0, 40.0])
    grid = lambda_guesses(e, 4, 20)
    assert grid[0] == pytest.approx(EIGENVALUE_FLOOR / 4)
    assert grid[-1] == pytest.approx(40.0 / 4)
    e_well = np.array([0.2, 1.0, 2.0])
    # min(lmax * 1e-8, e_min) = 2e-8 is still below the floor
    assert lambda_guesses(e_well, 3, 5)[0] == pytest.approx(EIGENVALUE_FLOOR / 3)


def test_stratified_holdout_keeps_every_class_in_training():
    y = np.repeat(np.arange(4), [15, 3, 2, 1])
    train, hold = stratified_holdout(y, fraction=0.2, rng=np.random.RandomState(0))
    assert np.intersect1d(train, hold).size == 0 and train.size + hold.size == y.size
    assert [int(np.sum(y[hold] == c)) for c in range(4)] == [3, 1, 1, 0]
    assert set(y[train]) == {0, 1, 2, 3}


def test_macro_accuracy_weights_classes_equally():
    truth = np.array([0, 0, 0, 0, 1])
    assert macro_accuracy(np.array([0, 0, 0, 0, 0]), truth) == pytest.approx(0.5)
    assert macro_accuracy(np.array([[0, 0, 0, 0, 1], [1, 1, 1, 1, 1]]), truth).tolist() == [1.0, 0.5]


def test_bad_parameters_and_unfitted_use_raise():
    X, y = _blobs(n_classes=2, per_class=5, d=2, spread=1.0, seed=9)
    with pytest.raises(ConfigError, match="sigma"):
        KernelRLSClassifier(sigma=-1.0).fit(X, y)
    with pytest.raises(ConfigError, match="holdout_fraction"):
        KernelRLSClassifier(holdout_fraction=1.0).fit(X, y)
    with pytest.raises(ValueError, match="1 class"):
        KernelRLSClassifier().fit(X, np.zeros(len(X)))
    with pytest.raises(ValueError, match="every class has 1 sample"):
        KernelRLSClassifier().fit(X[:3], [0, 1, 2])
    with pytest.raises(NotFittedError):
        KernelRLSClassifier().predict(X)
