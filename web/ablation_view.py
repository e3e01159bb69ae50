"""The Results tab's view of `workbench ablate`: its report (`ablation.json`), a table and a plot per ablation that ran.

The path is typed in the browser, so it goes through `workbench.web.access.confine` (the server's data directories)
before anything is read; the JSON is checked for its settings and at least one ablation before it is shown (a
`--variants` run holds only the groups it names). The plots are drawn
again from the JSON (`workbench.learning.ablation_report.write_ablation_plots`), so what is shown is what the file says.
Nothing here imports viser (tests/test_web_live.py).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from workbench.web.access import confine
from workbench.core.errors import DatasetError
from workbench.core.formatting import MISSING_MARKDOWN, number, percent_of
from workbench.protocol.features import FEATURE_SET_SHORT

#: The ablations a report can hold, in `workbench.learning.ablate.ablate`'s order (a default run: the first four;
#: a `--variants` run: the groups it names, the single changes under `single_changes`).
ABLATIONS: tuple[str, ...] = ("layers", "noise", "classifiers", "placement", "single_changes")
#: The plots, one per ablation (`write_ablation_plots`), with their labels in the UI.
PLOTS: dict[str, str] = {"ablation_layers.png": "1. layers of the stabilizer",
                         "ablation_noise.png": "2. sensor noise",
                         "ablation_classifiers.png": "3. classifiers",
                         "ablation_placement.png": "4. placement generalisation",
                         "ablation_single_changes.png": "5. single changes"}


def parse_ablation_path(value: Any, *, base: Path | None = None, within: Sequence[Path] | None = None) -> Path:
    """An existing ablation report typed in the browser: `ablation.json`, or the directory holding it.

    Args:
        value: the typed path.
        base: the directory of relative paths (None: the working directory).
        within: the data directories the path must lie in (None: anywhere), checked first.

    Raises:
        DatasetError: empty, missing, or not a .json file.
        AccessError: outside `within` (nothing is said about whether it exists).
    """
    from workbench.learning.ablate import JSON_NAME

    text = str(value if value is not None else "").strip()
    if not text:
        raise DatasetError(f"ablation report: type the path of a `workbench ablate` {JSON_NAME} (or its --out "
                           "directory)")
    path = Path(text).expanduser()
    if not path.is_absolute() and base is not None:
        path = base / path
    if within is not None:
        path = confine(path, within)
    if path.is_dir():
        path = path / JSON_NAME
    if not path.exists():
        raise DatasetError(f"ablation report {str(path)!r} does not exist")
    if path.suffix.lower() != ".json":
        raise DatasetError(f"ablation report {str(path)!r} is not a .json file; expected the {JSON_NAME} "
                           "`workbench ablate` writes")
    return path


def read_ablation(path: str | os.PathLike) -> dict[str, Any]:
    """Read and check an ablation report.

    Raises:
        DatasetError: unreadable, not JSON, without `settings` or without any of `ABLATIONS`.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"cannot read the ablation report {str(p)!r}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise DatasetError(f"ablation report {str(p)!r} is not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise DatasetError(f"ablation report {str(p)!r}: expected a JSON object; got {type(data).__name__}")
    if "settings" not in data or not any(data.get(name) for name in ABLATIONS):
        lacks = "settings" if "settings" not in data else "every ablation"
        raise DatasetError(f"ablation report {str(p)!r} lacks {lacks}; expected `settings` and at least one of "
                           f"{', '.join(ABLATIONS)}, as `workbench ablate` writes")
    data.setdefault("warnings", [])
    return data


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" if k == 0 else "---:" for k in range(len(head)))
             + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def ablation_markdown(data: Mapping[str, Any], *, path: Path | None = None) -> str:
    """The ablations the report holds as Markdown tables (accuracy in %, mean ± std over the 4 folds).

    Raises:
        DatasetError: the sections are there but not in the shape `workbench ablate` writes.
    """
    try:
        return _markdown(data, path)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        where = f" {str(path)!r}" if path else ""
        raise DatasetError(f"ablation report{where} is not in the format of `workbench ablate` "
                           f"({type(exc).__name__}: {exc})") from None


def _mrad(value: float | None) -> str:
    return number(value, ".1f", scale=1000, missing=MISSING_MARKDOWN)


