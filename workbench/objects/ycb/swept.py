"""The swept YCB-style bodies: the two round cans, the potted meat can and the cup.

These are not star-shaped about their centre (a can's recessed ends, a cup's inside), so they are built from
a profile instead of r = R(theta, phi): a closed (rho, z) outline from the axis at the bottom round to the axis
at the top, swept round a rounded rectangle whose straight sides have half-lengths (sx, sy) and whose corners
have radius rho (`swept_mesh`). With sx = sy = 0 the section is a circle of radius rho: a body of revolution.
Offsetting a rounded rectangle outward by d gives the rounded rectangle with the same straight sides and corner
radius rho + d, so an outline in rho is an outline in "distance from the body's side" as well. Every ring has the
same vertices in the same order, the outline's first and last points lie on the axis (one vertex each): the mesh
is closed and consistently wound by construction.

Collision: hulls of z slabs of the surface (`collision_parts_m`); the cup's wall as thin boxes
(`cup_collision_boxes`) and a bottom disc (`cup_bottom_disc`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from workbench.objects.ycb.surfaces import centred_m, hull_faces

#: Vertices per quarter-circle corner of a swept section (a circle: 4 x this = 96, 2.2 mm apart on the 78 mm
#: chips-can lid, 1.7 mm on the tomato can).
N_CORNER = 24
#: Greatest spacing of the outline's points: along straight runs, and round its rounded corners and beads (mm).
OUTLINE_STEP_MM = 4.0
ARC_STEP_MM = 0.6
#: Greatest spacing of the vertices along a straight side of a section (mm).
STRAIGHT_STEP_MM = 3.0


def section_ring(rho: float, straight_mm: tuple[float, float], side_counts: tuple[int, int]) -> np.ndarray:
    """(x, y) of one section ring (mm), counter-clockwise: a rounded rectangle with corner radius `rho` whose
    corner centres are (+-sx, +-sy); each quarter corner has N_CORNER vertices, the sides along x and y
    side_counts[0] and [1] vertices (0 where the side has no length). The first vertex is (sx + rho, sy): on a
    circle, angle 0 (+x)."""
    sx, sy = straight_mm
    centres = ((sx, sy), (-sx, sy), (-sx, -sy), (sx, -sy))
    sides = ((2.0 * sx, side_counts[0]), (2.0 * sy, side_counts[1]), (2.0 * sx, side_counts[0]),
             (2.0 * sy, side_counts[1]))  # the side after corner k, from its end to corner k + 1
    pts = []
    for k, ((cx, cy), (length, n)) in enumerate(zip(centres, sides)):
        a0 = 0.5 * math.pi * k
        for j in range(N_CORNER):
            a = a0 + 0.5 * math.pi * j / N_CORNER
            pts.append((cx + rho * math.cos(a), cy + rho * math.sin(a)))
        a1 = a0 + 0.5 * math.pi  # the corner's end; the side runs along the direction a1 + 90 deg
        ex, ey = cx + rho * math.cos(a1), cy + rho * math.sin(a1)
        dx, dy = -math.sin(a1), math.cos(a1)
        pts.extend((ex + dx * length * i / n, ey + dy * length * i / n) for i in range(n))
    return np.array(pts, dtype=float)


def _side_counts(straight_mm: tuple[float, float]) -> tuple[int, int]:
    """Vertices on the section's sides along x and along y (STRAIGHT_STEP_MM apart; 0 where no side)."""
    return tuple(int(math.ceil(2.0 * s / STRAIGHT_STEP_MM)) if s > 0 else 0 for s in straight_mm)


