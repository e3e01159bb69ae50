"""The YCB-style meshes (`workbench.objects.ycb.shapes`): closed, the catalog's size, their features where stated,
and each object survives a pinch. (That the committed files equal the generator's output is
tests/test_objects.py::test_regenerating_reproduces_the_committed_files, which covers every file.)"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from workbench.core import paths
from workbench.objects.catalog import load_catalog
from workbench.objects.ycb import shapes as ycb_shapes
from workbench.objects.ycb.geometry import CUP_WALL_SEGMENTS
from workbench.objects.ycb.shapes import SWEPT
from workbench.objects.ycb.sources import SOURCES
from workbench.protocol.trial import run_trial

CATALOG = load_catalog()
MESHED = [s for s in CATALOG if s.shape == "mesh"]
SOURCE = {s.key: s for s in SOURCES}
STAR = [s for s in MESHED if s.key not in SWEPT]


def _mesh(spec) -> trimesh.Trimesh:
    return trimesh.load(str(spec.mesh_path), force="mesh", process=False)


def test_the_non_primitive_objects_are_meshes():
    assert {s.key for s in MESHED} == set(ycb_shapes.SHAPES) | set(SWEPT)
    assert {"apple", "orange", "baseball", "lemon", "strawberry", "pear", "peach", "plum", "yellow_cup", "chips_can",
            "tomato_soup_can", "potted_meat_can"} <= {s.key for s in MESHED}


@pytest.mark.parametrize("spec", STAR, ids=lambda s: s.key)
def test_mesh_is_closed_and_the_reference_size(spec):
    mesh = _mesh(spec)
    assert mesh.is_watertight and mesh.is_volume, spec.key
    assert len(mesh.faces) <= 20_000  # modest: the GridSDF build and the web scene stay cheap
    ext = mesh.extents
    np.testing.assert_allclose(ext, spec.dims_m, atol=1e-6)  # the catalog lists the mesh's own extents
    assert spec.grasp_width_m == pytest.approx(ext[0], abs=1e-6)
    ref = np.array(SOURCE[spec.key].dims_mm) / 1000.0  # objects_reference.csv
    if len(ref) == 1:  # a diameter: the pinch width and the other horizontal extent
        np.testing.assert_allclose(ext[:2], [ref[0], ref[0]], atol=0.001)
    else:
        np.testing.assert_allclose(ext, ref, atol=0.001)
    np.testing.assert_allclose((mesh.bounds[0] + mesh.bounds[1]) / 2, 0.0, atol=1e-6)  # origin: the box centre


def _radius_along(mesh: trimesh.Trimesh, direction) -> float:
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    hits, _, _ = mesh.ray.intersects_location([np.zeros(3)], [d])
    return float(np.max(hits @ d))


def test_the_stated_features_are_in_the_geometry():
    apple = _mesh(CATALOG["apple"])
    # stem cavity 8 mm deep (below the spheroid) at the top: on the axis the surface lies 4-8 mm below the
    # cavity's rim (the spheroid itself falls about 2.4 mm from the pole to the rim)
    assert 0.004 < apple.bounds[1][2] - _radius_along(apple, [0, 0, 1]) < 0.008
    ball = _mesh(CATALOG["baseball"])
    r = np.linalg.norm(ball.vertices, axis=1)
    assert r.max() - r.min() == pytest.approx(0.0008, abs=1e-4)  # the 0.8 mm raised seam
    peach = _mesh(CATALOG["peach"])
    # the suture crease, 2 mm deep, where the pinch meets it (+x) and not at +y
    assert _radius_along(peach, [0, 1, 0]) - _radius_along(peach, [1, 0, 0]) == pytest.approx(0.002, abs=4e-4)
    lemon = _mesh(CATALOG["lemon"])
    # pointed ends: the tip is sharper than the ellipsoid through the same extents (more length near the axis)
    tip = lemon.vertices[np.argmax(lemon.vertices[:, 2])][2]
    ring = lemon.vertices[np.abs(np.hypot(lemon.vertices[:, 0], lemon.vertices[:, 1]) - 0.009) < 0.0008]
    ellipsoid_z = 0.034 * np.sqrt(1 - (0.009 / 0.027) ** 2)
    assert tip == pytest.approx(0.034, abs=1e-4) and ring[:, 2].max() < ellipsoid_z - 0.001
    pear = _mesh(CATALOG["pear"])
    z = pear.vertices[:, 2]
    rho = np.hypot(pear.vertices[:, 0], pear.vertices[:, 1])
    assert rho[np.abs(z - 0.025) < 0.002].max() < 0.023  # the neck: at most 46 mm across where it narrows
    strawberry = _mesh(CATALOG["strawberry"])
    z, rho = strawberry.vertices[:, 2], np.hypot(strawberry.vertices[:, 0], strawberry.vertices[:, 1])
    # a cone: toward the tip far narrower than the ellipsoid of the same extents (the model it replaces)
    half_w, half_l = rho.max(), np.ptp(z) / 2
    assert rho[z < -0.015].max() < 0.75 * half_w * np.sqrt(1 - (0.015 / half_l) ** 2)


def _width_at(mesh: trimesh.Trimesh, z: float, direction, offset=(0.0, 0.0, 0.0)) -> float:
    """The mesh's width along a horizontal direction through (offset) at height z: outermost hits both ways."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    o = np.asarray(offset, float) + [0.0, 0.0, z]
    out = []
    for sign in (1.0, -1.0):
        hits, _, _ = mesh.ray.intersects_location([o], [sign * d])
        out.append(float(np.max((hits - o) @ (sign * d))))
    return sum(out)


