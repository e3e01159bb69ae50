"""A fingerprint of a few trials' bits, to compare across CPUs and numpy's SIMD settings.

    python docs/scripts/cpu_bits.py
    NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL" python docs/scripts/cpu_bits.py   # numpy without AVX-512
    OPENBLAS_CORETYPE=SkylakeX python docs/scripts/cpu_bits.py   # OpenBLAS's AVX-512 kernels instead of the pinned

Prints OpenBLAS's kernels, the committed stable-grasp demonstration's d judged again (data/stable_grasp/
demonstrations.csv, row 0, the apple; its recorded value beside it), the status of collection seed 0's stabilized
duck trial 19, and a SHA-256 of the features and statuses of six trials (apple, tomato soup can, sponge; both
conditions; seed 3). Equal lines mean equal bits. Used for README, "Same seed, same bits" (workbench/core/libm.py and
`workbench._pin_blas_kernels` say why).
"""

from __future__ import annotations

import hashlib

import workbench  # noqa: F401  (before numpy: it pins OpenBLAS's kernels)

import numpy as np
import pandas as pd


def main() -> int:
    from workbench.data.dataset import trial_seed
    try:
        from workbench.data.dataset import _blas_kernels
    except ImportError:  # code from before the kernels were recorded (to compare an older checkout)
        def _blas_kernels():
            from threadpoolctl import threadpool_info
            return next((i.get("architecture") for i in threadpool_info() if i.get("internal_api") == "openblas"), None)
    from workbench.protocol.demonstrate import judge_candidate
    from workbench.sim.env import HandEnv
    from workbench.protocol.trial import run_trial
    from workbench.protocol.stable_grasp import DEFAULT_MODEL, OUTPUT_MOTORS

    row = pd.read_csv(DEFAULT_MODEL.parent / "demonstrations.csv").iloc[0]
    theta = {m: float(row[f"{m}_rad"]) for m in OUTPUT_MOTORS}
    judged = judge_candidate(row.object, int(row.placement_seed), float(row.alpha_ref_rad), theta)
    print(f"OpenBLAS kernels: {_blas_kernels()}")
    print(f"demonstration 0 ({row.object}): d {judged['d_m']!r} m judged again, {float(row.d_m)!r} recorded; "
          f"stable {judged['stable']}")
    rows = []
    with HandEnv() as env:
        duck = run_trial("rubber_duck", "stabilized", trial_seed(0, "rubber_duck", 19), env=env)
        print(f"seed 0 duck trial 19, stabilized: {duck.status}")
        for key in ("apple", "tomato_soup_can", "sponge"):
            for condition in ("stabilized", "benchmark"):
                r = run_trial(key, condition, 3, env=env)
                rows.append(np.r_[r.feature_vector(), float(r.ok)])
    digest = hashlib.sha256(np.ascontiguousarray(rows, dtype=np.float64).tobytes()).hexdigest()
    print(f"six trials: {sum(int(v[-1]) for v in rows)} ok, features sha256 {digest[:16]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