def swept_mesh(outline_mm: np.ndarray, straight_mm: tuple[float, float], *,
               cap_step_mm: float = 4.0) -> trimesh.Trimesh:
    """The closed mesh (mm) of a section swept along a (rho, z) outline.

    Args:
        outline_mm: (n, 2) points (rho, z) from the bottom end's edge round the outside (and, for a cup, the
            inside) to the top end's edge, all rho > 0; the ends are closed by flat caps at the first and last
            point's z, triangulated as concentric scaled copies of their edge section about the axis (so that no
            triangle is long: the signed-distance build's cost grows with the largest triangle).
        straight_mm: (sx, sy), half-lengths of the section's straight sides; (0, 0): a body of revolution.
        cap_step_mm: greatest radial spacing of the cap rings.
    """
    out = np.asarray(outline_mm, dtype=float)
    if np.any(out[:, 0] <= 0.0):
        raise ValueError("every outline point needs rho > 0 (the caps close the ends)")
    sx, sy = straight_mm
    counts = _side_counts(straight_mm)

    def cap(rho: float, z: float, outward: bool) -> list[np.ndarray]:
        reach = rho + max(sx, sy)  # the edge's farthest distance from the axis
        n = max(1, int(math.ceil(reach / cap_step_mm)))
        fs = [i / n for i in range(1, n)]  # scale factors of the inner rings, center outward
        rings = [ring(rho * f, (sx * f, sy * f), z) for f in fs]
        return rings if outward else rings[::-1]

    def ring(rho: float, straight: tuple[float, float], z: float) -> np.ndarray:
        xy = section_ring(rho, straight, counts)
        return np.column_stack([xy, np.full(len(xy), z)])

    rings = (cap(out[0, 0], out[0, 1], True) + [ring(rho, (sx, sy), z) for rho, z in out]
             + cap(out[-1, 0], out[-1, 1], False))
    m = len(rings[0])
    verts = np.vstack([[0.0, 0.0, out[0, 1]], *rings, [0.0, 0.0, out[-1, 1]]])
    n_rings = len(rings)
    idx = lambda i, j: 1 + i * m + (j % m)  # noqa: E731  ring i (in outline order), vertex j
    last = 1 + n_rings * m
    faces = []
    for j in range(m):
        faces.append((0, idx(0, j + 1), idx(0, j)))
        for i in range(n_rings - 1):
            faces.append((idx(i, j), idx(i, j + 1), idx(i + 1, j + 1)))
            faces.append((idx(i, j), idx(i + 1, j + 1), idx(i + 1, j)))
        faces.append((last, idx(n_rings - 1, j), idx(n_rings - 1, j + 1)))
    faces = np.array(faces)
    mesh = trimesh.Trimesh(verts, faces, process=False)
    if mesh.volume < 0:  # an outline traversed the other way round
        mesh = trimesh.Trimesh(verts, faces[:, ::-1], process=False)
    return mesh


def rounded_outline(points_mm: list[tuple[float, float]], radius_mm: float) -> np.ndarray:
    """A (rho, z) polyline with every interior corner rounded by a tangent arc (radius clipped to half the
    shorter neighbouring segment; points ARC_STEP_MM apart), straight runs resampled to OUTLINE_STEP_MM."""
    pts = np.asarray(points_mm, dtype=float)
    out = [pts[0]]
    for k in range(1, len(pts) - 1):
        a, b, c = pts[k - 1], pts[k], pts[k + 1]
        u, v = (a - b), (c - b)
        lu, lv = np.linalg.norm(u), np.linalg.norm(v)
        u, v = u / lu, v / lv
        cos_t = float(np.clip(u @ v, -1.0, 1.0))
        half = 0.5 * math.acos(cos_t)  # half the interior angle
        if abs(math.pi - 2 * half) < 1e-9:  # straight through
            out.append(b)
            continue
        t = min(radius_mm / math.tan(half), 0.5 * min(lu, lv))  # tangent length
        r = t * math.tan(half)
        p0, p1 = b + u * t, b + v * t
        bis = (u + v) / np.linalg.norm(u + v)
        centre = b + bis * (r / math.sin(half))
        a0, a1 = math.atan2(*(p0 - centre)[::-1]), math.atan2(*(p1 - centre)[::-1])
        da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
        n = max(2, int(math.ceil(abs(da) * r / ARC_STEP_MM)))
        for i in range(n + 1):
            ang = a0 + da * i / n
            out.append(centre + r * np.array([math.cos(ang), math.sin(ang)]))
    out.append(pts[-1])
    return _resample(np.array(out), OUTLINE_STEP_MM)


