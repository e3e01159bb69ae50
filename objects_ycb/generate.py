"""Generate the 30-object set: one visual mesh, one URDF per object, and `catalog.json`.

The input is the source table `SOURCES` below (numbers copied from
/work/shared/reference/objects_reference.csv, in the reference's units, mm and g), plus the choices this
script makes and documents in each entry's notes: which dimension is pinched (local x), the collision
geometry, the contact parameters derived from softness. Output is byte-for-byte reproducible: every float is
rounded before it is written, and nothing depends on time, randomness or dictionary order.

Run from the repository root::

    python objects_ycb/generate.py            # rewrites objects_ycb/{catalog.json,meshes/,urdf/}
    python objects_ycb/generate.py --out DIR  # writes the same files under DIR instead

Frames: the object frame has its origin at the geometric centre (the centre of the bounding box of the
shape), local x is the pinch axis (thumb and middle finger squeeze along it), local z is up when presented.
The inertial frame sits at the centre of mass, axes parallel to the object frame.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import ycb_shapes  # noqa: E402  (beside this script: the YCB-style surfaces)

# the contact model (README.md, "Softness model") is defined once, in the package, which user mesh objects share
from workbench.objects.mesh import RIGID_STIFFNESS_N_PER_M  # noqa: E402
from workbench.objects.mesh import contact_parameters as _contact_from_stiffness  # noqa: E402
from workbench.objects.sdf import BULLET_MESH_MARGIN_M  # noqa: E402

CATALOG_FORMAT = 1

#: Closed set of shapes and the meaning of `dims_m` for each (all in metres, object frame).
DIMS_MEANING: dict[str, str] = {
    "sphere": "[diameter]",
    "ellipsoid": "[extent_x, extent_y, extent_z] (full axis lengths)",
    "cylinder": "[diameter, height] (axis along z)",
    "box": "[extent_x, extent_y, extent_z]",
    "cup": "[outer_diameter, height, wall_thickness, bottom_thickness] (axis along z, open at +z)",
    "compound": "[extent_x, extent_y, extent_z] (bounding box of the union of its elements)",
    "mesh": "[extent_x, extent_y, extent_z] (bounding box of the YCB-style mesh, objects_ycb/ycb_shapes.py)",
}

#: Grid step of the numerical mass-property quadrature of compound shapes (m).
COMPOUND_GRID_STEP_M = 0.0004
#: Number of thin boxes round the cup's wall (and round its rim bead).
CUP_WALL_SEGMENTS = 24

REFERENCE = "objects_reference.csv"
YCB_FACTS = (
    f"{REFERENCE}: mass from Calli et al. 2015 (tabulated in google-deepmind/dm_robotics ycb_object.py), "
    "size from the YCB table cross-checked with scanned-mesh bounding boxes (ManiSkill2 YCB info, "
    "RobotLocomotion/models)"
)
EXTRA_FACTS = f"{REFERENCE}: an extra (non-YCB) object; its size, mass and stiffness range are proposals"
FRICTION_FACTS = "eleramp/pybullet-object-models where given, else estimated"


@dataclass(frozen=True)
class Material:
    """An object's own contact stiffness, from a measurement of the real object or its material.

    Bullet's object stiffness is per contact, combined in series with the fingertip's. A test that presses the
    object between two flat plates measures two contacts in series, so the per-contact stiffness is twice the
    measured one; a single-probe test (punch, ball probe) of about a fingertip's size (the pad is 13 mm wide)
    is taken as it is. The contact radius of a 7 mm fingertip differs from a plate's or a punch's, which makes
    each figure uncertain by up to a factor of 2; it is a material property, never tuned to a result.

    Attributes:
        stiffness_n_per_m: per-contact stiffness (N/m).
        surface: what the fingertip touches (for the notes).
        source: where the number comes from, and the arithmetic.
    """

    stiffness_n_per_m: float
    surface: str
    source: str


#: Objects whose own material is measured (or is stated to be far stiffer than the fingertip); every other
#: object keeps the reference's softness rule (rigid 2e5 N/m, or the midpoint of its stiffness range).
MATERIALS: dict[str, Material] = {
    "apple": Material(17000.0, "apple skin over firm flesh",
                      "whole-apple compression between plates, hardness 7.8-9.1 N/mm (Chakespari, Rajabipour and "
                      "Mobli 2010, Modern Applied Science 4(7), two cultivars), x 2 per contact: 17 kN/m"),
    "pear": Material(17000.0, "pear skin over firm flesh",
                     "a pome fruit like the apple; no whole-pear figure found, so the apple's 17 kN/m (estimate)"),
    "orange": Material(4700.0, "orange peel (flavedo and albedo) over the segments",
                       "punch test of whole oranges, firmness 1.5-7.9 N/mm over five cultivars and punches of "
                       "4.8-14.3 mm (University of Jiroft, Int. J. Biosystems Engineering, 'Prediction of stiffness "
                       "of different orange cultivars using punch test method'); the range's middle, 4.7 kN/m"),
    "lemon": Material(4700.0, "lemon peel",
                      "citrus peel as the orange's (no lemon punch figure found; estimate): 4.7 kN/m"),
    "peach": Material(3400.0, "peach skin over ripe flesh",
                      "Magness-Taylor 8 mm probe, ready-to-eat firmness below about 27 N over the probe's 7.9 mm "
                      "travel (Crisosto, stone-fruit maturity indices, UC Davis): 27 N / 7.9 mm = 3.4 kN/m"),
    "plum": Material(3400.0, "plum skin over ripe flesh",
                     "a stone fruit like the peach, same Magness-Taylor figure (estimate): 3.4 kN/m"),
    "strawberry": Material(1200.0, "strawberry skin and achenes over soft flesh",
                           "ripe strawberries yield about 3-4 N to a 5 mm probe at 3 mm (texture-analyser firmness; "
                           "estimate from the range such tests report): about 1.2 kN/m"),
    "golf_ball": Material(6.4e5, "Surlyn ionomer cover over a rubber core",
                          "ATTI compression 90: 0.110 in (2.79 mm) between plates under the 200 lbf (890 N) gauge "
                          "load, 319 kN/m, x 2 per contact: 640 kN/m"),
    "baseball": Material(RIGID_STIFFNESS_N_PER_M, "cowhide cover over wound yarn and a cork core",
                         "ASTM F1888 compresses baseballs 0.25 in (6.35 mm) between plates under loads of the "
                         "order of 1 kN, far stiffer (> 1e5 N/m per contact) than the fingertip: the rigid value"),
    "tennis_ball": Material(25000.0, "felt over a pressurised rubber shell",
                            "ITF rule: 0.56-0.74 cm forward deformation between plates at 80 N (11-14 kN/m), "
                            "x 2 per contact: 25 kN/m"),
}


@dataclass(frozen=True)
class Element:
    """One solid of a compound shape, in the object frame.

    Attributes:
        kind: "sphere" or "ellipsoid".
        size_mm: sphere: (diameter,); ellipsoid: (extent_x, extent_y, extent_z).
        centre_mm: (x, y, z) of the element's centre.
        label: short name, used for collision-mesh file names.
    """

    kind: str
    size_mm: tuple[float, ...]
    centre_mm: tuple[float, float, float]
    label: str


@dataclass(frozen=True)
class Source:
    """One row of the generator's input table (reference units: mm, g, N/m).

    Attributes:
        key: catalog key.
        name: display name.
        ycb_id: YCB id, or None for an extra object.
        paper_name: the paper's name for the object, or "".
        shape: one of DIMS_MEANING.
        dims_mm: the shape's dims in the object frame (x = pinch axis), in mm; see DIMS_MEANING.
        mass_g: mass (g).
        softness: "hard", "compliant" or "soft".
        stiffness_range_n_per_m: the reference's stiffness range, or None for "rigid".
        friction: lateral friction coefficient.
        rgba: visual colour.
        pinch_note: which dimension is pinched and why; the frame choice.
        extra_note: anything else (changes from the reference, modelling simplifications).
        elements: the solids of a compound shape.
    """

    key: str
    name: str
    ycb_id: str | None
    paper_name: str
    shape: str
    dims_mm: tuple[float, ...]
    mass_g: float
    softness: str
    stiffness_range_n_per_m: tuple[float, float] | None
    friction: float
    rgba: tuple[float, float, float, float]
    pinch_note: str
    extra_note: str = ""
    elements: tuple[Element, ...] = field(default=())


# Rubber duck, 60 x 80 x 70 mm overall: body ellipsoid 60 x 80 x 45 at the bottom, head sphere 36 mm on top
# toward +y (the front); the union's bounding box is exactly 60 x 80 x 70, centred on the origin.
_DUCK = (
    Element("ellipsoid", (60.0, 80.0, 45.0), (0.0, 0.0, -35.0 + 22.5), "body"),
    Element("sphere", (36.0,), (0.0, 18.0, 35.0 - 18.0), "head"),
)

SOURCES: tuple[Source, ...] = (
    Source("chips_can", "chips can", "001_chips_can", "Pringles can", "mesh", (75.0, 75.0, 242.0), 205, "hard",
           None, 0.5, (0.80, 0.10, 0.10, 1.0),
           "pinched across the 75 mm diameter of the tube; can axis along z, lid up"),
    Source("tomato_soup_can", "tomato soup can", "005_tomato_soup_can", "tomato can", "mesh", (66.0, 66.0, 101.0),
           349, "hard", None, 0.8, (0.75, 0.15, 0.10, 1.0),
           "pinched across the 66 mm diameter of the body; can axis along z"),
    Source("pudding_box", "pudding box", "008_pudding_box", "", "box", (35.0, 110.0, 89.0), 187, "hard", None,
           0.5, (0.45, 0.30, 0.20, 1.0),
           "pinched across the 35 mm thickness (the 110 and 89 mm sides exceed the 80 mm aperture); "
           "x = 35 mm, y = 110 mm, z = 89 mm"),
    Source("gelatin_box", "gelatin box", "009_gelatin_box", "strawberry Jello box", "box", (73.0, 28.0, 85.0), 97,
           "hard", None, 0.3, (0.85, 0.20, 0.30, 1.0),
           "pinched across the 73 mm side, not the 28 mm thickness: the paper confuses it with the yellow cup "
           "(71.5 mm) because the two have a similar distance between the contacts; x = 73 mm, y = 28 mm, "
           "z = 85 mm (standing on its 73 x 28 mm end)"),
    Source("potted_meat_can", "potted meat can", "010_potted_meat_can", "SPAM can", "mesh", (50.0, 97.0, 82.0), 370,
           "hard", None, 0.6, (0.15, 0.25, 0.60, 1.0),
           "pinched across the 50 mm thickness of the body (97 and 82 mm exceed the aperture); x = 50, y = 97, "
           "z = 82 mm, lid up"),
    Source("strawberry", "strawberry", "012_strawberry", "", "mesh", (43.8, 43.8, 55.0), 18, "hard", None,
           0.5, (0.80, 0.10, 0.15, 1.0),
           "pinched across the 43.8 mm width; the 55 mm length along z, tip down"),
    Source("apple", "apple", "013_apple", "apple", "mesh", (75.0,), 68, "hard", None, 0.6,
           (0.70, 0.10, 0.10, 1.0), "pinched across the 75 mm diameter"),
    Source("lemon", "lemon", "014_lemon", "", "mesh", (54.0, 54.0, 68.0), 29, "hard", None, 0.6,
           (0.95, 0.85, 0.20, 1.0), "pinched across the 54 mm width; the 68 mm length along z"),
    Source("peach", "peach", "015_peach", "apricot (closest YCB fruit)", "mesh", (59.0,), 33, "hard", None, 0.6,
           (0.95, 0.60, 0.35, 1.0), "pinched across the 59 mm diameter",
           "stands in for the paper's apricot"),
    Source("pear", "pear", "016_pear", "", "mesh", (66.2, 66.2, 100.0), 49, "hard", None, 0.6,
           (0.75, 0.80, 0.30, 1.0),
           "pinched across the 66.2 mm body; the 100 mm length along z, neck up",
           "the widest section (66.2 mm) is at z = -17 mm"),
    Source("orange", "orange", "017_orange", "orange", "mesh", (73.0,), 47, "hard", None, 0.6,
           (0.95, 0.55, 0.10, 1.0), "pinched across the 73 mm diameter",
           "mass 47 g as the reference gives it (the YCB orange is a light plastic replica)"),
    Source("plum", "plum", "018_plum", "prune", "mesh", (52.0,), 25, "hard", None, 0.6,
           (0.40, 0.10, 0.35, 1.0), "pinched across the 52 mm diameter",
           "stands in for the paper's prune"),
    Source("sponge", "sponge", "026_sponge", "sponge", "box", (72.0, 114.0, 14.0), 6.2, "soft", (200.0, 1000.0),
           0.9, (0.95, 0.85, 0.30, 1.0),
           "pinched across the 72 mm width: the 14 mm thickness is below the 20 mm minimum aperture and 114 mm "
           "exceeds the 80 mm maximum; lies flat, x = 72, y = 114, z = 14 mm"),
    Source("baseball", "baseball", "055_baseball", "", "mesh", (74.0,), 148, "hard", None, 0.7,
           (0.95, 0.95, 0.90, 1.0), "pinched across the 74 mm diameter"),
    Source("tennis_ball", "tennis ball", "056_tennis_ball", "tennis ball", "sphere", (64.7,), 58, "compliant",
           (11000.0, 14000.0), 0.8, (0.80, 0.90, 0.20, 1.0), "pinched across the 64.7 mm diameter",
           "stiffness range from the ITF rule (0.56-0.74 cm deformation at 80 N); inertia as a uniform solid "
           "although the real ball is hollow"),
    Source("racquetball", "racquetball", "057_racquetball", "", "sphere", (55.3,), 41, "compliant",
           (3000.0, 8000.0), 0.8, (0.10, 0.30, 0.80, 1.0), "pinched across the 55.3 mm diameter",
           "inertia as a uniform solid although the real ball is hollow"),
    Source("golf_ball", "golf ball", "058_golf_ball", "", "sphere", (42.7,), 46, "hard", None, 0.5,
           (0.98, 0.98, 0.98, 1.0), "pinched across the 42.7 mm diameter"),
    Source("foam_brick", "foam brick", "061_foam_brick", "", "box", (50.0, 75.0, 50.0), 28, "soft",
           (1000.0, 3000.0), 0.5, (0.70, 0.25, 0.20, 1.0),
           "pinched across a 50 mm side of its square section; x = 50, y = 75, z = 50 mm"),
    Source("yellow_cup", "yellow cup", "065-d_cups", "yellow cup", "mesh", (71.5, 71.5, 71.5), 19, "hard",
           None, 0.5, (0.95, 0.85, 0.10, 1.0),
           "pinched across the 71.5 mm rim diameter (the catalog's width, as before; the tapered wall the "
           "fingertips meet below the rim is narrower); axis along z, opening up",
           "the reference calls it rigid (the thin wall flexes a little)"),
    Source("rubiks_cube", "Rubik's cube", "077_rubiks_cube", "", "box", (57.0, 57.0, 57.0), 94, "hard", None, 0.6,
           (0.20, 0.60, 0.20, 1.0), "pinched across two opposite 57 mm faces"),
    Source("wood_cube", "wood cube", "070-b_colored_wood_blocks", "brown block (closest small YCB block)", "box",
           (26.6, 26.6, 26.6), 10.8, "hard", None, 0.6, (0.55, 0.35, 0.20, 1.0),
           "pinched across two opposite 26.6 mm faces",
           "stands in for the paper's brown block"),
    Source("water_bottle", "water bottle", None, "water bottle", "cylinder", (65.0, 200.0), 120, "compliant",
           (1500.0, 4000.0), 0.5, (0.60, 0.80, 0.95, 0.7),
           "pinched across the 65 mm diameter; bottle axis along z",
           "thin PET wall, partly filled (120 g); inertia as a uniform solid"),
    Source("tea_box", "tea box", None, "tea box", "box", (65.0, 75.0, 130.0), 60, "compliant", (5000.0, 10000.0),
           0.5, (0.30, 0.55, 0.30, 1.0),
           "pinched across the 65 mm side (130 mm exceeds the aperture); standing, x = 65, y = 75, z = 130 mm",
           "card box"),
    Source("soft_soccer_ball", "soft soccer ball", None, "soccer ball", "sphere", (70.0,), 14, "soft",
           (300.0, 800.0), 0.9, (0.90, 0.90, 0.90, 1.0),
           "pinched across the 70 mm diameter",
           "CHANGED from the reference's proposal (90 mm, 30 g): a 90 mm ball is wider than the 80 mm "
           "thumb-middle aperture in every direction, so a small foam toy soccer ball of 70 mm (the common "
           "2.75 inch stress-ball size; close to the sponge's 72 mm, which the paper confuses it with when only "
           "the initial encoders are used) with the reference's density (30 g x (70/90)^3 = 14 g)"),
    Source("stress_ball", "stress ball", None, "", "sphere", (63.0,), 25, "soft", (200.0, 600.0), 0.9,
           (0.90, 0.30, 0.50, 1.0), "pinched across the 63 mm diameter", "foam ball"),
    Source("foam_cylinder", "foam cylinder", None, "", "cylinder", (66.0, 100.0), 15, "soft", (400.0, 1200.0), 0.9,
           (0.30, 0.70, 0.80, 1.0), "pinched across the 66 mm diameter; axis along z",
           "foam; same size as the tomato can but soft"),
    Source("sponge_cube", "sponge cube", None, "", "box", (50.0, 50.0, 50.0), 5, "soft", (150.0, 500.0), 0.9,
           (0.95, 0.75, 0.30, 1.0), "pinched across two opposite 50 mm faces", "foam cube"),
    Source("rubber_duck", "rubber duck", None, "", "compound", (60.0, 80.0, 70.0), 30, "compliant",
           (2000.0, 5000.0), 0.8, (1.00, 0.85, 0.10, 1.0),
           "pinched across the 60 mm width of the body; the 80 mm length along y (head toward +y), "
           "70 mm height along z",
           "body ellipsoid 60 x 80 x 45 mm plus head sphere 36 mm (element sizes are estimates that fill the "
           "reference's 60 x 80 x 70 mm box); the widest section (60 mm) is at z = -12.5 mm, the section "
           "through the origin is 49.9 mm wide; the real toy is hollow",
           _DUCK),
    Source("plush_toy", "plush toy", None, "", "ellipsoid", (60.0, 70.0, 90.0), 40, "soft", (100.0, 400.0), 1.0,
           (0.60, 0.45, 0.30, 1.0),
           "pinched across its 60 mm depth (front to back); 70 mm width along y, 90 mm height along z",
           "stuffed fabric, modelled as an ellipsoid"),
    Source("soft_dice", "soft dice", None, "", "box", (40.0, 40.0, 40.0), 8, "soft", (300.0, 900.0), 0.9,
           (0.95, 0.95, 0.95, 1.0), "pinched across two opposite 40 mm faces", "foam die"),
)


# --- number formatting ----------------------------------------------------------------------------------

def _clean(x: float, digits: int) -> float:
    """Round to `digits` decimals and turn -0.0 into 0.0, so the text never depends on float noise."""
    return float(round(float(x), digits)) + 0.0


def _sig(x: float, digits: int = 6) -> float:
    """Round to `digits` significant digits (inertias, damping)."""
    if x == 0.0:
        return 0.0
    return _clean(x, digits - 1 - int(math.floor(math.log10(abs(x)))))


def _f(x: float) -> str:
    """A float for URDF text: at most 7 significant digits, no exponent noise, no negative zero."""
    x = _sig(x, 7)
    text = f"{x:.7g}"
    return "0" if text in ("0", "-0") else text


# --- geometry ---------------------------------------------------------------------------------------------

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


# --- per-object derived quantities ------------------------------------------------------------------------

def contact_parameters(src: Source) -> dict[str, float]:
    """Contact stiffness, damping, spinning and rolling friction from softness and mass (see README)."""
    m = src.mass_g / 1000.0
    if src.key in MATERIALS:
        k = MATERIALS[src.key].stiffness_n_per_m
    elif src.stiffness_range_n_per_m is None:
        k = RIGID_STIFFNESS_N_PER_M
    else:
        k = 0.5 * (src.stiffness_range_n_per_m[0] + src.stiffness_range_n_per_m[1])
    return _contact_from_stiffness(src.softness, m, k)


def dims_m(src: Source) -> list[float]:
    """The catalog's `dims_m`: the Source's dims, or a mesh's bounding-box extents (m)."""
    if src.shape == "mesh":
        return [_clean(x, 6) for x in ycb_shapes.visual_mesh_m(src.key).extents]
    return [_clean(x / 1000.0, 6) for x in src.dims_mm]


