"""The paper's 45-value feature vector: stable column names and the named feature sets.

[Theta_grasp_init (6), Theta_grasp_fin (6), Theta_wrap (9), tau (24)] (paper, Section II-C):
- encoder features are hall-effect joint angles in degrees, channel `<finger>_<k>` with k = 1 (proximal),
  2 (middle), 3 (distal) phalanx joint;
- tactile features are raw fingertip taxel responses in counts (0..255), taxel numbering as
  `fingertip_taxels.csv`, averaged over the squeeze's tactile window. The dataset keeps them in counts; the
  learning sees them as the iCub code does, standardized per trial (`normalize_tau`, `feature_matrix`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, Sequence, get_args

import numpy as np

from workbench.core.errors import ConfigError
from workbench.sim.hand_joints import ENCODER_CHANNELS, FINGERS, PHALANX_JOINTS  # the hand's 15 encoders

if TYPE_CHECKING:
    import pandas as pd

N_TAXELS = 12

GRASP_CHANNELS = tuple(c for c in ENCODER_CHANNELS if c.startswith(("thumb_", "middle_")))
WRAP_CHANNELS = tuple(c for c in ENCODER_CHANNELS if c.startswith(("index_", "ring_", "little_")))

THETA_GRASP_INIT = tuple(f"grasp_init_{c}_deg" for c in GRASP_CHANNELS)
THETA_GRASP_FIN = tuple(f"grasp_fin_{c}_deg" for c in GRASP_CHANNELS)
THETA_WRAP = tuple(f"wrap_{c}_deg" for c in WRAP_CHANNELS)
TAU = tuple(f"tau_{f}_{i:02d}_counts" for f in ("thumb", "middle") for i in range(N_TAXELS))

#: All 45 feature columns, in the paper's order.
FEATURE_COLUMNS: tuple[str, ...] = THETA_GRASP_INIT + THETA_GRASP_FIN + THETA_WRAP + TAU

FeatureSetName = Literal["theta_grasp_init", "theta_grasp", "theta_all", "tau", "all"]

#: The paper's feature sets (Tables I and II), as column lists.
FEATURE_SETS: dict[str, tuple[str, ...]] = {
    "theta_grasp_init": THETA_GRASP_INIT,
    "theta_grasp": THETA_GRASP_INIT + THETA_GRASP_FIN,
    "theta_all": THETA_GRASP_INIT + THETA_GRASP_FIN + THETA_WRAP,
    "tau": TAU,
    "all": FEATURE_COLUMNS,
}

#: How each feature set is written, in the paper's column order: in printed tables (ASCII), in plots (matplotlib
#: TeX), in the web UI (the paper's symbols in Unicode) and in its narrow side-panel tables.
FEATURE_SET_LABELS: dict[str, str] = {
    "theta_grasp_init": "Th_grasp_init",
    "theta_grasp": "Th_grasp",
    "theta_all": "Th_all",
    "tau": "tau",
    "all": "All",
}
FEATURE_SET_TEX: dict[str, str] = {
    "theta_grasp_init": r"$\Theta_{grasp}^{init}$",
    "theta_grasp": r"$\Theta_{grasp}$",
    "theta_all": r"$\Theta_{all}$",
    "tau": r"$\tau$",
    "all": "All",
}
FEATURE_SET_SYMBOLS: dict[str, str] = {
    "theta_grasp_init": "Θ_grasp^init",
    "theta_grasp": "Θ_grasp",
    "theta_all": "Θ_all",
    "tau": "τ",
    "all": "All",
}
FEATURE_SET_SHORT: dict[str, str] = {
    "theta_grasp_init": "Θ_g^init",
    "theta_grasp": "Θ_g",
    "theta_all": "Θ_all",
    "tau": "τ",
    "all": "All",
}

assert len(FEATURE_COLUMNS) == 45 and len(set(FEATURE_COLUMNS)) == 45

#: How tau enters the learning: "zscore", standardized within each trial (`normalize_tau`, the iCub code), or
#: "counts", as recorded.
TauNormalization = Literal["zscore", "counts"]
TAU_NORMALIZATIONS: tuple[str, ...] = get_args(TauNormalization)
_TAU_SET = frozenset(TAU)


def normalize_tau(counts) -> np.ndarray:
    """The 24 taxels of each trial (rows, shape (..., 24)) minus their mean, over their standard deviation.

    This is what the iCub code hands its classifier (`ICubUtil::normalizeVector` on the averaged taxel data,
    robotology/tactile-control): the pattern over the two fingertips, without the overall level that the grip
    force and each fingertip's gain set. A trial whose taxels are all equal maps to zeros.
    """
    counts = np.asarray(counts, dtype=float)
    centred = counts - counts.mean(axis=-1, keepdims=True)
    std = np.sqrt((centred**2).mean(axis=-1, keepdims=True))
    return np.divide(centred, std, out=np.zeros_like(centred), where=std > 0)


def feature_rows(X, columns: Sequence[str], *, tau: TauNormalization = "zscore") -> np.ndarray:
    """Feature rows (shape (n, len(columns))) as the learning sees them: the tau block normalized per trial
    (`tau="zscore"`) or left in counts ("counts"). A column list that holds tau holds all 24 of its taxels."""
    if tau not in TAU_NORMALIZATIONS:
        raise ConfigError(f"tau normalization {tau!r}; expected one of {', '.join(TAU_NORMALIZATIONS)}")
    X = np.array(X, dtype=float, ndmin=2)
    index = [i for i, c in enumerate(columns) if c in _TAU_SET]
    if index and tau == "zscore":
        if len(index) != len(TAU):
            raise ConfigError(f"{len(index)} of the {len(TAU)} tau columns; the per-trial normalization needs all")
        X[:, index] = normalize_tau(X[:, index])
    return X


def feature_matrix(frame: "pd.DataFrame", feature_set: str, *, tau: TauNormalization = "zscore") -> np.ndarray:
    """A feature set's matrix (trials x features) from a dataset's rows, as the learning sees it."""
    columns = FEATURE_SETS[feature_set]
    return feature_rows(frame[list(columns)].to_numpy(dtype=float), columns, tau=tau)