def _resample(poly: np.ndarray, step_mm: float = OUTLINE_STEP_MM) -> np.ndarray:
    """Insert points on every segment longer than step_mm; drop repeated points."""
    res = [poly[0]]
    for a, b in zip(poly[:-1], poly[1:]):
        n = int(math.ceil(np.linalg.norm(b - a) / step_mm))
        for i in range(1, n + 1):
            res.append(a + (b - a) * i / n)
    res = np.array(res)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(res, axis=0), axis=1) > 1e-9])
    return res[keep]


def _with_levels(outline_mm: np.ndarray, levels_mm: tuple[float, ...]) -> np.ndarray:
    """The outline with a point inserted wherever a segment crosses one of the z levels (so that collision slabs
    can end on a ring of the surface)."""
    out = [outline_mm[0]]
    for a, b in zip(outline_mm[:-1], outline_mm[1:]):
        cuts = sorted(((z - a[1]) / (b[1] - a[1]) for z in levels_mm
                       if (a[1] - z) * (b[1] - z) < 0), key=float)
        out.extend(a + (b - a) * t for t in cuts)
        out.append(b)
    return np.array(out)


def _arc(centre: tuple[float, float], radius: float, a0_deg: float, a1_deg: float, n: int) -> list[tuple[float, float]]:
    """n + 1 points (rho, z) on a circular arc from angle a0 to a1 (degrees, from +rho toward +z)."""
    return [(centre[0] + radius * math.cos(math.radians(a0_deg + (a1_deg - a0_deg) * i / n)),
             centre[1] + radius * math.sin(math.radians(a0_deg + (a1_deg - a0_deg) * i / n))) for i in range(n + 1)]


@dataclass(frozen=True)
class SweptSpec:
    """One swept YCB-style shape (a can, the cup, the potted meat can): its outline, section, collision, sources.

    Attributes:
        outline_mm: (rho, z) outline, see `swept_mesh`; z spans -height/2..height/2 (the frame's origin is the
            bounding box's centre).
        straight_mm: the section's straight half-lengths (sx, sy); (0, 0) for a body of revolution.
        collision_slabs_mm: z ranges (mm) whose surface points are each hulled into one convex collision part;
            empty for the cup, whose wall is thin boxes (`cup_collision_boxes`).
        features: every dimension and its source, for the catalog notes and the README.
        body_mm: the body's extents (x, y, z) without the rims, which the reference table gives (checked by the
            tests to 1 mm).
        cup: for the cup, the numbers its collision boxes are built from; else None.
    """

    outline_mm: np.ndarray
    straight_mm: tuple[float, float]
    collision_slabs_mm: tuple[tuple[float, float], ...]
    features: str
    body_mm: tuple[float, float, float]
    cup: dict | None = None

    @property
    def slabs(self) -> int:
        return len(self.collision_slabs_mm)


def _can_outline(*, height: float, body_r: float, bottom_seam_r: float, bottom_seam_h: float, top_r: float,
                 top_h: float, recess: float, top_recess: float, seam_inner_dr: float = 2.4,
                 corner_r: float = 0.8) -> np.ndarray:
    """A can's (rho, z) outline: recessed end panels inside a seam (rim) at each end, the body between."""
    h = height / 2.0
    pts = [(bottom_seam_r - seam_inner_dr - 0.6, -h + recess),  # bottom panel's edge
           (bottom_seam_r - seam_inner_dr, -h), (bottom_seam_r, -h), (bottom_seam_r, -h + bottom_seam_h),
           (body_r, -h + bottom_seam_h + (bottom_seam_r - body_r)),  # 45 deg shoulder down to the body
           (body_r, h - top_h - (top_r - body_r)), (top_r, h - top_h), (top_r, h)]
    if top_recess > 0:
        pts += [(top_r - seam_inner_dr, h), (top_r - seam_inner_dr - 0.6, h - top_recess)]
    else:
        pts += [(top_r - 6.0, h)]  # a flat lid: the corner at the rim is rounded, the cap closes the rest
    return rounded_outline(pts, corner_r)


