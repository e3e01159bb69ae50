"""Kernel regularized least squares with an RBF kernel, one-vs-all, GURLS-style parameter selection.

The paper's classifier (Section II-D) is GURLS's `rls_dual` with the `paramsel_siglamho` selection. This
module restates it as a scikit-learn estimator:

- kernel K(x, x') = exp(-||x - x'||^2 / sigma^2) (GURLS convention: no factor 2, no gamma);
- targets coded +1 for the sample's class and -1 for every other class (one column per class);
- training solves (K + n * lam * I) c = Y, n the number of training samples (GURLS scales lambda by n);
- prediction is the class of the largest output.

When `sigma` and `lam` are not both given they are selected as GURLS does by default:

- a stratified hold-out of `holdout_fraction` (20 %) of each class, drawn from `random_state`;
- `n_sigma` (25) values geometric from the 1st percentile of the pairwise distances of the training set to the
  largest pairwise distance;
- for each sigma, one eigendecomposition K_tr = V diag(e) V^T of the hold-out training kernel, then `n_lambda`
  (20) values geometric from lmin to lmax = max(e), divided by the number m of hold-out training samples,
  with lmin = max(min(lmax * 1e-8, min(e)), 200 * sqrt(eps)) (GURLS's `paramsel_lambdaguesses`; the floor
  200 * sqrt(eps) ~ 2.98e-6 keeps the grid off the round-off eigenvalues of a numerically singular kernel);
  every lambda then costs only c = V diag(1 / (e + m * lam)) V^T Y;
- the pair with the best macro-averaged hold-out accuracy (mean over classes of per-class recall) wins; ties
  go to the larger lambda, then the larger sigma (the smoother model). GURLS takes the first maximum in its
  grid order (smallest sigma, smallest lambda) instead;
- the model is retrained on all the training data with the chosen pair.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils import check_random_state
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from workbench.core.errors import ConfigError

#: GURLS `opt.smallnumber`: the lambda grid starts no higher than lmax * SMALL_NUMBER.
SMALL_NUMBER = 1e-8
#: GURLS's legacy eigenvalue floor for the lambda grid, 200 * sqrt(machine epsilon) ~ 2.98e-6.
EIGENVALUE_FLOOR = 200.0 * np.sqrt(np.finfo(float).eps)
#: GURLS takes sigma_min at this percentile of the pairwise distances.
SIGMA_MIN_PERCENTILE = 1.0


def squared_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise squared Euclidean distances, clipped at 0 against round-off.

    Args:
        a: points, shape (n_a, d).
        b: points, shape (n_b, d).

    Returns:
        ||a_i - b_j||^2, shape (n_a, n_b).
    """
    sq = np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :] - 2.0 * (a @ b.T)
    np.maximum(sq, 0.0, out=sq)
    return sq


def rbf_kernel_gurls(sq_dist: np.ndarray, sigma: float) -> np.ndarray:
    """The GURLS RBF kernel exp(-d^2 / sigma^2) from squared distances (any shape)."""
    return np.exp(-sq_dist / (sigma * sigma))


def sigma_guesses(sq_dist: np.ndarray, n_sigma: int) -> np.ndarray:
    """GURLS's sigma grid: geometric from the 1st percentile of pairwise distances to the largest.

    The percentile is taken over the strict lower triangle of the distance matrix as GURLS does (MATLAB index
    round(0.01 * count + 0.5)). Where GURLS falls back to machine epsilon when that distance is 0 (many
    duplicate samples), we take the same percentile of the positive distances instead, and sigma = 1 when all
    points coincide; a grid starting at 2e-16 would waste most of its values on a kernel equal to I.

    Args:
        sq_dist: squared pairwise distances of the training set, shape (n, n).
        n_sigma: number of values.

    Returns:
        Increasing kernel widths, shape (n_sigma,), in the units of the features.
    """
    n = sq_dist.shape[0]
    lower = sq_dist[np.tril_indices(n, k=-1)]
    if lower.size == 0 or not np.any(lower > 0):
        return np.ones(n_sigma)
    lower = np.sort(lower)

    def percentile(values: np.ndarray) -> float:
        index = min(int(np.floor(SIGMA_MIN_PERCENTILE / 100.0 * values.size)), values.size - 1)
        return float(values[index])

    d_min = percentile(lower)
    if d_min <= 0:
        d_min = percentile(lower[lower > 0])
    sigma_min, sigma_max = np.sqrt(d_min), np.sqrt(float(lower[-1]))
    if n_sigma == 1:
        return np.array([sigma_max])
    return sigma_min * (sigma_max / sigma_min) ** (np.arange(n_sigma) / (n_sigma - 1))


