"""Figures of the recognition experiments, drawn from `EvaluationReport.to_dict()` (or its saved JSON).

Matplotlib's Agg canvas is used directly (no pyplot, no global backend state). Files written by `write_plots`:

- `accuracy_bars.png`: stabilized versus benchmark per feature set, std error bars (the paper's Fig. 5), the
  paper's values as markers;
- `confusion_stabilized_<feature set>.png` for every feature set, and `confusion_benchmark_all.png`
  (the paper's Fig. 4), row-normalized, off-diagonal counts written in the cells;
- `accuracy_vs_training_trials.png`: accuracy versus training trials per object, mean +- std (Fig. 6).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from workbench.core.errors import DatasetError
from workbench.protocol.features import FEATURE_SET_TEX

BARS_NAME = "accuracy_bars.png"
CURVE_NAME = "accuracy_vs_training_trials.png"
COLOURS = {"stabilized": "#1f77b4", "benchmark": "#d62728"}


def confusion_name(condition: str, feature_set: str) -> str:
    """File name of a confusion matrix plot, e.g. `confusion_stabilized_all.png`."""
    return f"confusion_{condition}_{feature_set}.png"


def _save(fig: Figure, path: str | os.PathLike) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(p, dpi=130)
    return p


def plot_accuracy_bars(report: Mapping[str, Any], path: str | os.PathLike) -> Path:
    """Bar chart of the mean fold accuracy per feature set and condition, std error bars.

    Args:
        report: `EvaluationReport.to_dict()`.
        path: PNG to write.

    Returns:
        The written path.
    """
    names = list(report["settings"]["feature_sets"])
    conditions = [c for c in ("stabilized", "benchmark") if c in report]
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.add_subplot()
    x = np.arange(len(names))
    width = 0.8 / max(len(conditions), 1)
    paper = report.get("paper", {}).get("table_i", {})
    for k, condition in enumerate(conditions):
        means = [100 * report[condition][n]["mean"] for n in names]
        stds = [100 * (report[condition][n]["std"] or 0.0) for n in names]
        offset = (k - (len(conditions) - 1) / 2) * width
        ax.bar(x + offset, means, width, yerr=stds, capsize=3, color=COLOURS.get(condition), label=condition)
        ref = [(i, 100 * paper[condition][n][0]) for i, n in enumerate(names) if n in paper.get(condition, {})]
        if ref:
            ax.plot([x[i] + offset for i, _ in ref], [v for _, v in ref], "D", ls="none", mfc="white",
                    mec=COLOURS.get(condition), mew=1.5, ms=6, label=f"{condition} (paper)")
    ax.set_xticks(x, [FEATURE_SET_TEX.get(n, n) for n in names])
    ax.set_ylabel("accuracy (%)")
    ax.set_ylim(0, 122)
    ax.set_yticks(np.arange(0, 101, 20))
    ax.set_title(f"Recognition accuracy, {report['settings']['n_folds']}-fold cross-validation")
    ax.legend(loc="upper left", fontsize=7, ncols=2)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_confusion(confusion: Mapping[str, Any], *, title: str, path: str | os.PathLike) -> Path:
    """Row-normalized confusion matrix; off-diagonal counts are written in their cells.

    Args:
        confusion: {"labels": object keys (n,), "matrix": counts (n, n), row = true, column = predicted}.
        title: figure title.
        path: PNG to write.

    Returns:
        The written path.
    """
    labels = list(confusion["labels"])
    matrix = np.asarray(confusion["matrix"], dtype=float)
    if matrix.shape != (len(labels), len(labels)):
        raise DatasetError(f"confusion matrix of shape {matrix.shape}; expected ({len(labels)}, {len(labels)})")
    rows = matrix.sum(axis=1, keepdims=True)
    normalized = np.divide(matrix, rows, out=np.zeros_like(matrix), where=rows > 0)
    size = max(4.0, 0.28 * len(labels) + 2.0)
    fig = Figure(figsize=(size + 1.0, size))
    ax = fig.add_subplot()
    image = ax.imshow(normalized, cmap="Blues", vmin=0.0, vmax=1.0)
    fontsize = 8 if len(labels) <= 12 else 5
    ticks = np.arange(len(labels))
    ax.set_xticks(ticks, labels, rotation=90, fontsize=fontsize)
    ax.set_yticks(ticks, labels, fontsize=fontsize)
    for i, j in zip(*np.nonzero(matrix)):
        if i != j:
            ax.text(j, i, str(int(matrix[i, j])), ha="center", va="center", fontsize=fontsize, color="#b00000")
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    accuracy = np.trace(matrix) / max(matrix.sum(), 1.0)
    ax.set_title(f"{title} (accuracy {100 * accuracy:.1f} %)", fontsize=9)
    fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="fraction of the true object's trials")
    fig.tight_layout()
    return _save(fig, path)


def plot_curve(curve: Mapping[str, Any], path: str | os.PathLike) -> Path:
    """Accuracy versus training trials per object, one line per condition, mean +- std band.

    Args:
        curve: condition -> {"n_train", "mean", "std", "n_test_per_object", "repeats"} (report["curve"]).
        path: PNG to write.

    Returns:
        The written path.
    """
    fig = Figure(figsize=(6.0, 4.0))
    ax = fig.add_subplot()
    detail = ""
    for condition, c in curve.items():
        n = np.asarray(c["n_train"])
        mean, std = 100 * np.asarray(c["mean"]), 100 * np.asarray(c["std"])
        ax.plot(n, mean, "o-", color=COLOURS.get(condition), label=condition)
        ax.fill_between(n, mean - std, mean + std, color=COLOURS.get(condition), alpha=0.2)
        n_obj = f"{c['n_objects']} objects, " if "n_objects" in c else ""
        detail = f" ({n_obj}{c['n_test_per_object']} test trials/object, {c['repeats']} splits)"
    ax.set_xlabel("training trials per object")
    ax.set_ylabel("accuracy (%)")
    ax.set_ylim(0, 105)
    ax.set_title("Accuracy vs training set size, all features" + detail, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    return _save(fig, path)


def write_plots(report: Mapping[str, Any], out_dir: str | os.PathLike) -> list[Path]:
    """Write every figure of a report into a directory (names in the module docstring).

    Args:
        report: `EvaluationReport.to_dict()`.
        out_dir: directory, created if needed.

    Returns:
        The written paths.
    """
    out = Path(out_dir)
    written = [plot_accuracy_bars(report, out / BARS_NAME)]
    confusions = report.get("confusions", {})
    for name, confusion in confusions.get("stabilized", {}).items():
        written.append(
            plot_confusion(confusion, title=f"stabilized, {name}", path=out / confusion_name("stabilized", name))
        )
    if "all" in confusions.get("benchmark", {}):
        written.append(
            plot_confusion(
                confusions["benchmark"]["all"], title="benchmark, all", path=out / confusion_name("benchmark", "all")
            )
        )
    if report.get("curve"):
        written.append(plot_curve(report["curve"], out / CURVE_NAME))
    return written
