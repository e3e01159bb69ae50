"""Why the stabilizer helps, measured on a dataset: spreads on the same placements, squeeze, taxels, outcomes.

Shows `workbench.learning.analysis.analyze` (what `workbench analyze DATASET` prints) on a dataset collected by
`collect`, e.g. the one example 02 writes.
Run: python examples/04_mechanism.py [DATASET]
"""

import sys

from workbench.learning.analysis import analyze
from workbench.learning.analysis_report import format_analysis
from workbench.data.schema import read_dataset


def main(argv: list[str]) -> int:
    data = analyze(read_dataset(argv[0] if argv else "runs/example/dataset.parquet"))
    print(format_analysis(data))
    alpha = data["spread"]["summary"]["alpha"]
    print(f"\nalpha_o spread smaller with the model for {alpha['n_below_1']} of {alpha['n_objects']} objects")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
