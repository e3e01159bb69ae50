"""How many independent directions the wrap encoders span: the effective rank of the 9 Theta_wrap channels.

Shows `workbench.learning.experiments.effective_rank` on a collected dataset: the singular values of the centred Theta_wrap
columns over the stabilized ok trials, and how many carry at least 1 % of the variance. Stiff couplings that
close ring and little together give few directions; elastic ones, where each phalanx stops on the object, more.
Also prints the dataset's ok rate.
Run: python examples/07_wrap_rank.py DATASET [CONDITION]
     e.g. after `workbench collect --objects pudding_box,apple --trials 4 --conditions stabilized --out d.parquet`
"""

import sys

from workbench.learning.experiments import effective_rank
from workbench.data.schema import read_dataset


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    condition = argv[1] if len(argv) > 1 else "stabilized"
    df = read_dataset(argv[0])
    rows = df[df["condition"] == condition]
    print(f"{argv[0]}: {int((rows['status'] == 'ok').sum())} of {len(rows)} {condition} trials ok")
    print(effective_rank(df, condition=condition).to_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