def grasp_width_m(src: Source) -> float:
    """Extent of the shape along local x, the pinch axis (m)."""
    return dims_m(src)[0] if src.shape == "mesh" else _clean(src.dims_mm[0] / 1000.0, 6)


def notes(src: Source, contact: dict[str, float]) -> str:
    facts = YCB_FACTS if src.ycb_id else EXTRA_FACTS
    if src.key in MATERIALS:
        mat = MATERIALS[src.key]
        soft = (f"{src.softness} (the reference's class, a label): own material, {mat.surface}; contact stiffness "
                f"{contact['contact_stiffness_n_per_m']:g} N/m per contact from {mat.source}")
    elif src.stiffness_range_n_per_m is None:
        soft = (f"rigid in the reference: contact stiffness {RIGID_STIFFNESS_N_PER_M:.0f} N/m so that the "
                "fingertip's compliance dominates")
    else:
        lo, hi = src.stiffness_range_n_per_m
        soft = (f"{src.softness}: contact stiffness {contact['contact_stiffness_n_per_m']:g} N/m, the midpoint of "
                f"the reference's {lo:g}-{hi:g} N/m")
    parts = [
        f"{src.ycb_id or 'extra object'}" + (f" (paper: {src.paper_name})" if src.paper_name else ""),
        f"size and mass: {facts}",
        f"friction {src.friction:g}: {REFERENCE} ({FRICTION_FACTS})",
        f"pinch: {src.pinch_note}",
        soft,
        "damping, spinning and rolling friction derived as in README.md",
    ]
    if src.extra_note:
        parts.append(src.extra_note)
    if src.shape == "mesh" and src.key in ycb_shapes.SWEPT:
        shape = ycb_shapes.SWEPT[src.key]
        if shape.cup is not None:
            collision = (f"{CUP_WALL_SEGMENTS} 2 mm boxes tilted to the taper round the wall, {CUP_WALL_SEGMENTS} "
                         "3 mm boxes round the rim bead, a bottom disc")
        else:
            collision = (f"{shape.slabs} convex hulls of z slabs of the same surface (rims and body apart), their "
                         "faces moved in by the 1 mm margin")
        parts.append(f"YCB-style swept mesh (objects_ycb/ycb_shapes.py): {shape.features}; collision: {collision}")
    elif src.shape == "mesh":
        shape = ycb_shapes.SHAPES[src.key]
        parts.append(f"YCB-style mesh (objects_ycb/ycb_shapes.py): {shape.features}; collision: "
                     f"{shape.slabs} convex hull{'s' if shape.slabs > 1 else ''} of the same surface sampled "
                     f"{ycb_shapes.N_AZIMUTH_COLLISION} x {ycb_shapes.N_POLAR_COLLISION}, moved in by the 1 mm margin")
    return "; ".join(parts) + "."


