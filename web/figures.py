"""Text and pictures of the UI's panels, made without viser: object facts, the feature table, the accuracy
table beside the paper's, and the stable-grasp model's figure.

Markdown strings go into `gui.add_markdown`; images are RGB uint8 arrays for `gui.add_image`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from workbench.core.errors import WorkbenchError
from workbench.core.formatting import MISSING_MARKDOWN, number, percent_of
from workbench.objects.catalog import ObjectSpec
from workbench.protocol.features import (
    FEATURE_SET_SYMBOLS,
    FEATURE_SETS,
    GRASP_CHANNELS,
    THETA_GRASP_FIN,
    THETA_GRASP_INIT,
    THETA_WRAP,
    WRAP_CHANNELS,
)

PHASE_ORDER = ("approach", "stabilize", "squeeze", "wrap")


def settings_markdown(config: Any) -> str:
    """The trial settings in force (a `TrialConfig`, or None for the defaults), as read-only TOML in markdown."""
    from workbench.protocol.trial import TrialConfig
    from workbench.protocol.settings import to_toml

    config = TrialConfig() if config is None else config
    same = config == TrialConfig()
    head = ("Every trial and batch of this server runs with these settings (the defaults)." if same else
            "Every trial and batch of this server runs with these settings (from `--config`/`--catalog`).")
    return (f"{head} Set them with `workbench serve --config FILE.toml`; `workbench config` prints every field "
            f"with its unit.\n\n```toml\n{to_toml(config, comments=False)}```")


def facts_markdown(spec: ObjectSpec, *, notes_chars: int = 260) -> str:
    """The catalog's facts about an object, as a compact markdown table."""
    dims = ", ".join(f"{1000 * d:.0f}" for d in spec.dims_m)
    source = f"YCB `{spec.ycb_id}`" if spec.ycb_id else "extra (one of the paper's 9 soft objects)"
    notes = spec.notes if len(spec.notes) <= notes_chars else spec.notes[:notes_chars].rsplit(" ", 1)[0] + " …"
    rows = [
        ("source", source),
        ("paper's name", spec.paper_name or "–"),
        ("shape, size (mm)", f"{spec.shape}, {dims}"),
        ("grasp width", f"{1000 * spec.grasp_width_m:.0f} mm"),
        ("mass", f"{1000 * spec.mass_kg:.0f} g"),
        ("friction", f"{spec.friction:g}"),
        ("softness", f"{spec.softness} ({spec.contact_stiffness_n_per_m:,.0f} N/m)"),
    ]
    table = "\n".join(f"| {k} | {v} |" for k, v in rows)
    return f"**{spec.name}**\n\n| | |\n|---|---|\n{table}\n\n<small>{notes}</small>"


def phase_markdown(phase: str, t_s: float, duration_s: float | None, *, status: str | None = None) -> str:
    """The protocol's phases with the current one in bold, and the simulated time."""
    parts = [f"**▶ {p.upper()}**" if p == phase else p for p in PHASE_ORDER]
    if phase in ("open", "place"):
        parts.insert(0, f"**▶ {phase.upper()}**")
    clock = f"t = {t_s:.2f} s" + (f" of {duration_s:.2f} s" if duration_s else "")
    tail = f" · {status}" if status else ""
    return " › ".join(parts) + f"\n\n{clock}{tail}"


