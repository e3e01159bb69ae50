"""A small dataset, collected in parallel and evaluated with kernel RLS: the paper's pipeline in miniature.

Shows `collect` (resumable: run it twice and the second run only reads), and `evaluate` (Table I).
Run: python examples/02_collect_and_evaluate.py [OUT_DIR] [TRIALS]
"""

import sys
from pathlib import Path

from workbench.data.dataset import collect
from workbench.learning.experiments import evaluate


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else Path("runs/example")
    trials = int(argv[1]) if len(argv) > 1 else 8
    df = collect(objects="golf_ball,tennis_ball,sponge_cube,rubiks_cube", trials=trials,
                 conditions=["stabilized", "benchmark"], out=out / "dataset.parquet", workers=2, progress=False)
    print(df.groupby(["condition", "status"]).size().to_string())
    report = evaluate(df, seed=0, curve_repeats=0, feature_sets=["theta_grasp_init", "all"])
    print(report.to_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