def _potted_meat_outline() -> np.ndarray:
    """The potted meat can's outline in corner radius: 18 mm corners (the body), a 2 mm bottom edge, a seam
    flange 2.6 mm proud over the top 4 mm round a 3 mm recessed lid."""
    h = 41.0
    pts = [(14.0, -h), (18.0, -h), (18.0, h - 4.0 - 2.6), (20.6, h - 4.0), (20.6, h), (18.2, h), (17.6, h - 3.0)]
    out = rounded_outline(pts, 0.8)
    # the bottom edge is rounded more (2 mm, the scan): replace the first corner
    bottom = [(14.0, -h)] + _arc((16.0, -h + 2.0), 2.0, -90.0, 0.0, 6)
    rest = out[out[:, 1] > -h + 2.0 + 1e-9]
    return _resample(np.vstack([bottom, rest]))


def _cup_outline(p: dict) -> np.ndarray:
    """The cup's outline: tapered outer wall from the base up to the rolled rim (a round bead), over the bead
    and down the inner wall (parallel to the outer, `wall` thick horizontally) to the inner bottom."""
    h = p["height_mm"] / 2.0
    rr = p["bead_diameter_mm"] / 2.0
    cx, cz = p["rim_diameter_mm"] / 2.0 - rr, h - rr  # the bead's centre
    r_in_top = cx - rr  # the inner wall meets the bead's inner side
    r_out_top = r_in_top + p["wall_mm"]  # the outer wall at the bead's centre height
    rb = p["base_diameter_mm"] / 2.0
    k = (r_out_top - rb) / (cz + h)  # taper: d rho / d z of the walls
    a_start = -math.degrees(math.acos(min(1.0, (r_out_top - cx) / rr)))  # where the outer wall meets the bead
    pts = [(rb - 6.0, -h)] + _arc((rb - 1.0, -h + 1.0), 1.0, -90.0, 0.0, 6)  # base, 1 mm edge round
    # the rolled rim, through its outermost (0 deg) and topmost (90 deg) points, which set the extents
    pts += (_arc((cx, cz), rr, a_start, 0.0, 6) + _arc((cx, cz), rr, 0.0, 90.0, 8)[1:]
            + _arc((cx, cz), rr, 90.0, 180.0, 8)[1:])
    z_floor = -h + p["bottom_mm"]
    r_in_floor = rb + k * (z_floor + h) - p["wall_mm"]
    pts += [(r_in_floor, z_floor), (r_in_floor - 6.0, z_floor)]
    return _resample(np.array(pts), 3.0)


CUP = {"rim_diameter_mm": 71.5, "height_mm": 71.5, "base_diameter_mm": 60.0, "bead_diameter_mm": 3.0,
       "wall_mm": 2.0, "bottom_mm": 2.0}