def features_markdown(summary: Mapping[str, Any]) -> str:
    """The trial's 45 features: the three encoder groups (degrees) and the 24 taxels (counts)."""
    features = summary.get("features") or {}
    if not features:
        return "_no features: the trial did not complete_"

    def fmt(name: str) -> str:
        return number(features.get(name), ".1f", missing=MISSING_MARKDOWN)

    out = ["**Θ_grasp (deg)**", "", "| joint | init | fin |", "|---|---:|---:|"]
    for ch, a, b in zip(GRASP_CHANNELS, THETA_GRASP_INIT, THETA_GRASP_FIN):
        out.append(f"| {ch} | {fmt(a)} | {fmt(b)} |")
    out += ["", "**Θ_wrap (deg)**", "", "| joint | angle |", "|---|---:|"]
    out += [f"| {ch} | {fmt(n)} |" for ch, n in zip(WRAP_CHANNELS, THETA_WRAP)]
    out += ["", "**τ (counts, squeezed)**", "", "| taxel | " + " | ".join(str(i) for i in range(12)) + " |",
            "|---|" + "---:|" * 12]
    for finger in ("thumb", "middle"):
        cells = [f"{features.get(f'tau_{finger}_{i:02d}_counts', float('nan')):.0f}" for i in range(12)]
        out.append(f"| {finger} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def accuracy_markdown(report: Mapping[str, Any]) -> str:
    """Tables I and II (accuracy %, mean ± std over the folds) beside the paper's, and the comparison."""
    names = list(report.get("settings", {}).get("feature_sets", FEATURE_SETS))
    paper = report.get("paper", {})
    out = []
    for title, ours, theirs in (("Table I: all objects", report, paper.get("table_i", {})),
                                ("Table II: YCB objects only", report.get("ycb_only", {}), paper.get("ycb_only", {}))):
        conditions = [c for c in ("stabilized", "benchmark") if c in ours]
        if not conditions:
            continue
        header = "| features | " + " | ".join(f"{c} | {c} (paper)" for c in conditions) + " |"
        out += [f"**{title}** (accuracy %)", "", header, "|---|" + "---:|" * (2 * len(conditions))]
        for n in names:
            cells = []
            for c in conditions:
                cells += [percent_of(ours[c].get(n), style="markdown"),
                          percent_of(theirs.get(c, {}).get(n), style="markdown")]
            out.append(f"| {FEATURE_SET_SYMBOLS.get(n, n)} | " + " | ".join(cells) + " |")
        out.append("")
    comparison = report.get("comparison") or {}
    if comparison:
        out += ["**Stabilized vs benchmark** (Fisher's exact test on pooled out-of-fold correctness)", "",
                "| features | difference (points) | Fisher p |", "|---|---:|---:|"]
        for n, c in comparison.items():
            diff = number(c.get("difference"), "+.1f", scale=100, missing=MISSING_MARKDOWN)
            p = number(c.get("fisher_exact_p", c.get("fisher_p")), ".2g", missing=MISSING_MARKDOWN)
            out.append(f"| {FEATURE_SET_SYMBOLS.get(n, n)} | {diff} | {p} |")
        out.append("")
    excluded = report.get("excluded", {}).get("n_rows", {})
    if excluded:
        out.append("Excluded (failed) trials: " + ", ".join(f"{c} {n}" for c, n in excluded.items()))
    for w in report.get("warnings", []):
        out.append(f"\n⚠ {w}")
    return "\n".join(out) if out else "_the report holds no accuracy table_"


def accuracy_summary_markdown(report: Mapping[str, Any]) -> str:
    """The side panel's line of an evaluation: Table I's accuracy of every feature set ("All" first), short enough
    for its width; the tables themselves are in the wide view."""
    conditions = [c for c in ("stabilized", "benchmark") if c in report]
    if not conditions:
        return "_the report holds no accuracy table_"
    names = list(report.get("settings", {}).get("feature_sets", FEATURE_SETS))
    names = (["all"] if "all" in names else []) + [n for n in names if n != "all"]
    rows = [f"| {FEATURE_SET_SYMBOLS.get(n, n)} | " + " | ".join(percent_of(report[c].get(n), style="markdown")
                                                                 for c in conditions) + " |" for n in names]
    return ("**Table I** (accuracy %; Table II, the paper's figures and the confusions: the wide results view)\n\n"
            "| features | " + " | ".join(c[:5] + "." for c in conditions) + " |\n|---|" + "---:|" * len(conditions)
            + "\n" + "\n".join(rows))


def read_png(path: str | Path) -> np.ndarray:
    """A PNG file as an RGB uint8 array, shape (H, W, 3)."""
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def _figure_to_array(fig: Any) -> np.ndarray:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


def stable_grasp_figure(*, model_path: str | Path | None = None,
                        demonstrations_path: str | Path | None = None) -> tuple[np.ndarray | None, str]:
    """The stable-grasp model's regression against d, with the demonstrations it was fitted on.

    Args:
        model_path: the GMM JSON (None: `data/stable_grasp/gmm.json`).
        demonstrations_path: the demonstrations CSV (None: `data/stable_grasp/demonstrations.csv`).

    Returns:
        (image or None, message): the figure (alpha_o^r and the three Theta_np motors, degrees, against d in
        mm), or None and why there is none.
    """
    import pandas as pd
    from matplotlib.figure import Figure

    from workbench.core import paths
    from workbench.protocol.stable_grasp import COLUMNS, StableGraspModel

    try:
        model = StableGraspModel.load(model_path)
    except WorkbenchError as exc:
        return None, str(exc)
    demos_file = Path(demonstrations_path) if demonstrations_path else paths.STABLE_GRASP_DIR / "demonstrations.csv"
    demos, note = None, ""
    if demos_file.exists():
        try:
            demos = pd.read_csv(demos_file, comment="#")
            missing = [c for c in COLUMNS if c not in demos.columns]
            if missing:
                note, demos = f"{demos_file} lacks columns {', '.join(missing)}", None
        except (OSError, ValueError) as exc:
            note = f"cannot read {demos_file}: {exc}"
    else:
        note = f"no demonstrations file at {demos_file}"
    if demos is not None and len(demos):
        d_lo, d_hi = float(demos["d_m"].min()), float(demos["d_m"].max())
    else:
        mu, sd = model.means[:, 0], np.sqrt(model.covariances[:, 0, 0])
        d_lo, d_hi = float((mu - 2 * sd).min()), float((mu + 2 * sd).max())
    span = max(d_hi - d_lo, 1e-3)
    d = np.linspace(d_lo - 0.1 * span, d_hi + 0.1 * span, 200)
    y = model.regress(d)  # (n, 4): alpha_ref, thumb_opposition, thumb_distal, middle_distal
    fig = Figure(figsize=(4.6, 6.0), dpi=110)  # tall: the control panel is narrow
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(1000 * d, np.degrees(y[:, 0]), color="#2ca02c", label="GMR α_o^r")
    colors = ("#1f77b4", "#ff7f0e", "#9467bd")
    labels = ("thumb opposition", "thumb distal", "middle distal")
    for k, (c, lab) in enumerate(zip(colors, labels)):
        ax2.plot(1000 * d, np.degrees(y[:, k + 1]), color=c, label=f"GMR {lab}")
    if demos is not None and len(demos):
        ax1.scatter(1000 * demos["d_m"], np.degrees(demos["alpha_ref_rad"]), s=10, color="#2ca02c", alpha=0.45,
                    label=f"demonstrations ({len(demos)})")
        for c, col in zip(colors, COLUMNS[2:]):
            ax2.scatter(1000 * demos["d_m"], np.degrees(demos[col]), s=10, color=c, alpha=0.45)
    ax1.set(ylabel="α_o^r (deg)", title="target object position")
    ax2.set(xlabel="d, contact distance (mm)", ylabel="Θ_np (deg)", title="non-proximal joints")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    message = f"{len(model.weights)}-component GMM from {model_path or paths.STABLE_GRASP_MODEL}"
    if note:
        message += f"; {note}"
    return _figure_to_array(fig), message
