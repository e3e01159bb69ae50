"""An object's geometry from its source row: the visual mesh, the mass properties and the collision elements.

Primitive shapes are analytic (their meshes from trimesh's primitives or `uv_ellipsoid`); the YCB-style meshes
come from `workbench.objects.ycb.shapes`; a compound is the union of its elements. Frames: the object frame has
its origin at the geometric centre (the centre of the bounding box of the shape), local x is the pinch axis,
local z is up when presented; the inertial frame sits at the centre of mass, axes parallel to the object frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from workbench.objects import urdf
from workbench.objects.sdf import BULLET_MESH_MARGIN_M
from workbench.objects.ycb import shapes as ycb_shapes
from workbench.objects.ycb.sources import Element, Source

#: Grid step of the numerical mass-property quadrature of compound shapes (m).
COMPOUND_GRID_STEP_M = 0.0004
#: Number of thin boxes round the cup's wall (and round its rim bead).
CUP_WALL_SEGMENTS = 24


def uv_ellipsoid(semi_axes_m: tuple[float, float, float], *, n_azimuth: int, n_polar: int) -> trimesh.Trimesh:
    """A latitude-longitude ellipsoid with vertices exactly at the six axis extremes.

    The quads of a sphere's latitude-longitude grid are planar, and an affine map keeps them planar, so the
    mesh is its own convex hull: usable directly as a Bullet convex collision shape.

    Args:
        semi_axes_m: (a, b, c), semi-axes along x, y, z (m).
        n_azimuth: vertices per ring, a multiple of 4 so that the +-x and +-y extremes are vertices.
        n_polar: polar segments, even so that the equator is a ring.

    Returns:
        A closed mesh with 2 + n_azimuth * (n_polar - 1) vertices.
    """
    if n_azimuth % 4 or n_polar % 2:
        raise ValueError("n_azimuth must be a multiple of 4 and n_polar even")
    a, b, c = semi_axes_m
    verts = [(0.0, 0.0, c)]
    for i in range(1, n_polar):
        theta = math.pi * i / n_polar
        for j in range(n_azimuth):
            phi = 2.0 * math.pi * j / n_azimuth
            verts.append((a * math.sin(theta) * math.cos(phi), b * math.sin(theta) * math.sin(phi),
                          c * math.cos(theta)))
    verts.append((0.0, 0.0, -c))
    return trimesh.Trimesh(np.array(verts), ycb_shapes.latlong_faces(n_azimuth, n_polar), process=False)


@dataclass(frozen=True)
class MassProperties:
    """Uniform-density mass properties in the object frame.

    Attributes:
        com_m: centre of mass (3,), m.
        inertia_kg_m2: inertia tensor about the centre of mass, axes of the object frame (3, 3), kg m^2.
    """

    com_m: np.ndarray
    inertia_kg_m2: np.ndarray


def _diag(ixx: float, iyy: float, izz: float) -> np.ndarray:
    return np.diag([ixx, iyy, izz]).astype(float)


def mass_properties(src: Source) -> MassProperties:
    """Mass properties of the real shape (uniform density, the catalog mass).

    Analytic for sphere, ellipsoid, cylinder and box; numerical quadrature over a regular grid for the
    union of a compound's elements (overlaps counted once).
    """
    m = src.mass_g / 1000.0
    d = [x / 1000.0 for x in src.dims_mm]
    zero = np.zeros(3)
    if src.shape == "sphere":
        r = d[0] / 2.0
        i = 0.4 * m * r * r
        return MassProperties(zero, _diag(i, i, i))
    if src.shape == "ellipsoid":
        a, b, c = (x / 2.0 for x in d)
        return MassProperties(zero, _diag(m * (b * b + c * c) / 5, m * (a * a + c * c) / 5, m * (a * a + b * b) / 5))
    if src.shape == "cylinder":
        r, h = d[0] / 2.0, d[1]
        ixx = m * (3 * r * r + h * h) / 12.0
        return MassProperties(zero, _diag(ixx, ixx, m * r * r / 2.0))
    if src.shape == "box":
        x, y, z = d
        return MassProperties(zero, _diag(m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12))
    if src.shape == "compound":
        return _compound_mass_properties(src.elements, m)
    if src.shape == "mesh":
        mesh = ycb_shapes.visual_mesh_m(src.key)
        scale = m / float(mesh.volume)  # uniform density
        com = np.where(np.abs(mesh.center_mass) < 1e-9, 0.0, mesh.center_mass)
        inertia = np.asarray(mesh.moment_inertia) * scale
        inertia = np.where(np.abs(inertia) < 1e-9 * np.trace(inertia), 0.0, inertia)
        return MassProperties(np.asarray(com, dtype=float), inertia)
    raise ValueError(f"unknown shape {src.shape!r}")


def _element_semi_axes_m(el: Element) -> np.ndarray:
    if el.kind == "sphere":
        return np.full(3, el.size_mm[0] / 2000.0)
    return np.array(el.size_mm) / 2000.0


def _compound_mass_properties(elements: tuple[Element, ...], mass_kg: float) -> MassProperties:
    """Midpoint-rule quadrature of the union of ellipsoids/spheres on a COMPOUND_GRID_STEP_M grid."""
    centres = np.array([el.centre_mm for el in elements]) / 1000.0
    semis = np.array([_element_semi_axes_m(el) for el in elements])
    lo, hi = (centres - semis).min(axis=0), (centres + semis).max(axis=0)
    h = COMPOUND_GRID_STEP_M
    # Cell centres symmetric about the box centre, so symmetric shapes give symmetric sums.
    counts = [int(math.ceil((hi[k] - lo[k]) / h)) for k in range(3)]
    axes = [(lo[k] + hi[k]) / 2.0 + h * (np.arange(counts[k]) - (counts[k] - 1) / 2.0) for k in range(3)]
    gx, gy = np.meshgrid(axes[0], axes[1], indexing="ij")
    gx, gy = gx.ravel(), gy.ravel()
    n = 0
    s1 = np.zeros(3)
    s2 = np.zeros((3, 3))
    for z in axes[2]:
        inside = np.zeros(gx.shape, dtype=bool)
        for c, s in zip(centres, semis):
            inside |= ((gx - c[0]) / s[0]) ** 2 + ((gy - c[1]) / s[1]) ** 2 + ((z - c[2]) / s[2]) ** 2 <= 1.0
        if not inside.any():
            continue
        p = np.stack([gx[inside], gy[inside], np.full(int(inside.sum()), z)], axis=1)
        n += len(p)
        s1 += p.sum(axis=0)
        s2 += p.T @ p
    com = s1 / n
    second = s2 / n - np.outer(com, com)  # E[(p - com)(p - com)^T]
    inertia = mass_kg * (np.trace(second) * np.eye(3) - second)
    # Quadrature residue on symmetry planes (float round-off, ~1e-19) is zeroed, not written to the URDF.
    com = np.where(np.abs(com) < 1e-9, 0.0, com)
    inertia = np.where(np.abs(inertia) < 1e-9 * np.trace(inertia), 0.0, inertia)
    return MassProperties(com, inertia)


def visual_mesh(src: Source) -> trimesh.Trimesh:
    """The display mesh of the real shape, in the object frame (m)."""
    if src.shape == "mesh":
        return ycb_shapes.visual_mesh_m(src.key)
    d = [x / 1000.0 for x in src.dims_mm]
    if src.shape == "sphere":
        return trimesh.creation.icosphere(subdivisions=3, radius=d[0] / 2.0)
    if src.shape == "ellipsoid":
        return uv_ellipsoid(tuple(x / 2.0 for x in d), n_azimuth=48, n_polar=24)
    if src.shape == "cylinder":
        return trimesh.creation.cylinder(radius=d[0] / 2.0, height=d[1], sections=64)
    if src.shape == "box":
        return trimesh.creation.box(extents=d)
    if src.shape == "compound":
        parts = []
        for el in src.elements:
            semi = _element_semi_axes_m(el)
            if el.kind == "sphere":
                part = trimesh.creation.icosphere(subdivisions=3, radius=float(semi[0]))
            else:
                part = uv_ellipsoid(tuple(float(s) for s in semi), n_azimuth=48, n_polar=24)
            part.apply_translation(np.array(el.centre_mm) / 1000.0)
            parts.append(part)
        # Overlapping closed shells: fine for display (no boolean engine needed).
        return trimesh.util.concatenate(parts)
    raise ValueError(f"unknown shape {src.shape!r}")


def collision_hull(semi_axes_m: np.ndarray) -> trimesh.Trimesh:
    """Low-poly convex ellipsoid (222 vertices), shrunk by Bullet's margin so the contact surface is true size."""
    semi = tuple(float(s) - BULLET_MESH_MARGIN_M for s in semi_axes_m)
    return uv_ellipsoid(semi, n_azimuth=20, n_polar=12)