#: Swept shapes (catalog key -> shape). Body sizes are objects_reference.csv's; feature sizes name their source.
SWEPT: dict[str, SweptSpec] = {
    "tomato_soup_can": SweptSpec(
        _with_levels(_can_outline(height=101.0, body_r=33.0, bottom_seam_r=34.13, bottom_seam_h=3.0, top_r=34.13,
                                  top_h=3.0, recess=3.0, top_recess=3.0), (-45.5, 45.5)),
        (0.0, 0.0), ((-50.5, -45.5), (-45.5, 45.5), (45.5, 50.5)),
        "66 mm body, 101 mm tall (objects_reference.csv; the YCB 005 scan's body measures 65.8 mm, its median "
        "radius over 6-93 mm, RobotLocomotion/models ycb/meshes/005_tomato_soup_can_textured); a double seam at "
        "each end 68.3 mm across (the can size 211 x 400: 2 11/16 in over the seam, 4 in tall), 1.1 mm proud of "
        "the body and 3 mm tall (the scan's seam bands: radius 34.0-34.2 mm over the last 3-4 mm); end panels "
        "recessed 3 mm inside the seams (the scan shows 3-5 mm; estimate); no ribs: the scan's body radius is "
        "constant to 0.2 mm under the paper label, so the body is smooth",
        (66.0, 66.0, 101.0)),
    "chips_can": SweptSpec(
        _with_levels(_can_outline(height=242.0, body_r=37.5, bottom_seam_r=38.5, bottom_seam_h=3.0, top_r=39.0,
                                  top_h=10.0, recess=3.0, top_recess=0.0, corner_r=1.0), (-116.0, 108.5)),
        (0.0, 0.0), ((-121.0, -116.0), (-116.0, 108.5), (108.5, 121.0)),
        "75 mm tube, 242 mm tall (objects_reference.csv); the steel bottom end's seam 1 mm proud and 3 mm tall "
        "with its panel recessed 3 mm (estimates: a food can's double seam, as the tomato can's); the plastic lid "
        "snapped over the top rim 1.5 mm proud and 10 mm deep, flat-topped (estimates; no scan or published "
        "dimension of 001_chips_can's rims was found)",
        (75.0, 75.0, 242.0)),
    "potted_meat_can": SweptSpec(
        _with_levels(_potted_meat_outline(), (33.5,)), (25.0 - 18.0, 48.5 - 18.0), ((-41.0, 33.5), (33.5, 41.0)),
        "50 x 97 mm body, 82 mm tall (objects_reference.csv); measured on the YCB 010 scan (RobotLocomotion/models "
        "ycb/meshes/010_potted_meat_can_textured, 51.6 x 96.1 x 83.4 mm): vertical edges rounded with an 18 mm "
        "radius (its horizontal sections fit 18 mm to 0.5 mm), the lid's seam flange 2.6 mm proud of the body "
        "over the top 4 mm, the bottom edge rounded 2 mm; the lid recessed 3 mm inside the flange (estimate)",
        (50.0, 97.0, 82.0)),
    "yellow_cup": SweptSpec(
        _cup_outline(CUP), (0.0, 0.0), (),
        "71.5 mm across the rim, 71.5 mm tall (objects_reference.csv, YCB 065-d); tapered to a 60 mm base (a "
        "3.9 deg draft; estimate: no scan or published dimension of the 065 cups' taper was found); the rim "
        "rolled into a round 3 mm bead, 1 mm proud of the outer wall (estimate); wall and bottom 2 mm (thicker "
        "than the real ~1 mm so that 1 ms contacts never tunnel)",
        (71.5, 71.5, 71.5), CUP),
}


def visual_mesh_m(shape: SweptSpec) -> trimesh.Trimesh:
    """A swept shape's surface in metres, in the catalog frame."""
    return centred_m(swept_mesh(shape.outline_mm, shape.straight_mm))