def _markdown(data: Mapping[str, Any], path: Path | None) -> str:
    s = data["settings"]
    sets, csets = list(s["feature_sets"]), list(s["classifier_sets"])
    short, cshort = [FEATURE_SET_SHORT.get(n, n) for n in sets], [FEATURE_SET_SHORT.get(n, n) for n in csets]
    out = [f"**Ablations** (`workbench ablate`{f', {path}' if path else ''}): objects {s['objects']}, "
           f"{s['trials']} trials per object and variant, seed {s['seed']}; accuracy (%) of kernel RLS, 4-fold CV, "
           "mean±std over the folds. α std: median over objects of the std of α_o after the stabilization "
           "(mrad); McNemar: All features against `full`, p (pairs)."]
    if data.get("layers"):
        rows = []
        for name, r in data["layers"].items():
            m = r.get("mcnemar_vs_full_all") or {}
            p = MISSING_MARKDOWN if m.get("p") is None else f"{m['p']:.2g} ({m['n']})"
            rows.append([name, f"{100 * r['ok_rate']:.0f}", _mrad(r["alpha_std_median_rad"]),
                         *(percent_of(r["accuracy"].get(n), style="compact") for n in sets), p])
        out += ["**1. Layers of the stabilizer**", _table(["variant", "ok %", "α std", *short, "McNemar"], rows)]
    if "noise" in data:
        out.append("**2. Sensor noise** (stabilized)")
        for sweep, sw in data["noise"].items():
            rows = [[f"{r['level']:g} {sw['unit']}", f"{100 * r['ok_rate']:.0f}", _mrad(r["alpha_std_median_rad"]),
                     *(percent_of(r["accuracy"].get(n), style="compact") for n in sets)] for r in sw["levels"]]
            out += [f"{sweep} noise (`{sw['path']}`, default {sw['default']:g} {sw['unit']})",
                    _table(["level", "ok %", "α std", *short], rows)]
        if not data["noise"]:
            out.append("_no noise sweep in this report_")
    if data.get("classifiers"):
        c = data["classifiers"]
        rows = [[name, *(percent_of(per_set.get(n), style="compact") for n in csets),
                 f"{np.mean([per_set[n]['fit_time_s'] for n in csets if n in per_set]):.3f}"]
                for name, per_set in c["results"].items()]
        out += [f"**3. Classifiers on the same folds** (full, {c['n_objects']} objects, {c['n_trials']} trials; fit "
                "time: mean per fold and feature set, wall clock)", _table(["classifier", *cshort, "fit s"], rows)]
    if data.get("placement"):
        pl = data["placement"]
        rows = [[name, *(percent_of((pl.get(name) or {}).get(n), style="compact") for n in sets)]
                for name in ("narrow_cv", "wide_cv", "narrow_to_wide")]
        out += [f"**4. Placement generalisation** (narrow: every operator range × {s['narrow_factor']:g}, "
                f"±{1000 * pl['narrow_operator']['lateral_range_m']:.0f} mm; wide: "
                f"±{1000 * pl['wide_operator']['lateral_range_m']:.0f} mm)", _table(["", *short], rows)]
    groups = data.get("single_changes") or {}
    if singles := {g: v for g, v in groups.items() if "guesses" not in v}:
        out += _single_changes(singles, sets, short, s)
    if guessed := {g: v for g, v in groups.items() if "guesses" in v}:
        out += _guesses(guessed, sets, short, s)
    out += [f"⚠ {w}" for w in data["warnings"]]
    return "\n\n".join(out)


def _single_changes(groups: Mapping[str, Any], sets: Sequence[str], short: Sequence[str],
                    settings: Mapping[str, Any]) -> list[str]:
    """Section 5: each single change's row under `full`'s, with the one setting it changed."""
    full = next(iter(groups.values()))["full"]

    def row(name: str, r: Mapping[str, Any], p: str) -> list[str]:
        return [name, f"{100 * r['ok_rate']:.0f}", _mrad(r["alpha_std_median_rad"]),
                *(percent_of(r["accuracy"].get(n), style="compact") for n in sets), p]

    rows, notes = [row("full", full, MISSING_MARKDOWN)], []
    for g in groups.values():
        for r in g["rows"]:
            m = r.get("mcnemar_vs_full_all") or {}
            rows.append(row(r["name"], r, MISSING_MARKDOWN if m.get("p") is None else f"{m['p']:.2g} ({m['n']})"))
            note = f"- `{r['name']}`: `{r['path']}` = `{r['value']!r}` (default `{r['default']!r}`): {r['what']}"
            if fe := r.get("force_estimate"):
                note += (f"; force estimate / applied {fe['force_n']:g} N over {fe['n_points']} pad points: "
                         f"{fe['ratio_min']:.2f}-{fe['ratio_max']:.2f}")
            notes.append(note)
    return [f"**5. Single changes** (stabilized, one setting changed against `full` on the same placements; run at "
            f"{settings['objects']} x {settings['trials']} trials)",
            _table(["variant", "ok %", "α std", *short, "McNemar"], rows), "\n".join(notes)]


def _guesses(groups: Mapping[str, Any], sets: Sequence[str], short: Sequence[str],
             settings: Mapping[str, Any]) -> list[str]:
    """Section 6: each guessed parameter's status and source, and its accuracies at half / default / double."""
    from workbench.learning.ablation_report import guess_rows

    rows, notes = [], []
    for group in groups.values():
        for entry, levels in guess_rows(group):
            for k, (level, r) in enumerate(levels.items()):
                m = {} if level == "default" else (r.get("mcnemar_vs_full_all") or {})
                rows.append([f"`{entry['name']}`" if k == 0 else "", entry["status"] if k == 0 else "", level,
                             entry[f"{level}_text"],
                             f"{100 * r['ok_rate']:.0f}",
                             *(percent_of(r["accuracy"].get(n), style="compact") for n in sets),
                             MISSING_MARKDOWN if m.get("p") is None else f"{m['p']:.2g} ({m['n']})"])
            notes.append(f"- `{entry['name']}` (`{entry['path']}`, {entry['status']}): {entry['label']}; "
                         f"{entry['source']}" + (f"; {entry['note']}" if entry["note"] else ""))
    return [f"**6. What hangs on a guess** (stabilized; each parameter without a measured source at half and double "
            f"its default against `full` on the same placements; run at {settings['objects']} x "
            f"{settings['trials']} trials)",
            _table(["parameter", "status", "level", "value", "ok %", *short, "McNemar"], rows), "\n".join(notes)]


def ablation_plots(data: Mapping[str, Any], out_dir: str | os.PathLike) -> dict[str, Path]:
    """The plots of the ablations a report holds, drawn into `out_dir`: file name -> path."""
    from workbench.learning.ablation_report import write_ablation_plots

    Path(out_dir).mkdir(parents=True, exist_ok=True)
    return {p.name: p for p in write_ablation_plots(data, out_dir)}
