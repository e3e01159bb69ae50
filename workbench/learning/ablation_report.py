"""The ablation report (`workbench ablate`'s output): its text tables and its plots, from the report's data.

`workbench.learning.ablate.ablate` runs the experiments and returns the data; `workbench.web.ablation_view` draws the plots again
from the JSON file.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from workbench.core.formatting import percent_of
from workbench.learning.provenance import format_provenance


#: Trials of one collection at the paper's size (30 objects x 20 trials).
FULL_SIZE_TRIALS = 600


def _p(m: Mapping[str, Any] | None) -> str:
    return "-" if not m or m.get("p") is None else f"{m['p']:.2g} ({m['n']})"


def format_ablation(data: Mapping[str, Any]) -> str:
    """The ablations that ran as text tables."""
    s = data["settings"]
    sets, csets = s["feature_sets"], s["classifier_sets"]
    lines = [f"Ablations (`workbench ablate`): objects {s['objects']}, {s['trials']} trials per object and variant, "
             f"seed {s['seed']}, the same placements in every variant; accuracy (%) of kernel RLS, 4-fold CV", ""]
    head = f"{'':24}{'ok %':>7}{'alpha std':>10}" + "".join(f"{n:>18}" for n in sets) + f"{'McNemar p (pairs)':>20}"
    if "layers" in data:
        lines += ["1. Layers of the stabilizer", head]
        for name, r in data["layers"].items():
            lines.append(f"{name:24}{100 * r['ok_rate']:7.1f}{r['alpha_std_median_rad']:10.4f}"
                         + "".join(f"{percent_of(r['accuracy'].get(n)):>18}" for n in sets)
                         + f"{_p(r.get('mcnemar_vs_full_all')):>20}")
        lines.append("  alpha std: median over objects of the std of alpha_o at the end of the stabilization (rad); "
                     "McNemar: All features against full")
        lines.append("")
    if "noise" in data:
        lines += ["2. Sensor noise (stabilized)"]
        for sweep, sw in data["noise"].items():
            lines.append(f"  {sweep} noise ({sw['path']}, default {sw['default']:g} {sw['unit']})")
            lines.append(f"{'  level':24}{'ok %':>7}{'alpha std':>10}" + "".join(f"{n:>18}" for n in sets))
            for r in sw["levels"]:
                lines.append(f"  {r['level']:<8g}{sw['unit']:14}{100 * r['ok_rate']:7.1f}"
                             f"{r['alpha_std_median_rad']:10.4f}"
                             + "".join(f"{percent_of(r['accuracy'].get(n)):>18}" for n in sets))
        lines.append("")
    if "classifiers" in data:
        c = data["classifiers"]
        lines += [f"3. Classifiers on the same folds (full, {c['n_objects']} objects, {c['n_trials']} trials; "
                  "fit time: mean per fold and feature set, wall clock, machine dependent)",
                  f"{'':22}" + "".join(f"{n:>18}" for n in csets) + f"{'fit s':>13}"]
        for name, per_set in c["results"].items():
            lines.append(f"{name:22}" + "".join(f"{percent_of(per_set[n]):>18}" for n in csets)
                         + f"{np.mean([per_set[n]['fit_time_s'] for n in csets]):13.3f}")
        lines.append("")
    if "placement" in data:
        pl = data["placement"]
        lines += [f"4. Placement generalisation (stabilized; narrow: every operator range x "
                  f"{s['narrow_factor']:g}, e.g. +-{1000 * pl['narrow_operator']['lateral_range_m']:.0f} mm; wide: "
                  f"the default +-{1000 * pl['wide_operator']['lateral_range_m']:.0f} mm)",
                  f"{'':24}" + "".join(f"{n:>18}" for n in sets)]
        for name in ("narrow_cv", "wide_cv", "narrow_to_wide"):
            row = pl.get(name) or {}
            lines.append(f"{name:24}" + "".join(f"{percent_of(row.get(n)):>18}" for n in sets))
        lines.append("")
    singles = {g: v for g, v in (data.get("single_changes") or {}).items() if "guesses" not in v}
    if singles:
        groups = singles
        lines += [f"5. Single changes (stabilized, one setting changed against full, the same placements; run at "
                  f"{s['objects']} x {s['trials']} trials)", head]
        r = next(iter(groups.values()))["full"]
        lines.append(f"{'full':24}{100 * r['ok_rate']:7.1f}{r['alpha_std_median_rad']:10.4f}"
                     + "".join(f"{percent_of(r['accuracy'].get(n)):>18}" for n in sets) + f"{'-':>20}")
        for group, g in groups.items():
            for r in g["rows"]:
                lines.append(f"{r['name']:24}{100 * r['ok_rate']:7.1f}{r['alpha_std_median_rad']:10.4f}"
                             + "".join(f"{percent_of(r['accuracy'].get(n)):>18}" for n in sets)
                             + f"{_p(r.get('mcnemar_vs_full_all')):>20}")
                lines.append(f"  {r['path']} = {r['value']!r} (default {r['default']!r}): {r['what']}; meant "
                             f"for size {r['size']}")
                fe = r.get("force_estimate")
                if fe:
                    lines.append(f"  force estimate / applied {fe['force_n']:g} N over {fe['n_points']} pad points "
                                 f"and probes: {fe['ratio_min']:.2f}-{fe['ratio_max']:.2f} (largest error "
                                 f"{100 * fe['max_abs_error']:.0f} %)")
        lines.append("")
    guessed = {g: v for g, v in (data.get("single_changes") or {}).items() if "guesses" in v}
    if guessed:
        lines += format_guesses(guessed, data, head)
    for w in data["warnings"]:
        lines.append(f"warning: {w}")
    if data["warnings"]:
        lines.append("")
    lines.append("collection wall time: " + ", ".join(f"{k} {v:.0f} s" for k, v in data["collection_wall_s"].items())
                 + f"; total {data['total_wall_s']:.0f} s")
    lines += ["", *format_provenance(data.get("provenance"))]
    return "\n".join(lines)


def guess_rows(group: Mapping[str, Any]) -> list[tuple[Mapping[str, Any], dict[str, Mapping[str, Any]]]]:
    """A guess group's parameters with their rows by level: [(table entry, {"half": row, "default": full's row,
    "double": row})], a level that did not run left out."""
    out = []
    for entry in group["guesses"]:
        levels = {r["level"]: r for r in group["rows"] if r.get("guess") == entry["name"]}
        out.append((entry, {k: levels[k] if k != "default" else group["full"] for k in ("half", "default", "double")
                            if k == "default" or k in levels}))
    return out


def format_guesses(groups: Mapping[str, Mapping[str, Any]], data: Mapping[str, Any], head: str) -> list[str]:
    """Section 6: each guessed parameter with its source status, and the accuracies at half / default / double."""
    s, sets = data["settings"], data["settings"]["feature_sets"]
    est = data.get("estimate") or {}
    n_guesses = len({e["name"] for g in groups.values() for e in g["guesses"]})
    n_full = (1 + 2 * n_guesses) * FULL_SIZE_TRIALS
    size = (f"  meant for the full size (30 objects x 20 trials): {1 + 2 * n_guesses} collections of "
            f"{FULL_SIZE_TRIALS} trials for these {n_guesses} parameters")
    if est.get("per_trial_s"):  # this run's one timed trial, projected as the expected run time is
        size += (f", about {_duration(est['per_trial_s'] * n_full / est['workers'])} on {est['workers']} workers at "
                 f"this run's timed trial ({est['per_trial_s']:.2f} s); this run: {est['trials_left']} of "
                 f"{est['trials_total']} trials left, about {_duration(est['trials_s'])}")
    lines = [f"6. What hangs on a guess (stabilized; each parameter without a measured source at half and double its "
             f"default, one setting changed against full on the same placements; run at {s['objects']} x "
             f"{s['trials']} trials)", size, head.replace(" " * 24, f"{'  level':24}", 1) + "  value"]
    for group in groups.values():
        for entry, levels in guess_rows(group):
            lines.append(f"  {entry['name']}: {entry['label']}, {entry['path']} ({entry['status']}: "
                         f"{entry['source']})")
            if entry["note"]:
                lines.append(f"    note: {entry['note']}")
            for level, r in levels.items():
                p = "-" if level == "default" else _p(r.get("mcnemar_vs_full_all"))
                lines.append(f"    {level:20}{100 * r['ok_rate']:7.1f}{r['alpha_std_median_rad']:10.4f}"
                             + "".join(f"{percent_of(r['accuracy'].get(n)):>18}" for n in sets)
                             + f"{p:>20}  {entry[level + '_text']}")
    return lines + [""]


def _duration(seconds: float) -> str:
    from workbench.learning.replicate import duration_text

    return duration_text(seconds)


def write_ablation_plots(data: Mapping[str, Any], out_dir: str | os.PathLike) -> list[Path]:
    """One figure per ablation that ran: `ablation_layers.png`, `ablation_noise.png`, `ablation_classifiers.png`,
    `ablation_placement.png`, `ablation_single_changes.png`."""
    from matplotlib.figure import Figure

    from workbench.learning.plots import _save

    out = Path(out_dir)
    written = []

    def bars(title: str, groups: Mapping[str, Mapping[str, Any]], sets: Sequence[str], path: Path) -> Path:
        fig = Figure(figsize=(7.5, 3.8))
        ax = fig.add_subplot()
        names = list(groups)
        x = np.arange(len(names))
        width = 0.8 / len(sets)
        for k, fs in enumerate(sets):
            means = [100 * (groups[n].get(fs) or {}).get("mean", np.nan) for n in names]
            stds = [100 * ((groups[n].get(fs) or {}).get("std") or 0.0) for n in names]
            ax.bar(x + (k - (len(sets) - 1) / 2) * width, means, width, yerr=stds, capsize=2, label=fs)
        ax.set_xticks(x, names, rotation=20, ha="right", fontsize=8)
        ax.set_ylabel("accuracy (%)")
        ax.set_ylim(0, 105)
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        return _save(fig, path)

    if "layers" in data:
        n_obj = (data["classifiers"]["n_objects"] if "classifiers" in data
                 else next((a["n_objects"] for a in data["layers"]["full"]["accuracy"].values()), 0))
        written.append(bars(f"Layers of the stabilizer (kernel RLS, 4-fold CV, {n_obj} objects)",
                            {n: r["accuracy"] for n, r in data["layers"].items()}, data["settings"]["feature_sets"],
                            out / "ablation_layers.png"))
    if data.get("noise"):
        fig = Figure(figsize=(4.0 * len(data["noise"]), 3.6))
        for k, (sweep, sw) in enumerate(data["noise"].items()):
            ax = fig.add_subplot(1, len(data["noise"]), k + 1)
            levels = [r["level"] for r in sw["levels"]]
            for fs in data["settings"]["feature_sets"]:
                ax.plot(levels, [100 * (r["accuracy"].get(fs) or {}).get("mean", np.nan) for r in sw["levels"]],
                        "o-", label=fs)
            ax.set_xlabel(f"{sweep} noise std ({sw['unit']})")
            ax.set_ylabel("accuracy (%)")
            ax.set_ylim(0, 105)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle("Recognition against sensor noise (stabilized, kernel RLS)", fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, out / "ablation_noise.png"))
    if "classifiers" in data:
        written.append(bars(f"Classifiers on the same folds ({data['classifiers']['n_objects']} objects)",
                            data["classifiers"]["results"], data["settings"]["classifier_sets"],
                            out / "ablation_classifiers.png"))
    if "placement" in data:
        pl = data["placement"]
        groups = {n: pl.get(n) or {} for n in ("narrow_cv", "wide_cv", "narrow_to_wide")}
        written.append(bars("Placement: narrow and wide operator spreads", groups, data["settings"]["feature_sets"],
                            out / "ablation_placement.png"))
    if data.get("single_changes"):
        rows = [r for g in data["single_changes"].values() for r in g["rows"]]
        written.append(bars("Single changes against the full stabilizer (kernel RLS, 4-fold CV)",
                            {r["name"]: r["accuracy"] for r in rows}, data["settings"]["feature_sets"],
                            out / "ablation_single_changes.png"))
    return written
