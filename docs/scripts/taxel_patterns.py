"""The taxel model's figures for the senses issue: probe patterns at 3 N, the force estimate over the pad, growth
with force, and how far apart the hard round objects' patterns are at the squeeze's force.

    python docs/scripts/taxel_patterns.py

Every read is noise-free (`TactileConfig().noise_free()`) on a hard probe pressed into the cover by force / k,
k the series stiffness of the 8 kN/m cover and a 200 kN/m object (the calibration's, `tactile.py`), so the
figures are the model's, not a trial's. The probes are tests/test_tactile.py's: a box face along the pad, a 90 deg
box edge across the finger, spheres of 30 and 75 mm
(`tactile.probe_counts`).

The last table is the measurement behind tau's shortfall (README, "Results"): spheres of the diameters of the
catalog's hard round objects pressed with the squeeze's 6 N, their 12 taxels standardized as the features are
(zero mean, unit standard deviation over the vector: `features`, the iCub code's normalizeVector), and the
distance between the standardized patterns of two diameters set against the distance that moving the same
sphere 1 mm along the pad, or turning the contact 5 deg about the finger, makes. Where the second is larger, the
place of the contact on the pad, which varies from trial to trial, moves the pattern more than the object's size
does, and no classifier of these 12 numbers can separate the two objects reliably.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from workbench.sim.tactile import PROBES, TactileConfig, force_estimate_n, probe_counts

CFG = TactileConfig().noise_free()
#: grasp widths (mm) of the catalog's hard round objects (objects_ycb/catalog): golf ball, plum, lemon, peach,
#: orange, baseball, apple
ROUND_MM = {"golf_ball": 42.7, "plum": 51.6, "lemon": 54.0, "peach": 58.4, "orange": 73.0, "baseball": 74.0,
            "apple": 75.0}
SQUEEZE_N = 6.0


def probe(kind: str, force_n: float, x_m: float = -0.0103, angle_rad: float = 0.0) -> np.ndarray:
    """Noise-free counts (12,) of a hard probe carrying `force_n` at pad point x_m, angle_rad about the finger."""
    return probe_counts(kind, force_n, CFG, x_m, angle_rad)


def zscore(v: np.ndarray) -> np.ndarray:
    return (v - v.mean()) / v.std()


def main() -> int:
    print("Four probes at 3 N (noise-free counts)")
    counts = {k: probe(k, 3.0) for k in PROBES}
    for k, c in counts.items():
        part = c.sum() ** 2 / (c**2).sum()
        print(f"  {k:9s} taxels > 10 counts: {int((c > 10).sum()):2d}; effective number loaded {part:.2f}; "
              f"peak share {c.max() / c.sum():.2f}; counts {' '.join(f'{v:.0f}' for v in c)}")
    corr = np.corrcoef(np.array([counts[k] for k in PROBES]))
    print("  pairwise correlation of the 12-vectors: " + ", ".join(
        f"{a}-{b} {corr[i, j]:.3f}" for (i, a), (j, b) in itertools.combinations(enumerate(PROBES), 2)))

    print("Force estimate / applied force at 2 N over a 5 x 5 grid of the pad (x -10.3..-14.1 mm, -30..30 deg)")
    for k in PROBES:
        ratios = [float(force_estimate_n(probe(k, 2.0, x, a), CFG)) / 2.0
                  for x in (-0.0103, -0.0112, -0.0122, -0.0131, -0.0141) for a in np.radians([-30, -15, 0, 15, 30])]
        print(f"  {k:9s} {min(ratios):.3f} .. {max(ratios):.3f}")

    print("Growth with force, 0.25 .. 8 N at x = -12.2 mm")
    forces = (0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0)
    for k in PROBES:
        c = np.array([probe(k, f, -0.0122) for f in forces])
        est = [float(force_estimate_n(v, CFG)) for v in c]
        print(f"  {k:9s} no taxel ever drops: {bool(np.all(np.diff(c, axis=0) >= 0))}; totals "
              f"{' '.join(f'{t:.0f}' for t in c.sum(axis=1))}; estimates {' '.join(f'{e:.2f}' for e in est)} N")

    print(f"Hard spheres of the round objects' diameters at {SQUEEZE_N:g} N: distance between standardized patterns")
    x0, a0 = -0.0122, 0.0
    z = {name: zscore(probe(f"sphere{d}", SQUEEZE_N, x0, a0)) for name, d in ROUND_MM.items()}
    names = list(ROUND_MM)
    for a, b in zip(names, names[1:]):
        print(f"  {a:9s} ({ROUND_MM[a]:.1f} mm) - {b:9s} ({ROUND_MM[b]:.1f} mm): {np.linalg.norm(z[a] - z[b]):.3f}")
    print("  the same sphere moved on the pad:")
    for name, d in ROUND_MM.items():
        shift = np.linalg.norm(zscore(probe(f"sphere{d}", SQUEEZE_N, x0 - 0.001, a0)) - z[name])
        turn = np.linalg.norm(zscore(probe(f"sphere{d}", SQUEEZE_N, x0, a0 + math.radians(5.0))) - z[name])
        print(f"  {name:9s} ({d:.1f} mm): 1 mm along the pad {shift:.3f}; 5 deg about the finger {turn:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
