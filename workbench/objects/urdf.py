"""An object's URDF text: one rigid link with its contact parameters, inertia, visual mesh and collision elements.

The one writer of object URDFs, for the built-in set (`workbench.objects.ycb.generate`, which writes
`objects_ycb/urdf/`) and for the objects made from a user's mesh (`workbench.objects.mesh`). Every number goes
through `number`, so the text of a given object never depends on float noise beyond 7 significant digits. The
link is named "base"; its frame is the object frame (objects_ycb/README.md, Frames), its inertial frame sits at
the centre of mass with axes parallel to the object frame.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Collision", "box", "cylinder", "mesh", "number", "object_urdf", "origin", "sphere"]


def number(x: float) -> str:
    """A float for URDF text: at most 7 significant digits (`format(x, ".7g")`).

    >>> number(0.0001100000001), number(200000.0), number(1.0)
    ('0.00011', '200000', '1')
    """
    return f"{x:.7g}"


def origin(xyz: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0), rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> str:
    """An `<origin>` element: position xyz (m) and roll-pitch-yaw rpy (rad)."""
    return f'<origin xyz="{" ".join(number(v) for v in xyz)}" rpy="{" ".join(number(v) for v in rpy)}"/>'


def sphere(radius_m: float) -> str:
    """A `<sphere>` geometry of radius (m)."""
    return f'<sphere radius="{number(radius_m)}"/>'


def cylinder(radius_m: float, length_m: float) -> str:
    """A `<cylinder>` geometry, axis along z: radius and length (m)."""
    return f'<cylinder radius="{number(radius_m)}" length="{number(length_m)}"/>'


def box(size_m: Sequence[float]) -> str:
    """A `<box>` geometry of full extents along x, y, z (m)."""
    return f'<box size="{" ".join(number(v) for v in size_m)}"/>'


def mesh(filename: str) -> str:
    """A `<mesh>` geometry: a file relative to the URDF's folder, in metres."""
    return f'<mesh filename="{filename}"/>'


@dataclass(frozen=True)
class Collision:
    """One `<collision>` element of the link.

    Attributes:
        name: the element's name.
        geometry: its geometry element (`sphere`, `cylinder`, `box` or `mesh`).
        xyz_m: its origin in the object frame (m).
        rpy_rad: its orientation, roll-pitch-yaw (rad).
    """

    name: str
    geometry: str
    xyz_m: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
    rpy_rad: Sequence[float] = (0.0, 0.0, 0.0)

    def text(self) -> str:
        """The element, indented for the link."""
        return (f'    <collision name="{self.name}">\n      {origin(self.xyz_m, self.rpy_rad)}\n'
                f"      <geometry>{self.geometry}</geometry>\n    </collision>")


def object_urdf(*, key: str, comment: str, friction: float, contact: Mapping[str, float], mass_kg: float,
                com_m: Sequence[float] | np.ndarray, inertia_kg_m2: np.ndarray, visual_mesh: str,
                rgba: Sequence[float], collisions: Sequence[Collision]) -> str:
    """The URDF text of an object.

    Args:
        key: the object's key (the robot's and the material's name).
        comment: the text of the XML comment after the declaration (may span lines).
        friction: lateral friction coefficient.
        contact: "spinning_friction" (m), "rolling_friction" (m), "contact_stiffness_n_per_m" (N/m) and
            "contact_damping_n_s_per_m" (N s/m), as `workbench.objects.contact.contact_parameters` gives them.
        mass_kg: mass (kg).
        com_m: centre of mass in the object frame (3,), m.
        inertia_kg_m2: inertia tensor about the centre of mass, object-frame axes (3, 3), kg m^2.
        visual_mesh: the visual mesh file, relative to the URDF's folder.
        rgba: the visual colour (4,), each in [0, 1].
        collisions: the collision elements, in order.

    Returns:
        The text, ending with a newline.
    """
    i = np.asarray(inertia_kg_m2)
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- {comment} -->",
        f'<robot name="{key}">',
        '  <link name="base">',
        "    <contact>",
        f'      <lateral_friction value="{number(friction)}"/>',
        f'      <spinning_friction value="{number(contact["spinning_friction"])}"/>',
        f'      <rolling_friction value="{number(contact["rolling_friction"])}"/>',
        f'      <stiffness value="{number(contact["contact_stiffness_n_per_m"])}"/>',
        f'      <damping value="{number(contact["contact_damping_n_s_per_m"])}"/>',
        "    </contact>",
        "    <inertial>",
        f"      {origin(com_m)}",
        f'      <mass value="{number(mass_kg)}"/>',
        f'      <inertia ixx="{number(i[0, 0])}" ixy="{number(i[0, 1])}" ixz="{number(i[0, 2])}" '
        f'iyy="{number(i[1, 1])}" iyz="{number(i[1, 2])}" izz="{number(i[2, 2])}"/>',
        "    </inertial>",
        '    <visual name="visual">',
        f"      {origin()}",
        f"      <geometry>{mesh(visual_mesh)}</geometry>",
        f'      <material name="{key}"><color rgba="{" ".join(number(c) for c in rgba)}"/></material>',
        "    </visual>",
        *(c.text() for c in collisions),
        "  </link>",
        "</robot>",
    ]
    return "\n".join(lines) + "\n"