def lambda_guesses(eigenvalues: np.ndarray, n_samples: int, n_lambda: int) -> np.ndarray:
    """GURLS's lambda grid (`paramsel_lambdaguesses`): geometric over the kernel's eigenvalue range, / n.

    Args:
        eigenvalues: eigenvalues of the training kernel, shape (n_samples,).
        n_samples: number of training samples the kernel was built on.
        n_lambda: number of values.

    Returns:
        Increasing regularization parameters, shape (n_lambda,) (dimensionless; the solve uses n * lam).
    """
    l_max = float(np.max(eigenvalues))
    l_min = max(min(l_max * SMALL_NUMBER, float(np.min(eigenvalues))), EIGENVALUE_FLOOR)
    l_max = max(l_max, l_min)
    powers = np.linspace(0.0, 1.0, n_lambda)
    return l_min * (l_max / l_min) ** powers / n_samples


def stratified_holdout(
    y_index: np.ndarray, *, fraction: float, rng: np.random.RandomState
) -> tuple[np.ndarray, np.ndarray]:
    """Split sample indices into training and hold-out parts, class by class.

    Each class with n_c samples gives round(fraction * n_c) samples to the hold-out, at least 1 when n_c >= 2
    and never all of them, so every class stays in the training part.

    Args:
        y_index: class index of each sample, shape (n,).
        fraction: share of each class held out, in (0, 1).
        rng: the random state that draws the split.

    Returns:
        (train, holdout) sorted sample indices.
    """
    train: list[np.ndarray] = []
    hold: list[np.ndarray] = []
    for c in np.unique(y_index):
        members = np.flatnonzero(y_index == c)
        n_c = members.size
        n_hold = int(np.floor(fraction * n_c + 0.5))
        n_hold = min(max(n_hold, 1 if n_c >= 2 else 0), n_c - 1)
        perm = members[rng.permutation(n_c)]
        hold.append(perm[:n_hold])
        train.append(perm[n_hold:])
    return np.sort(np.concatenate(train)), np.sort(np.concatenate(hold))