@pytest.mark.parametrize("spec", [s for s in MESHED if s.key in SWEPT], ids=lambda s: s.key)
def test_swept_mesh_is_closed_and_its_body_the_reference_size(spec):
    mesh = _mesh(spec)
    assert mesh.is_watertight and mesh.is_volume, spec.key
    assert len(mesh.faces) <= 20_000
    np.testing.assert_allclose(mesh.extents, spec.dims_m, atol=1e-6)  # the catalog lists the mesh's own extents
    assert spec.grasp_width_m == pytest.approx(mesh.extents[0], abs=1e-6)
    np.testing.assert_allclose((mesh.bounds[0] + mesh.bounds[1]) / 2, 0.0, atol=1e-6)
    ref = np.array(SOURCE[spec.key].dims_mm) / 1000.0  # objects_reference.csv: the body, without its rims
    assert ref.tolist() == pytest.approx(np.array(SWEPT[spec.key].body_mm) / 1000.0)
    z_body = -0.02 if spec.key == "yellow_cup" else 0.0  # the can's middle; the cup's wall, below the rim
    body = [_width_at(mesh, z_body, [1, 0, 0]), _width_at(mesh, z_body, [0, 1, 0])]
    if spec.key == "yellow_cup":  # the rim carries the reference's diameter; the body tapers below it
        rim = [_width_at(mesh, ref[2] / 2 - 0.0015, [1, 0, 0]), _width_at(mesh, ref[2] / 2 - 0.0015, [0, 1, 0])]
        np.testing.assert_allclose(rim, ref[:2], atol=0.001)
        assert max(body) < ref[0] - 0.003
    else:
        np.testing.assert_allclose(body, ref[:2], atol=0.001)
    assert mesh.extents[2] == pytest.approx(ref[2], abs=0.001)


