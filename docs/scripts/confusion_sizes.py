"""Which objects a feature set confuses, with what the two objects of each pair have in common.

    python docs/scripts/confusion_sizes.py docs/results/report.json [--condition stabilized] [--top 8]
                                           [--within-mm 1.5]

For each feature set of a `workbench evaluate --json` report (Table I's 4-fold CV, summed over folds): its errors,
the most-confused pairs (either object predicted as the other) with each object's grasp width, softness class
and mass from the catalog, and the errors that fall in pairs whose grasp widths are within `--within-mm` of each
other, with the accuracy the set would have if those were all right. Used for the senses issue's closing note
and the README's results (what limits tau and All).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from workbench.objects.catalog import load_catalog


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", metavar="REPORT.json")
    ap.add_argument("--condition", default="stabilized")
    ap.add_argument("--top", type=int, default=8)
    ap.add_argument("--within-mm", type=float, default=1.5)
    args = ap.parse_args(argv)
    with open(args.report) as f:
        report = json.load(f)
    catalog = {s.key: s for s in load_catalog()}
    for name, conf in report["confusions"][args.condition].items():
        labels, m = conf["labels"], np.array(conf["matrix"])
        n, errors = int(m.sum()), int(m.sum() - np.trace(m))
        sym = m + m.T
        np.fill_diagonal(sym, 0)
        i, j = np.triu_indices(len(labels), 1)
        order = np.argsort(-sym[i, j], kind="stable")
        width = np.array([catalog[k].grasp_width_m * 1e3 for k in labels])
        close = np.abs(width[i] - width[j]) <= args.within_mm
        in_close = int(sym[i, j][close].sum())
        print(f"{name}: {errors} errors of {n} ({100 * (n - errors) / n:.1f} % right); {in_close} in pairs within "
              f"{args.within_mm:g} mm of width ({100 * (n - errors + in_close) / n:.1f} % right without them)")
        for k in order[:args.top]:
            a, b = catalog[labels[i[k]]], catalog[labels[j[k]]]
            print(f"  {a.key:17s} {b.key:17s} {int(sym[i[k], j[k]]):3d}   widths {a.grasp_width_m * 1e3:5.1f} "
                  f"{b.grasp_width_m * 1e3:5.1f} mm  {a.softness:9s} {b.softness:9s}  "
                  f"{a.mass_kg * 1e3:4.0f} {b.mass_kg * 1e3:4.0f} g")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