# --- writers ----------------------------------------------------------------------------------------------

def obj_text(mesh: trimesh.Trimesh, header: str) -> str:
    """Wavefront OBJ text: vertices in metres with 1 micrometre resolution, 1-based triangle faces."""
    lines = [f"# {header}", "# generated by objects_ycb/generate.py; units: metres"]
    for v in np.asarray(mesh.vertices, dtype=float):
        lines.append("v {:.6f} {:.6f} {:.6f}".format(*(_clean(c, 6) for c in v)))
    for f in np.asarray(mesh.faces, dtype=int):
        lines.append("f {} {} {}".format(*(int(i) + 1 for i in f)))
    return "\n".join(lines) + "\n"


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


def _origin(xyz: tuple[float, float, float] | np.ndarray, rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{" ".join(_f(v) for v in xyz)}" rpy="{" ".join(_f(v) for v in rpy)}"/>'


def collision_elements(src: Source) -> tuple[list[str], dict[str, trimesh.Trimesh]]:
    """URDF <collision> elements and the collision meshes they reference (file name -> mesh)."""
    d = [x / 1000.0 for x in src.dims_mm]
    zero = (0.0, 0.0, 0.0)
    meshes: dict[str, trimesh.Trimesh] = {}
    out: list[str] = []

    def col(name: str, origin: str, geometry: str) -> None:
        out.append(f'    <collision name="{name}">\n      {origin}\n      <geometry>{geometry}</geometry>\n'
                   f'    </collision>')

    if src.shape == "sphere":
        col("sphere", _origin(zero), f'<sphere radius="{_f(d[0] / 2)}"/>')
    elif src.shape == "cylinder":
        col("cylinder", _origin(zero), f'<cylinder radius="{_f(d[0] / 2)}" length="{_f(d[1])}"/>')
    elif src.shape == "box":
        col("box", _origin(zero), f'<box size="{" ".join(_f(v) for v in d)}"/>')
    elif src.shape == "ellipsoid":
        fname = f"{src.key}_collision.obj"
        meshes[fname] = collision_hull(np.array(d) / 2.0)
        col("hull", _origin(zero), f'<mesh filename="../meshes/{fname}"/>')
    elif src.shape == "mesh" and src.key in ycb_shapes.SWEPT and ycb_shapes.SWEPT[src.key].cup is not None:
        shape = ycb_shapes.SWEPT[src.key]
        for name, xyz, rpy, size in ycb_shapes.cup_collision_boxes(shape, CUP_WALL_SEGMENTS):
            col(name, _origin(xyz, rpy), f'<box size="{" ".join(_f(v) for v in size)}"/>')
        radius, length, zc = ycb_shapes.cup_bottom_disc(shape)
        col("bottom", _origin((0.0, 0.0, zc)), f'<cylinder radius="{_f(radius)}" length="{_f(length)}"/>')
    elif src.shape == "mesh":
        for n, part in enumerate(ycb_shapes.collision_parts_m(src.key, BULLET_MESH_MARGIN_M)):
            fname = f"{src.key}_collision_{n:02d}.obj"
            meshes[fname] = part
            col(f"part_{n:02d}", _origin(zero), f'<mesh filename="../meshes/{fname}"/>')
    elif src.shape == "compound":
        for el in src.elements:
            centre = np.array(el.centre_mm) / 1000.0
            semi = _element_semi_axes_m(el)
            if el.kind == "sphere":
                col(el.label, _origin(centre), f'<sphere radius="{_f(semi[0])}"/>')
            else:
                fname = f"{src.key}_collision_{el.label}.obj"
                hull = collision_hull(semi)
                hull.apply_translation(centre)
                meshes[fname] = hull
                col(el.label, _origin(zero), f'<mesh filename="../meshes/{fname}"/>')
    else:
        raise ValueError(f"unknown shape {src.shape!r}")
    return out, meshes


def urdf_text(src: Source, props: MassProperties, contact: dict[str, float], collisions: list[str]) -> str:
    i = props.inertia_kg_m2
    rgba = " ".join(_f(c) for c in src.rgba)
    inertia = (f'<inertia ixx="{_f(i[0, 0])}" ixy="{_f(i[0, 1])}" ixz="{_f(i[0, 2])}" '
               f'iyy="{_f(i[1, 1])}" iyz="{_f(i[1, 2])}" izz="{_f(i[2, 2])}"/>')
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- {src.name}: generated by objects_ycb/generate.py from catalog values; do not edit by hand.",
        "     Frame: origin at the geometric centre, x = pinch axis, z = up. Load with",
        "     URDF_USE_INERTIA_FROM_FILE | URDF_USE_IMPLICIT_CYLINDER (workbench.objects.load_object does). -->",
        f'<robot name="{src.key}">',
        '  <link name="base">',
        "    <contact>",
        f'      <lateral_friction value="{_f(src.friction)}"/>',
        f'      <spinning_friction value="{_f(contact["spinning_friction"])}"/>',
        f'      <rolling_friction value="{_f(contact["rolling_friction"])}"/>',
        f'      <stiffness value="{_f(contact["contact_stiffness_n_per_m"])}"/>',
        f'      <damping value="{_f(contact["contact_damping_n_s_per_m"])}"/>',
        "    </contact>",
        "    <inertial>",
        f"      {_origin(props.com_m)}",
        f'      <mass value="{_f(src.mass_g / 1000.0)}"/>',
        f"      {inertia}",
        "    </inertial>",
        '    <visual name="visual">',
        f"      {_origin((0.0, 0.0, 0.0))}",
        f'      <geometry><mesh filename="../meshes/{src.key}.obj"/></geometry>',
        f'      <material name="{src.key}"><color rgba="{rgba}"/></material>',
        "    </visual>",
        *collisions,
        "  </link>",
        "</robot>",
    ]
    return "\n".join(lines) + "\n"