def test_the_swept_features_are_in_the_geometry():
    soup = _mesh(CATALOG["tomato_soup_can"])
    # the double seams, 68.3 mm across (can size 211), 1.1 mm proud of the 66 mm body, at both ends
    for z in (-0.049, 0.049):
        assert _width_at(soup, z, [1, 0, 0]) == pytest.approx(0.06826, abs=2e-4)
    # the end panels are recessed 3 mm: along the axis the can is 6 mm shorter than over its seams
    hits, _, _ = soup.ray.intersects_location([[0, 0, 0]] * 2, [[0, 0, 1], [0, 0, -1]])
    assert np.ptp(hits[:, 2]) == pytest.approx(0.101 - 0.006, abs=2e-4)
    chips = _mesh(CATALOG["chips_can"])
    assert _width_at(chips, 0.115, [1, 0, 0]) == pytest.approx(0.078, abs=2e-4)  # the lid, 1.5 mm proud
    assert _width_at(chips, -0.1195, [1, 0, 0]) == pytest.approx(0.077, abs=2e-4)  # the bottom seam, 1 mm
    meat = _mesh(CATALOG["potted_meat_can"])
    # 18 mm vertical-edge radius: 2 mm from the 97 mm end the section is 2 (7 + sqrt(18^2 - 16^2)) mm wide
    expected = 2 * (0.007 + np.sqrt(0.018**2 - 0.016**2))
    assert _width_at(meat, 0.0, [1, 0, 0], (0.0, 0.0465, 0.0)) == pytest.approx(expected, abs=3e-4)
    assert _width_at(meat, 0.039, [1, 0, 0]) == pytest.approx(0.0552, abs=2e-4)  # the lid's flange, 2.6 mm proud
    cup = _mesh(CATALOG["yellow_cup"])
    # taper: the outer wall narrows from the rim toward the 60 mm base (draft about 3.9 deg)
    w_low, w_high = _width_at(cup, -0.030, [1, 0, 0]), _width_at(cup, 0.025, [1, 0, 0])
    assert 0.060 < w_low < w_high < 0.0715 - 0.0015
    assert np.degrees(np.arctan((w_high - w_low) / 2 / 0.055)) == pytest.approx(3.9, abs=0.3)
    # the rolled rim: 1 mm proud of the wall just below it
    assert _width_at(cup, 0.0343, [1, 0, 0]) - _width_at(cup, 0.031, [1, 0, 0]) > 0.0015


def test_the_cup_collision_boxes_touch_the_outer_wall():
    from scipy.spatial.transform import Rotation

    cup = _mesh(CATALOG["yellow_cup"])
    boxes = ycb_shapes.cup_collision_boxes(SWEPT["yellow_cup"], CUP_WALL_SEGMENTS)
    walls = [b for b in boxes if b[0].startswith("wall")]
    assert len(walls) == CUP_WALL_SEGMENTS
    for name, xyz, rpy, size in walls:
        rot = Rotation.from_euler("xyz", rpy).as_matrix()  # URDF rpy: fixed-axis x, y, z
        # the outer face's centre line (local +x face, along local z): on the outer wall of the mesh
        along = np.outer(np.linspace(-0.45, 0.45, 7) * size[2], rot[:, 2])
        line = np.array(xyz) + rot @ np.array([size[0] / 2, 0.0, 0.0]) + along
        np.testing.assert_allclose(cup.nearest.signed_distance(line), 0.0, atol=1.5e-4)


@pytest.mark.slow
@pytest.mark.parametrize("spec", [s for s in MESHED if not (s.key in SWEPT and SWEPT[s.key].cup)], ids=lambda s: s.key)
def test_collision_parts_are_convex_and_inside_the_surface(spec):
    parts = [trimesh.load(str(paths.OBJECTS_DIR / "meshes" / f"{spec.key}_collision_{n:02d}.obj"), process=False)
             for n in range({**ycb_shapes.SHAPES, **SWEPT}[spec.key].slabs)]
    mesh = _mesh(spec)
    for part in parts:
        assert len(part.vertices) <= (500 if spec.key in SWEPT else 300) and part.is_watertight
        # convex: its own hull (to the OBJ files' 1 um rounding)
        assert part.volume == pytest.approx(part.convex_hull.volume, rel=1e-4)
        # moved 1 mm in (PyBullet adds it back as its margin): every hull vertex lies inside the true surface
        assert np.all(mesh.nearest.signed_distance(part.vertices) > 0.0003)


@pytest.mark.slow
@pytest.mark.parametrize("spec", MESHED, ids=lambda s: s.key)
def test_a_pinch_trial_ends_ok(spec):
    result = run_trial(spec.key, "stabilized", 3)
    assert result.status == "ok", (spec.key, result.status, result.message)