def collision_elements(src: Source) -> tuple[list[urdf.Collision], dict[str, trimesh.Trimesh]]:
    """The URDF's collision elements and the collision meshes they reference (file name -> mesh, m)."""
    d = [x / 1000.0 for x in src.dims_mm]
    meshes: dict[str, trimesh.Trimesh] = {}
    out: list[urdf.Collision] = []
    if src.shape == "sphere":
        out.append(urdf.Collision("sphere", urdf.sphere(d[0] / 2)))
    elif src.shape == "cylinder":
        out.append(urdf.Collision("cylinder", urdf.cylinder(d[0] / 2, d[1])))
    elif src.shape == "box":
        out.append(urdf.Collision("box", urdf.box(d)))
    elif src.shape == "ellipsoid":
        fname = f"{src.key}_collision.obj"
        meshes[fname] = collision_hull(np.array(d) / 2.0)
        out.append(urdf.Collision("hull", urdf.mesh(f"../meshes/{fname}")))
    elif src.shape == "mesh" and src.key in ycb_shapes.SWEPT and ycb_shapes.SWEPT[src.key].cup is not None:
        shape = ycb_shapes.SWEPT[src.key]
        for name, xyz, rpy, size in ycb_shapes.cup_collision_boxes(shape, CUP_WALL_SEGMENTS):
            out.append(urdf.Collision(name, urdf.box(size), xyz, rpy))
        radius, length, zc = ycb_shapes.cup_bottom_disc(shape)
        out.append(urdf.Collision("bottom", urdf.cylinder(radius, length), (0.0, 0.0, zc)))
    elif src.shape == "mesh":
        for n, part in enumerate(ycb_shapes.collision_parts_m(src.key, BULLET_MESH_MARGIN_M)):
            fname = f"{src.key}_collision_{n:02d}.obj"
            meshes[fname] = part
            out.append(urdf.Collision(f"part_{n:02d}", urdf.mesh(f"../meshes/{fname}")))
    elif src.shape == "compound":
        for el in src.elements:
            centre = np.array(el.centre_mm) / 1000.0
            semi = _element_semi_axes_m(el)
            if el.kind == "sphere":
                out.append(urdf.Collision(el.label, urdf.sphere(semi[0]), centre))
            else:
                fname = f"{src.key}_collision_{el.label}.obj"
                hull = collision_hull(semi)
                hull.apply_translation(centre)
                meshes[fname] = hull
                out.append(urdf.Collision(el.label, urdf.mesh(f"../meshes/{fname}")))
    else:
        raise ValueError(f"unknown shape {src.shape!r}")
    return out, meshes
