"""What a catalog entry is: `ObjectSpec` and the vocabulary of its fields (shapes, softness classes, sources).

The definitions the catalog (`workbench.objects.catalog`) and the objects built from a mesh (`workbench.objects.mesh`)
share, apart from both, so that neither imports the other for them. `workbench.objects.catalog` re-exports every name.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

#: Catalog format version this module reads.
CATALOG_FORMAT = 1
#: Valid shapes, and how many numbers `dims_m` holds for each (meaning: objects_ycb/README.md).
SHAPE_DIMS: dict[str, int] = {"sphere": 1, "ellipsoid": 3, "cylinder": 2, "box": 3, "cup": 4, "compound": 3,
                              "mesh": 3}
SHAPES: tuple[str, ...] = tuple(SHAPE_DIMS)
SOFTNESS: tuple[str, ...] = ("hard", "compliant", "soft")
#: The softness classes from the softest, the order of the mechanism analysis' tables and plots.
SOFTNESS_ORDER: tuple[str, ...] = SOFTNESS[::-1]
SOURCES: tuple[str, ...] = ("ycb", "extra")
#: Friction coefficients (lateral, spinning, rolling) must lie in this closed range.
FRICTION_RANGE: tuple[float, float] = (0.0, 5.0)

Source = Literal["ycb", "extra"]
Shape = Literal["sphere", "ellipsoid", "cylinder", "box", "cup", "compound", "mesh"]
Softness = Literal["hard", "compliant", "soft"]


@dataclass(frozen=True)
class ObjectSpec:
    """One catalog entry, validated; paths resolved against the catalog's directory.

    Attributes:
        key: unique catalog key, e.g. "tennis_ball".
        name: display name.
        source: "ycb" (from the YCB object set) or "extra" (one of the paper's 9 additional soft objects).
        ycb_id: YCB id such as "056_tennis_ball"; None for extras.
        paper_name: the name the paper uses, or "".
        shape: one of SHAPES.
        dims_m: shape-specific sizes (m): sphere [diameter]; ellipsoid/box/compound [x, y, z] extents;
            cylinder [diameter, height]; cup [outer diameter, height, wall, bottom]; mesh [x, y, z] extents
            of the mesh in the object frame (`workbench.objects.mesh`).
        grasp_width_m: extent along local x, the pinch axis (m).
        mass_kg: mass (kg).
        friction: lateral friction coefficient (Bullet multiplies it with the other body's).
        spinning_friction: torsional friction lever (m).
        rolling_friction: rolling resistance lever (m).
        softness: "hard", "compliant" or "soft".
        contact_stiffness_n_per_m: PyBullet contact stiffness (N/m), combined in series with the other body's.
        contact_damping_n_s_per_m: PyBullet contact damping (N s/m), added to the other body's.
        mesh_path: absolute path of the visual mesh (.obj).
        urdf_path: absolute path of the URDF.
        notes: provenance and modelling choices.
    """

    key: str
    name: str
    source: Source
    ycb_id: str | None
    paper_name: str
    shape: Shape
    dims_m: tuple[float, ...]
    grasp_width_m: float
    mass_kg: float
    friction: float
    spinning_friction: float
    rolling_friction: float
    softness: Softness
    contact_stiffness_n_per_m: float
    contact_damping_n_s_per_m: float
    mesh_path: Path
    urdf_path: Path
    notes: str

    @property
    def is_ycb(self) -> bool:
        """True for objects of the YCB set."""
        return self.source == "ycb"


#: File name of a catalog inside a catalog folder.
CATALOG_FILE = "catalog.json"

#: An object key: lower-case letters, digits and underscores.
_KEY_PATTERN = re.compile(r"[a-z0-9_]+")


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