def collision_parts_m(shape: SweptSpec, margin_m: float) -> list[trimesh.Trimesh]:
    """Convex collision parts of a swept shape (m, catalog frame): the hull of the surface's vertices in each z
    slab, its faces moved inward by the margin (the half-spaces offset: exact on flat and straight sides, where
    moving vertices along averaged normals would not be)."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    mesh = visual_mesh_m(shape)
    v = np.asarray(mesh.vertices, dtype=float)
    # every second vertex of each ring (and the axis points): 48 sides on a can, whose facets lie at most
    # R (1 - cos(pi / 48)) = 0.07 mm inside the 33 mm tomato can's surface
    m = len(section_ring(1.0, shape.straight_mm, _side_counts(shape.straight_mm)))
    keep = np.ones(len(v), dtype=bool)
    keep[1:-1] = ((np.arange(len(v) - 2) % m) % 2) == 0
    v = v[keep]
    parts = []
    for lo, hi in shape.collision_slabs_mm:
        sel = v[(v[:, 2] >= lo / 1000.0 - 1e-9) & (v[:, 2] <= hi / 1000.0 + 1e-9)]
        hull = ConvexHull(sel)
        eq = hull.equations.copy()
        eq[:, 3] += margin_m
        inner = HalfspaceIntersection(eq, sel[hull.vertices].mean(axis=0)).intersections
        # the offset hull's vertices, rounded to the OBJ files' micrometre so that the written part is its own hull
        inner = np.round(inner, 6)
        h2 = ConvexHull(inner)
        pts = inner[h2.vertices]
        order = np.lexsort(pts.T[::-1])  # a fixed vertex order, whatever qhull's
        pts = pts[order]
        h3 = ConvexHull(pts)
        parts.append(trimesh.Trimesh(pts, hull_faces(h3), process=False))
    return parts


def cup_collision_boxes(shape: SweptSpec, n: int) -> list[tuple[str, tuple, tuple, tuple]]:
    """The cup's collision: (name, centre xyz m, rpy rad, box size m) of n wall boxes tilted to the taper, whose
    outer faces touch the outer wall's cone along a generatrix, and n rim boxes round the bead (outer faces
    tangent to the rim circle, so that the extent along x is the rim diameter). URDF boxes are true size in
    Bullet (their margin lies inside), so a 2 mm wall stays 2 mm, which a 1 mm-margin hull could not."""
    p = shape.cup
    h = p["height_mm"] / 2.0
    rr = p["bead_diameter_mm"] / 2.0
    cx, cz = p["rim_diameter_mm"] / 2.0 - rr, h - rr
    t = p["wall_mm"]
    r_out_top = cx - rr + t
    rb = p["base_diameter_mm"] / 2.0
    z_top = cz - rr * math.sin(math.acos(min(1.0, (r_out_top - cx) / rr)))  # the outer wall meets the bead
    k = (r_out_top - rb) / (cz + h)
    r1 = rb + k * (z_top + h)
    beta = math.atan2(r1 - rb, z_top + h)  # the wall's lean outward from vertical
    length = math.hypot(r1 - rb, z_top + h)
    width = 2.0 * r1 * math.tan(math.pi / n)  # closes the polygon at the top (wider lower down: overlaps)
    rm, zm = (rb + r1) / 2.0 - t / 2.0 * math.cos(beta), (-h + z_top) / 2.0 + t / 2.0 * math.sin(beta)
    boxes = []
    for j in range(n):
        phi = 2.0 * math.pi * j / n
        boxes.append((f"wall_{j:02d}", (rm * math.cos(phi) / 1000, rm * math.sin(phi) / 1000, zm / 1000),
                      (0.0, beta, phi), (t / 1000, width / 1000, length / 1000)))
    rim_r = p["rim_diameter_mm"] / 2.0
    bead_width = 2.0 * rim_r * math.tan(math.pi / n)
    for j in range(n):
        phi = 2.0 * math.pi * j / n
        rc = rim_r - rr
        boxes.append((f"rim_{j:02d}", (rc * math.cos(phi) / 1000, rc * math.sin(phi) / 1000, cz / 1000),
                      (0.0, 0.0, phi), (2 * rr / 1000, bead_width / 1000, 2 * rr / 1000)))
    return boxes


def cup_bottom_disc(shape: SweptSpec) -> tuple[float, float, float]:
    """The cup's bottom disc: (radius, length, centre z), m: the base's radius less the wall, the bottom's
    thickness, inside the wall boxes."""
    p = shape.cup
    return ((p["base_diameter_mm"] / 2.0 - p["wall_mm"] / 2.0) / 1000, p["bottom_mm"] / 1000,
            (-p["height_mm"] / 2.0 + p["bottom_mm"] / 2.0) / 1000)