def macro_accuracy(predicted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Macro-averaged accuracy (mean over classes of per-class recall), GURLS's `perf_macroavg`.

    Args:
        predicted: predicted class indices, shape (..., n).
        truth: true class indices, shape (n,).

    Returns:
        Accuracy in [0, 1], shape (...).
    """
    hits = predicted == truth
    per_class = [hits[..., truth == c].mean(axis=-1) for c in np.unique(truth)]
    return np.mean(per_class, axis=0)


class KernelRLSClassifier(ClassifierMixin, BaseEstimator):
    """One-vs-all kernel regularized least squares with the GURLS RBF kernel and hold-out selection.

    (`ClassifierMixin` comes before `BaseEstimator`, the order scikit-learn requires.)

    Args:
        sigma: kernel width (feature units). None: selected on the hold-out.
        lam: regularization (dimensionless; the system solved is K + n * lam * I). None: selected.
            When both are given nothing is selected.
        n_sigma: number of sigma candidates when sigma is selected.
        n_lambda: number of lambda candidates when lam is selected.
        holdout_fraction: share of each class held out for the selection, in (0, 1).
        random_state: seed (or RandomState) of the hold-out split.

    Attributes:
        classes_: the class labels, shape (n_classes,).
        X_fit_: the training inputs, shape (n, n_features).
        coef_: dual coefficients c, shape (n, n_classes).
        sigma_: the kernel width used.
        lam_: the regularization used.
        selection_scores_: macro-averaged hold-out accuracy of each candidate pair, shape (n_sigma, n_lambda)
            (1 along a fixed parameter), or None when both parameters were fixed.
        sigma_grid_: sigma candidates, shape (n_sigma,) (None when fixed).
        lambda_grid_: lambda candidates for each sigma, shape (n_sigma, n_lambda) (None when fixed).
        n_features_in_: number of features seen in fit.
    """

    def __init__(
        self,
        sigma: float | None = None,
        lam: float | None = None,
        n_sigma: int = 25,
        n_lambda: int = 20,
        holdout_fraction: float = 0.2,
        random_state: int | np.random.RandomState | None = 0,
    ):
        self.sigma = sigma
        self.lam = lam
        self.n_sigma = n_sigma
        self.n_lambda = n_lambda
        self.holdout_fraction = holdout_fraction
        self.random_state = random_state

    def _check_params(self) -> None:
        if self.sigma is not None and not (np.isfinite(self.sigma) and self.sigma > 0):
            raise ConfigError.out_of_range("sigma", self.sigma, "a positive finite width or None")
        if self.lam is not None and not (np.isfinite(self.lam) and self.lam > 0):
            raise ConfigError.out_of_range("lam", self.lam, "a positive finite regularization or None")
        for name in ("n_sigma", "n_lambda"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise ConfigError.out_of_range(name, value, "an integer >= 1")
        if not 0.0 < float(self.holdout_fraction) < 1.0:
            raise ConfigError.out_of_range("holdout_fraction", self.holdout_fraction, "a fraction in (0, 1)")

    def fit(self, X, y) -> "KernelRLSClassifier":
        """Select (sigma, lam) if not fixed, then train on all of (X, y).

        Args:
            X: inputs, shape (n, n_features).
            y: class labels, shape (n,).

        Returns:
            self.

        Raises:
            ConfigError: a parameter is out of range.
            ValueError: X or y malformed, fewer than 2 classes, or a selection with every class of 1 sample.
        """
        self._check_params()
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        self.classes_, y_index = np.unique(y, return_inverse=True)
        n_classes = self.classes_.size
        if n_classes < 2:
            raise ValueError(
                f"{type(self).__name__} needs samples of at least 2 classes; got 1 class ({self.classes_[0]!r})"
            )
        targets = -np.ones((y_index.size, n_classes))
        targets[np.arange(y_index.size), y_index] = 1.0
        sq = squared_distances(X, X)

        if self.sigma is not None and self.lam is not None:
            sigma, lam = float(self.sigma), float(self.lam)
            self.selection_scores_ = self.sigma_grid_ = self.lambda_grid_ = None
        else:
            sigma, lam = self._select(sq, targets, y_index)

        n = X.shape[0]
        self.coef_ = _solve_rls(rbf_kernel_gurls(sq, sigma), n * lam, targets)
        self.X_fit_ = X
        self.sigma_ = sigma
        self.lam_ = lam
        return self

    def _select(self, sq: np.ndarray, targets: np.ndarray, y_index: np.ndarray) -> tuple[float, float]:
        rng = check_random_state(self.random_state)
        train, hold = stratified_holdout(y_index, fraction=float(self.holdout_fraction), rng=rng)
        if hold.size == 0:
            raise ValueError(
                "hold-out selection needs a class with at least 2 samples; every class has 1 sample "
                "(give both sigma and lam to skip the selection)"
            )
        sigmas = np.array([float(self.sigma)]) if self.sigma is not None else sigma_guesses(sq, int(self.n_sigma))
        n_lam = 1 if self.lam is not None else int(self.n_lambda)
        m = train.size
        sq_tr, sq_ho = sq[np.ix_(train, train)], sq[np.ix_(hold, train)]
        y_tr, truth = targets[train], y_index[hold]
        scores = np.empty((sigmas.size, n_lam))
        lambdas = np.empty((sigmas.size, n_lam))
        for i, sigma in enumerate(sigmas):
            e, v = scipy.linalg.eigh(rbf_kernel_gurls(sq_tr, sigma), driver="evd", check_finite=False)
            np.maximum(e, 0.0, out=e)  # a PSD kernel: negative values are round-off
            lambdas[i] = [float(self.lam)] if self.lam is not None else lambda_guesses(e, m, n_lam)
            k_ho_v = rbf_kernel_gurls(sq_ho, sigma) @ v  # (h, m)
            vt_y = v.T @ y_tr  # (m, C)
            weights = 1.0 / (e[None, :] + m * lambdas[i][:, None])  # (L, m)
            outputs = k_ho_v[None, :, :] @ (weights[:, :, None] * vt_y[None, :, :])  # (L, h, C)
            scores[i] = macro_accuracy(outputs.argmax(axis=-1), truth)
        best = np.argwhere(scores >= scores.max() - 1e-12)
        # ties: the larger lambda, then the larger sigma (the smoother model)
        i, j = max(best, key=lambda ij: (lambdas[ij[0], ij[1]], sigmas[ij[0]]))
        self.selection_scores_ = scores
        self.sigma_grid_ = sigmas
        self.lambda_grid_ = lambdas
        return float(sigmas[i]), float(lambdas[i, j])

    def _outputs(self, X) -> np.ndarray:
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return rbf_kernel_gurls(squared_distances(X, self.X_fit_), self.sigma_) @ self.coef_

    def decision_function(self, X) -> np.ndarray:
        """The one-vs-all outputs.

        Args:
            X: inputs, shape (n, n_features).

        Returns:
            Shape (n, n_classes); for 2 classes shape (n,), the output of `classes_[1]` (positive means
            `classes_[1]`; the two columns are opposite, as the targets are).
        """
        outputs = self._outputs(X)
        return outputs[:, 1] if self.classes_.size == 2 else outputs

    def predict(self, X) -> np.ndarray:
        """The class of the largest output, shape (n,)."""
        outputs = self._outputs(X)
        if self.classes_.size == 2:
            return self.classes_[(outputs[:, 1] > 0).astype(int)]
        return self.classes_[np.argmax(outputs, axis=1)]


def _solve_rls(kernel: np.ndarray, ridge: float, targets: np.ndarray) -> np.ndarray:
    """Solve (K + ridge * I) c = Y; Cholesky, with an eigendecomposition if round-off defeats it."""
    system = kernel + ridge * np.eye(kernel.shape[0])
    try:
        factor = scipy.linalg.cho_factor(system, lower=True, check_finite=False)
        return scipy.linalg.cho_solve(factor, targets, check_finite=False)
    except np.linalg.LinAlgError:
        e, v = scipy.linalg.eigh(kernel)
        return v @ ((v.T @ targets) / (np.maximum(e, 0.0) + ridge)[:, None])
