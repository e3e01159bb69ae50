"""Generate the 30-object set: one visual mesh, one URDF per object, and `catalog.json` (`workbench.objects.ycb`).

Run from the repository root::

    python objects_ycb/generate.py            # rewrites objects_ycb/{catalog.json,meshes/,urdf/}
    python objects_ycb/generate.py --out DIR  # writes the same files under DIR instead
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from workbench.objects.ycb.generate import generate


def main(argv: list[str] | None = None) -> int:
    here = Path(__file__).resolve().parent
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=here, help="output directory (default: objects_ycb/)")
    args = parser.parse_args(argv)
    written = generate(args.out)
    print(f"wrote {len(written)} files under {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
