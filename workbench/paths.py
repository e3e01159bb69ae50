"""Where the project's model files live.

The hand model (`urdf/`), the object set (`objects_ycb/`) and the committed artefacts (`data/`) sit at the
top of the repository beside the `workbench` package. `TACTILE_WORKBENCH_ROOT` overrides the location.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(os.environ.get("TACTILE_WORKBENCH_ROOT", Path(__file__).resolve().parent.parent))
URDF_DIR = ROOT / "urdf"
HAND_URDF = URDF_DIR / "icub_right_hand.urdf"
OBJECTS_DIR = ROOT / "objects_ycb"
CATALOG = OBJECTS_DIR / "catalog.json"
DATA_DIR = ROOT / "data"
STABLE_GRASP_DIR = DATA_DIR / "stable_grasp"
