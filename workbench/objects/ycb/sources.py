"""The built-in object set's source table: what is known about each of the 30 objects, in the reference's units.

`SOURCES` holds one `Source` row per object (numbers copied from /work/shared/reference/objects_reference.csv,
in mm and g), with the choices the generator makes and documents in each entry's notes: which dimension is
pinched (local x), the collision geometry, the contact parameters derived from softness. `MATERIALS` holds the
objects whose own material stiffness is measured. `workbench.objects.ycb.generate` turns the table into
objects_ycb/.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from workbench.objects.contact import RIGID_STIFFNESS_N_PER_M

#: Closed set of shapes and the meaning of `dims_m` for each (all in metres, object frame).
DIMS_MEANING: dict[str, str] = {
    "sphere": "[diameter]",
    "ellipsoid": "[extent_x, extent_y, extent_z] (full axis lengths)",
    "cylinder": "[diameter, height] (axis along z)",
    "box": "[extent_x, extent_y, extent_z]",
    "cup": "[outer_diameter, height, wall_thickness, bottom_thickness] (axis along z, open at +z)",
    "compound": "[extent_x, extent_y, extent_z] (bounding box of the union of its elements)",
    "mesh": "[extent_x, extent_y, extent_z] (bounding box of the YCB-style mesh, `workbench.objects.ycb.shapes`)",
}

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
