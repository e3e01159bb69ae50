"""The mechanism analysis' report (`workbench analyze`'s output): its text and its plots, from `analyze(...)`'s data.

`workbench.learning.analysis.analyze` measures and its command writes what this module lays out.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from workbench.core.formatting import number
from workbench.learning.counters import format_counters
from workbench.learning.provenance import format_provenance
from workbench.objects.spec import SOFTNESS_ORDER
from workbench.protocol.results import CONDITIONS

SPREAD_PLOT = "spread_ratios.png"
SQUEEZE_PLOT = "squeeze_by_softness.png"
TAXEL_PLOT = "taxel_statistics.png"


def format_analysis(data: Mapping[str, Any]) -> str:
    """The report of `analyze(...)` as text: one section per measurement, headline figures first."""
    lines = [f"Mechanism analysis of {data['n_trials']} trials, {data['n_objects']} objects "
             "(`workbench analyze`)", ""]
    sp = data["spread"]
    summ = sp["summary"]
    lines.append("Spread across trials, stabilized / benchmark std on the trial indices ok in both conditions")
    for key, label in (("alpha", "alpha_o at end of stabilize"), ("theta_init_total", "Theta_grasp_init (total)"),
                       ("tau_total", "tau (total, counts)"), ("tau_zscore_total", "tau (standardized per trial)")):
        if key not in summ:  # an analysis written before tau's spread was reported
            continue
        s = summ[key]
        lines.append(f"  {label:30} ratio < 1 for {s['n_below_1']}"
                     f" of {s['n_objects']} objects, median ratio {number(s['median_ratio'], '.2f')}")
    chans = [k.removeprefix("theta_init_") for k in summ if k.startswith("theta_init_") and k != "theta_init_total"]
    lines.append("  per channel (median ratio, objects below 1): " + ", ".join(
        f"{c} {number(summ['theta_init_' + c]['median_ratio'], '.2f')} ({summ['theta_init_' + c]['n_below_1']})"
        for c in chans))
    lines.append(f"  {'object':18}{'paired':>7}{'alpha std stab':>16}{'bench':>8}{'ratio':>7}"
                 f"{'Th_init std stab':>18}{'bench':>8}{'ratio':>7}{'tau std stab':>14}{'bench':>8}{'ratio':>7}")
    for obj, o in sp["objects"].items():
        tau = o.get("tau_total_std_counts", {})
        lines.append(f"  {obj:18}{o['n_paired']:>7}{number(o['alpha_std_rad']['stabilized'], '.4f'):>16}"
                     f"{number(o['alpha_std_rad']['benchmark'], '.4f'):>8}{number(o['alpha_ratio'], '.2f'):>7}"
                     f"{number(o['theta_init_total_std_deg']['stabilized'], '.2f'):>18}"
                     f"{number(o['theta_init_total_std_deg']['benchmark'], '.2f'):>8}"
                     f"{number(o['theta_init_total_ratio'], '.2f'):>7}"
                     f"{number(tau.get('stabilized', float('nan')), '.1f'):>14}"
                     f"{number(tau.get('benchmark', float('nan')), '.1f'):>8}"
                     f"{number(o.get('tau_total_ratio', float('nan')), '.2f'):>7}")
    if sp["left_out"]:
        lines.append("  left out (fewer paired ok trials than needed): "
                     + ", ".join(f"{o} ({k})" for o, k in sp["left_out"].items()))
    if "pad_contact" in data:
        lines += ["", *format_pad_contact(data["pad_contact"])]
    lines += ["", "Squeeze deflection, Theta_grasp_fin - Theta_grasp_init (deg), mean over each class's objects"]
    for condition, sq in data["squeeze"].items():
        for cls, c in sq["classes"].items():
            lines.append(f"  {condition:11} {cls:10} ({c['n_objects']:>2} objects): thumb_1 "
                         f"{number(c['thumb_1_deg'], '.2f')}, middle_1 {number(c['middle_1_deg'], '.2f')}, "
                         f"pinch (sum) {number(c['pinch_deg'], '.2f')}")
    lines += ["", "Taxels after the squeeze, per fingertip (mean of thumb and middle; "
              f"active: > {data['settings']['active_threshold_counts']:g} counts; centroid: distance from the "
              "distal joint)"]
    for condition, tx in data["taxels"].items():
        r = tx["range"]

        def span(key: str, fmt: str) -> str:
            return f"{number(r[key][0], fmt)}-{number(r[key][1], fmt)}"

        lines.append(f"  {condition}: total {span('total_counts', '.0f')} counts, active "
                     f"{span('active_taxels', '.1f')}, centroid {span('centroid_mm', '.1f')} mm over objects")
    lines.append(f"  {'stabilized':18}{'total':>8}{'active':>8}{'centroid mm':>13}"
                 f"{'thumb tot':>11}{'middle tot':>11}")
    for obj, o in data["taxels"].get("stabilized", {}).get("objects", {}).items():
        m = o["fingertip_mean"]
        lines.append(f"  {obj:18}{number(m['total_counts'], '.0f'):>8}{number(m['active_taxels'], '.1f'):>8}"
                     f"{number(m['centroid_mm'], '.1f'):>13}{number(o['thumb']['total_counts'], '.0f'):>11}"
                     f"{number(o['middle']['total_counts'], '.0f'):>11}")
    oc = data["outcomes"]
    lines += ["", "Outcomes"]
    for condition, c in oc["per_condition"].items():
        lines.append(f"  {condition}: {c['n_ok']} of {c['n']} ok ({100 * c['ok_rate']:.1f} %); "
                     + ", ".join(f"{s} {k}" for s, k in sorted(c["statuses"].items())))
    lines.append(f"  objects ok in >= 95 % of trials in every condition: {oc['n_objects_ok_95_both']}")
    for obj, by in oc["objects"].items():
        cells = []
        for condition, e in by.items():
            why = ", ".join(f"{s} {k}" for s, k in e["failures"].items())
            where = ", ".join(f"{p} {k}" for p, k in e.get("phases", {}).items())
            cells.append(f"{condition} {100 * e['ok_rate']:.0f} %" + (f" ({why}; in {where})" if why else ""))
        lines.append(f"  {obj:18}" + "; ".join(cells))
    wr = data["wrap_rank"]
    lines += ["", f"Theta_wrap effective rank (stabilized ok trials, {wr['n_trials']}): {wr['effective_rank']} of 9 "
              f"singular values carry >= {100 * wr['threshold']:g} % of the variance; shares "
              + ", ".join(f"{100 * v:.1f}" for v in wr["variance_fractions"]) + " %"]
    lines += ["", *format_counters(data.get("counters"))]
    lines += ["", *format_provenance(data.get("provenance"))]
    return "\n".join(lines)


def _finite(value: Any) -> bool:
    """A number that is not NaN (the JSON form writes NaN as null)."""
    return value is not None and bool(np.isfinite(value))


def format_pad_contact(pc: Mapping[str, Any]) -> list[str]:
    """Text lines of `workbench.learning.pad_contact.pad_contact`'s result."""
    lines = [f"Contact on the pad after the squeeze (taxel centroid, mm; {pc['n_objects']} objects, the trial "
             "indices ok in both conditions): within-object std (median over objects), and the share of it the "
             "operator's placement explains (all six values; the two that explain most alone)"]
    if not pc["conditions"]:
        return lines + ["  no object with enough paired ok trials"]
    for condition, by_finger in pc["conditions"].items():
        for finger, by_coord in by_finger.items():
            for name, c in by_coord.items():
                best = sorted(((v["r2"], k) for k, v in c["by_placement"].items() if _finite(v["r2"])),
                              reverse=True)[:2]
                alone = ", ".join(f"{k} {100 * r:.0f} %" for r, k in best) or "-"
                share = f"{100 * c['placement_r2']:.0f} %" if _finite(c["placement_r2"]) else "-"
                lines.append(f"  {condition:11} {finger:7} {name.removesuffix('_mm'):7} mean "
                             f"{number(c['mean_mm'], '.1f'):>5}, std {number(c['within_object_std_mm'], '.2f'):>5}; "
                             f"placement explains {share:>5} (alone: {alone})")
    lines.append("  spread ratio stabilized / benchmark (median over objects): " + "; ".join(
        f"{finger} {name.removesuffix('_mm')} {number(r, '.2f')}"
        for finger, by in pc["ratio"].items() for name, r in by.items()))
    if not pc.get("placement_recorded", True):
        lines.append("  (the table has no placement columns: the placement's shares are not computed)")
    if pc["objects_left_out"]:
        lines.append("  left out (fewer paired ok trials than needed): "
                     + ", ".join(f"{o} ({k})" for o, k in pc["objects_left_out"].items()))
    return lines