def catalog_entry(src: Source, contact: dict[str, float]) -> dict[str, object]:
    return {
        "key": src.key,
        "name": src.name,
        "source": "ycb" if src.ycb_id else "extra",
        "ycb_id": src.ycb_id,
        "paper_name": src.paper_name,
        "shape": src.shape,
        "dims_m": dims_m(src),
        "grasp_width_m": grasp_width_m(src),
        "mass_kg": _clean(src.mass_g / 1000.0, 6),
        "friction": _clean(src.friction, 6),
        "spinning_friction": contact["spinning_friction"],
        "rolling_friction": contact["rolling_friction"],
        "softness": src.softness,
        "contact_stiffness_n_per_m": contact["contact_stiffness_n_per_m"],
        "contact_damping_n_s_per_m": contact["contact_damping_n_s_per_m"],
        "mesh": f"meshes/{src.key}.obj",
        "urdf": f"urdf/{src.key}.urdf",
        "notes": notes(src, contact),
    }


def _check_source(src: Source) -> None:
    if src.shape not in DIMS_MEANING:
        raise ValueError(f"{src.key}: unknown shape {src.shape!r}")
    if not 20.0 <= src.dims_mm[0] <= 80.0:
        raise ValueError(f"{src.key}: pinch width {src.dims_mm[0]} mm outside the 20-80 mm aperture")
    if src.shape == "compound":
        centres = np.array([el.centre_mm for el in src.elements])
        semis = np.array([_element_semi_axes_m(el) * 1000.0 for el in src.elements])
        lo, hi = (centres - semis).min(axis=0), (centres + semis).max(axis=0)
        if not (np.allclose(hi - lo, src.dims_mm) and np.allclose(hi + lo, 0.0)):
            raise ValueError(f"{src.key}: elements span {hi - lo} mm centred at {(hi + lo) / 2}, "
                             f"expected {src.dims_mm} centred at the origin")


