"""Mesh objects (`workbench objects add`): built from meshes the tests make with trimesh, they load with the
right size, mass and inertia, run a full trial, take the documented fallback when not closed, are rebuilt when
the mesh changes, and every bad input is refused with a clear message."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import trimesh

from conftest import collision_extent
from workbench.commands.cli import main
from workbench.core.errors import CatalogError
from workbench.objects.mesh import GENERATED_DIR, contact_parameters
from workbench.objects.catalog import add_mesh_object, load_catalog, load_object, open_catalog
from workbench.protocol.trial import TrialConfig, run_trial
from workbench.objects.sdf import object_mesh


def box_mm(path: Path, extents_mm=(40.0, 60.0, 90.0)) -> Path:
    trimesh.creation.box(extents=extents_mm).export(path)
    return path


def open_box(path: Path, extents_m=(0.04, 0.06, 0.09)) -> Path:
    """A box with two of its triangles (one face) removed: a small hole, which trimesh fills."""
    mesh = trimesh.creation.box(extents=extents_m)
    mesh.update_faces(np.arange(2, len(mesh.faces)))
    assert not mesh.is_watertight
    mesh.export(path)
    return path


def open_tube(path: Path, radius_m=0.025, height_m=0.08, sections=32) -> Path:
    """A cylinder without its caps: a surface whose two 32-sided holes stay open, so it has no inside."""
    mesh = trimesh.creation.cylinder(radius=radius_m, height=height_m, sections=sections)
    side = np.abs(mesh.face_normals[:, 2]) < 0.5
    mesh.update_faces(np.flatnonzero(side))
    mesh.remove_unreferenced_vertices()
    assert not mesh.is_watertight
    mesh.export(path)
    return path


def l_prism(path: Path) -> Path:
    """A closed, concave L-shaped prism, 60 x 60 mm, 40 mm thick (volume 80 cm^3)."""
    poly = np.array([(0, 0), (0.06, 0), (0.06, 0.02), (0.02, 0.02), (0.02, 0.06), (0, 0.06)])
    n = len(poly)
    vertices = np.vstack([np.c_[poly, np.zeros(n)], np.c_[poly, np.full(n, 0.04)]])
    faces = [f for a, b, c in ((0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 5)) for f in ((a, c, b), (a + n, b + n, c + n))]
    faces += [f for i in range(n) for f in ((i, (i + 1) % n, (i + 1) % n + n), (i, (i + 1) % n + n, i + n))]
    mesh = trimesh.Trimesh(vertices, faces)
    mesh.fix_normals()
    assert mesh.is_volume
    mesh.export(path)
    return path


@pytest.mark.slow
def test_a_mesh_object_has_its_size_mass_and_inertia_and_runs_a_full_trial(tmp_path):
    spec, geometry, path = add_mesh_object(tmp_path / "cat", key="my_box", mesh=box_mm(tmp_path / "box.stl"),
                                           mass_kg=0.1, softness="hard", scale=0.001)
    assert path == (tmp_path / "cat" / "catalog.json").resolve()
    entry = json.loads(path.read_text())["objects"][0]
    assert entry == {"key": "my_box", "name": "my box", "shape": "mesh", "mesh": str((tmp_path / "box.stl")),
                     "scale": 0.001, "mass_kg": 0.1, "softness": "hard"}
    assert spec.shape == "mesh" and spec.grasp_width_m == pytest.approx(0.040)  # the smallest pinchable extent
    assert spec.dims_m == pytest.approx((0.040, 0.060, 0.090))  # z = the longest: up
    assert geometry.inertia_from == "mesh" and geometry.volume_m3 == pytest.approx(0.04 * 0.06 * 0.09)
    inertia = np.asarray(geometry.inertia_per_kg_m2) * spec.mass_kg
    expected = spec.mass_kg / 12 * np.array([0.06**2 + 0.09**2, 0.04**2 + 0.09**2, 0.04**2 + 0.06**2])
    np.testing.assert_allclose(np.diag(inertia), expected, rtol=1e-6)
    hard = [s for s in load_catalog() if s.softness == "hard"]
    assert spec.contact_stiffness_n_per_m == 2.0e5 and spec.friction == pytest.approx(np.median([s.friction for s in hard]))
    surface = object_mesh(spec)  # the one function the geometric taxel model reads
    np.testing.assert_allclose(surface.bounds, [[-0.02, -0.03, -0.045], [0.02, 0.03, 0.045]], atol=1e-9)

    cid = p.connect(p.DIRECT)
    try:
        body = load_object(cid, spec)
        assert p.getDynamicsInfo(body, -1, physicsClientId=cid)[0] == pytest.approx(0.1)
        for axis, size in enumerate(spec.dims_m):  # the collision parts are shrunk by Bullet's margin
            lo, hi = collision_extent(cid, body, axis)
            assert hi - lo == pytest.approx(size, abs=0.001)
    finally:
        p.disconnect(cid)

    result = run_trial("my_box", "benchmark", 0, config=TrialConfig(catalog=str(tmp_path / "cat")))
    assert result.status == "ok", result.message
    assert len(result.features) == 45


@pytest.mark.slow
def test_a_surface_with_open_holes_takes_the_convex_hull_fallback(tmp_path):
    spec, geometry, _ = add_mesh_object(tmp_path / "cat", key="tube", mesh=open_tube(tmp_path / "tube.ply"),
                                        mass_kg=0.05, softness="soft")
    assert geometry.inertia_from == "convex hull" and geometry.n_parts == 1
    assert "inertia from the convex hull (the mesh is not a closed surface)" in spec.notes
    area = 32 / 2 * 0.025**2 * np.sin(2 * np.pi / 32)  # the hull: the closed 32-sided prism
    assert geometry.volume_m3 == pytest.approx(area * 0.08, rel=1e-6)
    assert spec.dims_m[2] == pytest.approx(0.08) and 0.049 < spec.grasp_width_m <= 0.050
    soft = sorted(s.contact_stiffness_n_per_m for s in load_catalog() if s.softness == "soft")
    assert spec.contact_stiffness_n_per_m == pytest.approx(float(np.median(soft)))
    result = run_trial("tube", "benchmark", 0, config=TrialConfig(catalog=str(tmp_path / "cat")))
    assert result.status in ("ok", "dropped", "unstable")  # it runs; whether a soft tube holds is a rate


def test_a_small_hole_is_filled_and_the_mesh_itself_is_used(tmp_path):
    spec, geometry, _ = add_mesh_object(tmp_path / "cat", key="open_box", mesh=open_box(tmp_path / "open.ply"),
                                        mass_kg=0.05, softness="hard")
    assert geometry.inertia_from == "mesh" and geometry.volume_m3 == pytest.approx(0.04 * 0.06 * 0.09)
    inertia = np.diag(np.asarray(geometry.inertia_per_kg_m2))
    np.testing.assert_allclose(inertia, np.array([0.06**2 + 0.09**2, 0.04**2 + 0.09**2, 0.04**2 + 0.06**2]) / 12,
                               rtol=1e-6)


def test_a_concave_mesh_is_decomposed_into_convex_parts(tmp_path):
    spec, geometry, _ = add_mesh_object(tmp_path / "cat", key="ell", mesh=l_prism(tmp_path / "l.obj"),
                                        mass_kg=0.05, softness="hard")
    assert geometry.inertia_from == "mesh" and geometry.volume_m3 == pytest.approx(8e-5)
    assert geometry.n_parts >= 2
    parts = sorted(spec.urdf_path.parent.glob("collision_*.obj"))
    assert len(parts) == geometry.n_parts
    volume = sum(trimesh.load(str(f), force="mesh").convex_hull.volume for f in parts)
    hull = 0.06 * 0.06 * 0.04 - 0.5 * 0.04 * 0.04 * 0.04
    assert volume < 0.9 * hull  # the concave corner is not filled (a single hull would be 112 cm^3)


def test_the_cache_is_reused_and_rebuilt_when_the_mesh_changes(tmp_path):
    mesh = box_mm(tmp_path / "box.stl")
    spec, _, path = add_mesh_object(tmp_path / "cat", key="b", mesh=mesh, mass_kg=0.1, softness="hard", scale=0.001)
    folder = spec.urdf_path.parent
    stamp = (folder / "geometry.json").stat().st_mtime_ns
    again = open_catalog(path)["b"]
    assert again == spec and (folder / "geometry.json").stat().st_mtime_ns == stamp
    box_mm(mesh, (50.0, 60.0, 90.0))  # the user edits the mesh
    changed = open_catalog(path)["b"]
    assert changed.grasp_width_m == pytest.approx(0.050) and changed.urdf_path.parent != folder
    assert not folder.exists()  # the stale generated files are removed
    assert [d.name for d in (tmp_path / "cat" / GENERATED_DIR).iterdir()] == [changed.urdf_path.parent.name]


def test_a_given_pinch_axis(tmp_path):
    spec, geometry, _ = add_mesh_object(tmp_path / "cat", key="b", mesh=box_mm(tmp_path / "box.stl"), mass_kg=0.1,
                                        softness="compliant", scale=0.001, pinch_axis=[0, 1, 0], friction=0.7)
    assert geometry.axes_from == "given pinch axis" and spec.grasp_width_m == pytest.approx(0.060)
    assert spec.dims_m[2] == pytest.approx(0.090) and spec.friction == 0.7


def test_contact_parameters_follow_the_built_in_formulas():
    for s in load_catalog():
        derived = contact_parameters(s.softness, s.mass_kg, s.contact_stiffness_n_per_m)
        assert derived == {"contact_stiffness_n_per_m": s.contact_stiffness_n_per_m,
                           "contact_damping_n_s_per_m": s.contact_damping_n_s_per_m,
                           "spinning_friction": s.spinning_friction, "rolling_friction": s.rolling_friction}, s.key


def junk(folder: Path) -> Path:
    (folder / "junk.stl").write_text("not a mesh")
    return folder / "junk.stl"


def flat(folder: Path) -> Path:
    trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05, 0.05, 0]], [[0, 1, 2], [1, 3, 2]],
                    process=False).export(folder / "flat.obj")
    return folder / "flat.obj"


@pytest.mark.parametrize(
    "make, args, message",
    [
        (junk, [], "field 'mesh': cannot read mesh"),
        (lambda d: d / "missing.obj", [], "field 'mesh': mesh file not found"),
        (flat, [], "the mesh encloses zero volume"),
        (lambda d: box_mm(d / "box.stl"), [],  # millimetres read as metres
         "too large for the hand: its extents along its principal axes are 40000.0, 60000.0, 90000.0 mm"),
        (lambda d: box_mm(d / "box.stl"), ["--scale", "0.001", "--pinch-axis", "0,0,1"],
         "too large for the hand: 90.0 mm along the given pinch axis"),
        (lambda d: box_mm(d / "box.stl", (10.0, 12.0, 15.0)), ["--scale", "0.001"],
         "no principal axis the hand can pinch: extents 10.0, 12.0, 15.0 mm"),
        (lambda d: box_mm(d / "box.stl"), ["--scale", "0.001", "--key", "plum"],
         "object 'plum', field 'key': clashes with the built-in object 'plum'"),
        (lambda d: box_mm(d / "box.stl"), ["--scale", "0.001", "--key", "Bad-Key"],
         "field 'key': expected lower-case letters"),
        (lambda d: box_mm(d / "box.stl"), ["--scale", "-1"], "field 'scale': expected a positive number"),
        (lambda d: box_mm(d / "box.stl"), ["--scale", "0.001", "--friction", "7"], "field 'friction'"),
    ],
)
def test_bad_objects_are_refused_and_nothing_is_written(tmp_path, capsys, make, args, message):
    mesh = make(tmp_path)
    key = args[args.index("--key") + 1] if "--key" in args else "thing"
    rest = [a for i, a in enumerate(args) if a != "--key" and (i == 0 or args[i - 1] != "--key")]
    catalog = tmp_path / "cat"
    assert main(["objects", "add", key, "--mesh", str(mesh), "--mass-kg", "0.1", "--softness", "hard",
                 "--catalog", str(catalog), *rest]) == 2
    err = capsys.readouterr().err
    assert err.startswith("workbench objects: error: ") and message in err, err
    assert not catalog.exists()  # nothing half-written


def test_a_key_clash_within_the_user_catalog(tmp_path, capsys):
    mesh = box_mm(tmp_path / "box.stl")
    argv = ["objects", "add", "b", "--mesh", str(mesh), "--mass-kg", "0.1", "--softness", "hard", "--scale", "0.001",
            "--catalog", str(tmp_path / "cat")]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "40.0 x 60.0 x 90.0 mm" in out and "grasp width 40.0 mm: fits the hand's 20..80 mm" in out
    assert "convex part(s) by CoACD in" in out
    before = (tmp_path / "cat" / "catalog.json").read_text()
    assert main(argv) == 2
    assert "field 'key': clashes with an object of" in capsys.readouterr().err
    assert (tmp_path / "cat" / "catalog.json").read_text() == before
    with pytest.raises(CatalogError, match="the built-in catalog is read-only"):
        add_mesh_object(load_catalog().path.parent, key="x", mesh=mesh, mass_kg=0.1, softness="hard", scale=0.001)


@pytest.mark.slow
def test_the_fingertips_feel_a_mesh_object_through_its_grid_sdf(tmp_path):
    """A mesh object's signed distance (the taxel model's geometry) is its mesh's: a sphere mesh reads as a sphere."""
    import trimesh

    from workbench.objects.catalog import add_mesh_object
    from workbench.objects.catalog import open_catalog
    from workbench.objects.sdf import GridSDF, sdf_for

    mesh_file = tmp_path / "ball.stl"
    trimesh.creation.icosphere(subdivisions=4, radius=0.02).export(mesh_file)
    add_mesh_object(tmp_path / "cat", key="mesh_ball", mesh=mesh_file, mass_kg=0.05, softness="hard")
    spec = open_catalog(tmp_path / "cat")["mesh_ball"]
    sdf = sdf_for(spec)
    assert isinstance(sdf, GridSDF)
    # near the surface, where the fingertips' cover samples it (the grid is exact there to its faceting)
    pts = np.array([[0.018, 0.0, 0.0], [0.025, 0.0, 0.0], [0.0, 0.0, 0.015], [0.0, -0.021, 0.0]])
    np.testing.assert_allclose(sdf.distance(pts), [-0.002, 0.005, -0.005, 0.001], atol=4e-4)