def write_analysis_plots(data: Mapping[str, Any], out_dir: str | os.PathLike) -> list[Path]:
    """Spread ratios per object, squeeze deflection by softness class, taxel statistics per object.

    Returns:
        The written PNG paths.
    """
    from matplotlib.figure import Figure

    from workbench.learning.plots import COLOURS, _save

    out = Path(out_dir)
    written = []
    objs = list(data["spread"]["objects"])
    if objs:
        fig = Figure(figsize=(8.0, 4.0))
        ax = fig.add_subplot()
        x = np.arange(len(objs))
        for k, (key, label) in enumerate((("alpha_ratio", r"$\alpha_o$"),
                                          ("theta_init_total_ratio", r"$\Theta_{grasp}^{init}$"))):
            vals = [data["spread"]["objects"][o][key] for o in objs]
            ax.bar(x + (k - 0.5) * 0.4, [np.nan if v is None else v for v in vals], 0.4, label=label)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_yscale("log")
        ax.set_xticks(x, objs, rotation=60, ha="right", fontsize=7)
        ax.set_ylabel("std stabilized / std benchmark")
        ax.set_title("Spread across trials on the same placements (below 1: the model narrows it)", fontsize=9)
        ax.legend()
        fig.tight_layout()
        written.append(_save(fig, out / SPREAD_PLOT))
    fig = Figure(figsize=(5.0, 3.5))
    ax = fig.add_subplot()
    for k, condition in enumerate(CONDITIONS):
        classes = data["squeeze"].get(condition, {}).get("classes", {})
        names = [c for c in SOFTNESS_ORDER if c in classes]
        ax.bar(np.array([SOFTNESS_ORDER.index(c) for c in names]) + (k - 0.5) * 0.4,
               [classes[c]["pinch_deg"] for c in names], 0.4, color=COLOURS.get(condition), label=condition)
    ax.set_xticks(range(len(SOFTNESS_ORDER)), SOFTNESS_ORDER)
    ax.set_ylabel("thumb + middle proximal deflection (deg)")
    ax.set_title("Squeeze deflection by softness class", fontsize=9)
    ax.legend()
    fig.tight_layout()
    written.append(_save(fig, out / SQUEEZE_PLOT))
    stab = data["taxels"].get("stabilized", {}).get("objects", {})
    if stab:
        fig = Figure(figsize=(8.0, 6.0))
        names = list(stab)
        x = np.arange(len(names))
        for k, (key, label) in enumerate((("total_counts", "total response (counts)"),
                                          ("active_taxels", "active taxels"), ("centroid_mm", "centroid (mm)"))):
            ax = fig.add_subplot(3, 1, k + 1)
            ax.bar(x, [stab[o]["fingertip_mean"][key] for o in names], color=COLOURS["stabilized"])
            ax.set_ylabel(label, fontsize=8)
            ax.set_xticks(x, names if k == 2 else [""] * len(names), rotation=60, ha="right", fontsize=7)
        fig.suptitle("Taxels after the squeeze, stabilized, mean of thumb and middle fingertips", fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, out / TAXEL_PLOT))
    return written
