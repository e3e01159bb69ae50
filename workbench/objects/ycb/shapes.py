"""The YCB-style shapes by catalog key: the surfaces of the objects whose real shape is not a primitive.

Eight are star-shaped surfaces r = R(theta, phi) (`workbench.objects.ycb.surfaces`: the fruit and the baseball);
the cup, the two round cans and the potted meat can are not star-shaped (recessed end panels, the cup's inside)
and are swept outlines (`workbench.objects.ycb.swept`), with their own collision (hulls of z slabs; the cup's
wall as thin boxes, `cup_collision_boxes`). Every mesh is closed; the taxels feel it through
`workbench.objects.sdf.GridSDF`, Bullet its convex collision parts.
"""

from __future__ import annotations

import trimesh

from workbench.objects.ycb import surfaces, swept
from workbench.objects.ycb.surfaces import N_AZIMUTH_COLLISION, N_POLAR_COLLISION, SHAPES, ShapeSpec, latlong_faces
from workbench.objects.ycb.swept import SWEPT, SweptSpec, cup_bottom_disc, cup_collision_boxes, swept_mesh

__all__ = ["N_AZIMUTH_COLLISION", "N_POLAR_COLLISION", "SHAPES", "SWEPT", "ShapeSpec", "SweptSpec", "collision_parts_m",
           "cup_bottom_disc", "cup_collision_boxes", "latlong_faces", "swept_mesh", "visual_mesh_m"]


def visual_mesh_m(key: str) -> trimesh.Trimesh:
    """The object's surface in metres, origin at its bounding-box centre (the catalog frame).

    Raises:
        KeyError: a key that is neither in `SHAPES` nor in `SWEPT`.
    """
    if key in SWEPT:
        return swept.visual_mesh_m(SWEPT[key])
    return surfaces.visual_mesh_m(SHAPES[key])


def collision_parts_m(key: str, margin_m: float) -> list[trimesh.Trimesh]:
    """Convex collision parts (m, catalog frame): hulls of z slabs of the surface, moved inward by the margin (m).

    Raises:
        KeyError: a key that is neither in `SHAPES` nor in `SWEPT`.
    """
    if key in SWEPT:
        return swept.collision_parts_m(SWEPT[key], margin_m)
    return surfaces.collision_parts_m(SHAPES[key], margin_m)