def generate(out_dir: Path) -> list[Path]:
    """Write catalog.json, meshes/ and urdf/ under `out_dir`; return the files written."""
    (out_dir / "meshes").mkdir(parents=True, exist_ok=True)
    (out_dir / "urdf").mkdir(parents=True, exist_ok=True)
    keys = [s.key for s in SOURCES]
    if len(set(keys)) != len(keys):
        raise ValueError("duplicate keys in SOURCES")
    written: list[Path] = []
    # Files of objects no longer in SOURCES would linger and mislead: remove generated files not rewritten.
    stale = {p for sub, ext in (("meshes", "*.obj"), ("urdf", "*.urdf")) for p in (out_dir / sub).glob(ext)}

    def write(rel: str, text: str) -> None:
        path = out_dir / rel
        path.write_text(text, encoding="utf-8", newline="\n")
        written.append(path)

    entries = []
    for src in SOURCES:
        _check_source(src)
        contact = contact_parameters(src)
        props = mass_properties(src)
        collisions, col_meshes = collision_elements(src)
        write(f"meshes/{src.key}.obj", obj_text(visual_mesh(src), f"{src.name}: visual mesh"))
        for fname, mesh in col_meshes.items():
            write(f"meshes/{fname}", obj_text(mesh, f"{src.name}: convex collision hull"))
        if src.shape == "mesh" and not visual_mesh(src).is_watertight:
            raise ValueError(f"{src.key}: the generated mesh is not watertight")
        write(f"urdf/{src.key}.urdf", urdf_text(src, props, contact, collisions))
        entries.append(catalog_entry(src, contact))
    catalog = {"format": CATALOG_FORMAT, "objects": entries}
    write("catalog.json", json.dumps(catalog, indent=2, ensure_ascii=False) + "\n")
    for path in sorted(stale - set(written)):
        path.unlink()
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE, help="output directory (default: objects_ycb/)")
    args = parser.parse_args(argv)
    written = generate(args.out)
    print(f"wrote {len(written)} files under {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
