"""Generate the 30-object set: one visual mesh, one URDF per object, and `catalog.json` (`workbench.objects.ycb`).

Run from the repository root::

    python objects_ycb/generate.py            # rewrites objects_ycb/{catalog.json,meshes/,urdf/}
    python objects_ycb/generate.py --out DIR  # writes the same files under DIR instead
    python objects_ycb/generate.py --out DIR --visual-errors  # and the hull table's distances to the visual mesh
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from workbench.objects.hulls import HULL_TOLERANCE_M
from workbench.objects.ycb.generate import generate


def main(argv: list[str] | None = None) -> int:
    here = Path(__file__).resolve().parent
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=here, help="output directory (default: objects_ycb/)")
    parser.add_argument("--visual-errors", action="store_true",
                        help="also measure how far the visual mesh lies outside each object's contact surface")
    args = parser.parse_args(argv)
    budgets: list = []
    written = generate(args.out, budgets=budgets, visual_errors=args.visual_errors)
    print(f"collision parts cut to the hull budget ({1000 * HULL_TOLERANCE_M:g} mm, workbench.objects.hulls):")
    for row in budgets:
        print("  " + row.line())
    print(f"wrote {len(written)} files under {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
