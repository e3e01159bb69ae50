"""The signed distances of the catalog's shapes against trimesh on the generated meshes (objects_ycb/)."""

import numpy as np
import pytest
import trimesh

from workbench.core.errors import ConfigError
from workbench.objects.catalog import load_catalog
from workbench.objects.sdf import BoxSDF, CylinderSDF, EllipsoidSDF, GridSDF, SphereSDF, sdf_for

CATALOG = load_catalog()
#: The swept YCB-style shapes (cans, the cup, the potted meat can; `workbench.objects.ycb.swept.SWEPT`).
SWEPT = ("yellow_cup", "chips_can", "tomato_soup_can", "potted_meat_can")
#: The visual meshes are faceted (642-vertex icospheres, 64-sided cylinders, 48 x 24 ellipsoids): their faces lie
#: up to 0.17 mm inside the true surface, which bounds the agreement (measured: boxes 0.005 mm, cylinders and the
#: cup 0.05 mm, ellipsoids 0.15 mm, spheres 0.17 mm).
MESH_TOLERANCE_M = 2.0e-4


def _near_surface(mesh: trimesh.Trimesh, n: int = 800, seed: int = 1) -> np.ndarray:
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    offset = np.random.default_rng(seed).uniform(-0.003, 0.005, n)
    return pts + offset[:, None] * mesh.face_normals[face]


@pytest.mark.slow
@pytest.mark.parametrize("spec", [s for s in CATALOG if s.shape != "compound"], ids=lambda s: s.key)
def test_analytic_sdf_matches_trimesh_on_the_generated_mesh(spec):
    mesh = trimesh.load(str(spec.mesh_path), process=False)
    q = _near_surface(mesh)
    expected = -trimesh.proximity.signed_distance(mesh, q)  # trimesh: positive inside
    d = sdf_for(spec).distance(q)
    if spec.shape == "cup":
        # a union of the wall ring and the bottom disc: exact outside; inside the material, where the wall meets
        # the bottom, the union's depth is a lower bound (at most half the 2 mm wall)
        out = expected > 0
        np.testing.assert_allclose(d[out], expected[out], atol=MESH_TOLERANCE_M)
        assert np.all(d[~out] < MESH_TOLERANCE_M)
        assert np.all(d[~out] >= expected[~out] - MESH_TOLERANCE_M)
        assert np.all(d[~out] <= expected[~out] + spec.dims_m[2] / 2 + MESH_TOLERANCE_M)
    elif spec.shape == "mesh":
        # GridSDF: trilinear on a MESH_GRID_SPACING_M grid. Smooth surface: h^2 kappa / 8 (micrometres); where the
        # distance field kinks (inside a lemon's pointed end, over a crease's ridge) the interpolation of a
        # 1-Lipschitz field can err by up to h / 2. Both bounds are checked.
        from workbench.objects.sdf import MESH_GRID_SPACING_M

        err = np.abs(d - expected)
        assert err.max() < MESH_GRID_SPACING_M / 2, err.max()
        if spec.key in SWEPT:
            # The swept shapes carry features below the grid step: the cans' 0.6 mm seam steps and recessed
            # panels at the ends, the cup's 2 mm wall (whose inside the 1.5 mm grid cannot resolve). The
            # smooth-surface bound holds where the pinch meets them: the sides within 30 mm of the middle, outside
            # and in the top 0.5 mm of material (deeper than a fingertip presses into a rigid object).
            q = _near_surface(mesh, n=3000)
            expected = -trimesh.proximity.signed_distance(mesh, q)
            err = np.abs(sdf_for(spec).distance(q) - expected)
            where = (np.abs(q[:, 2]) < 0.03) & (expected > -0.0005)
            assert where.sum() > 200
            err = err[where]
        assert np.mean(err < MESH_TOLERANCE_M) >= 0.98, np.sort(err)[-20:]
    else:
        np.testing.assert_allclose(d, expected, atol=MESH_TOLERANCE_M)


@pytest.mark.parametrize("key", [s.key for s in CATALOG if s.shape == "compound"])
def test_compound_sdf_is_the_union_of_its_element_meshes(key):
    # The compound's visual mesh is its elements' overlapping shells: a point is inside the union when it is
    # inside any shell, and the union's surface is every shell point outside the other shells.
    spec = CATALOG[key]
    sdf = sdf_for(spec)
    shells = trimesh.load(str(spec.mesh_path), process=False).split(only_watertight=True)
    assert len(shells) == len(sdf.parts) == 2
    rng = np.random.default_rng(0)
    lo, hi = np.array(spec.dims_m) * -0.6, np.array(spec.dims_m) * 0.6
    q = rng.uniform(lo, hi, (3000, 3))
    inside = np.any([s.contains(q) for s in shells], axis=0)
    d = sdf.distance(q)
    clear = np.abs(d) > MESH_TOLERANCE_M  # leave the faceting band aside
    np.testing.assert_array_equal((d < 0)[clear], inside[clear])
    for k, shell in enumerate(shells):
        others = [s for j, s in enumerate(shells) if j != k]
        v = shell.vertices[~np.any([s.contains(shell.vertices) for s in others], axis=0)]
        assert np.abs(sdf.distance(v)).max() < 5e-5  # on the true surface (measured 12 um: the seam)


def test_ellipsoid_estimate_is_within_4_percent_of_the_distance_near_the_surface():
    # points at a known distance along the true normal, up to 5 mm in and out (measured: at most 3.3 % for the
    # flattest catalog ellipsoid, the duck's 60 x 80 x 45 mm body; 0.7 % for the strawberry)
    rng = np.random.default_rng(2)
    for semi in ((0.0219, 0.0219, 0.0275), (0.027, 0.027, 0.034), (0.03, 0.035, 0.045), (0.03, 0.04, 0.0225)):
        u = rng.normal(size=(2000, 3))
        base = u / np.linalg.norm(u, axis=1, keepdims=True) * semi
        n = base / np.square(semi)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        off = rng.uniform(-0.005, 0.005, 2000)
        d = EllipsoidSDF(semi).distance(base + off[:, None] * n)
        assert np.all(np.abs(d - off) <= 0.04 * np.abs(off) + 1e-9)


def test_primitives_by_hand():
    pts = np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.02, 0.02, 0.0], [0.0, 0.0, 0.05]])
    np.testing.assert_allclose(SphereSDF(0.02).distance(pts), [-0.02, 0.01, np.hypot(0.02, 0.02) - 0.02, 0.03])
    np.testing.assert_allclose(BoxSDF((0.01, 0.01, 0.01)).distance(pts),
                               [-0.01, 0.02, np.hypot(0.01, 0.01), 0.04])
    np.testing.assert_allclose(CylinderSDF(0.01, 0.04).distance(pts), [-0.01, 0.02, np.hypot(0.02, 0.02) - 0.01,
                                                                       0.03])
    with pytest.raises(ConfigError, match=r"shape \(n, 3\)"):
        SphereSDF(0.01).distance(np.zeros(3))


@pytest.mark.parametrize("key", ["golf_ball", "apple"])
@pytest.mark.slow
def test_grid_sdf_of_a_mesh_matches_trimesh(key):
    # Trilinear interpolation of a 1.7-2.7 mm grid (30k nodes) on smooth shapes (measured p99 0.06-0.08 mm, max
    # 0.11 mm); near sharp edges the error grows to about a third of the step (0.5 mm on the can's rim at
    # 2.7 mm), so meshes with sharp edges want a finer `spacing_m`.
    mesh = trimesh.load(str(CATALOG[key].mesh_path), process=False)
    grid = GridSDF(mesh, max_points=30_000)
    q = _near_surface(mesh, 500)
    expected = -trimesh.proximity.signed_distance(mesh, q)
    err = np.abs(grid.distance(q) - expected)
    assert np.quantile(err, 0.99) < 2.5e-4 and err.max() < 6e-4
    far = np.array([[1.0, 0.0, 0.0]])
    assert grid.distance(far)[0] > 0.9  # beyond the grid: never an intrusion


def test_grid_sdf_refuses_an_open_mesh():
    mesh = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    mesh.faces = mesh.faces[:-2]
    with pytest.raises(ConfigError, match="watertight"):
        GridSDF(mesh)


def _grid_read_reference(g: GridSDF, points: np.ndarray) -> np.ndarray:
    """GridSDF's read as first written, point rows (n, 3) and an (n, 8) corner table: the reference the faster
    coordinate-row read must equal bit for bit."""
    v = g.values
    corners = np.stack([v[:-1, :-1, :-1], v[1:, :-1, :-1], v[:-1, 1:, :-1], v[1:, 1:, :-1],
                        v[:-1, :-1, 1:], v[1:, :-1, 1:], v[:-1, 1:, 1:], v[1:, 1:, 1:]], axis=-1).reshape(-1, 8)
    strides = np.array([(g.shape[1] - 1) * (g.shape[2] - 1), g.shape[2] - 1, 1])
    upper = g.origin_m + g.spacing_m * (np.asarray(g.shape) - 1)
    p = np.ascontiguousarray(points)
    clamped = np.minimum(np.maximum(p, g.origin_m), upper)
    out = p - clamped
    beyond = np.sqrt(np.einsum("ij,ij->i", out, out))
    u = (clamped - g.origin_m) * (1.0 / g.spacing_m)
    i0 = np.minimum(u.astype(np.intp), np.asarray(g.shape) - 2)
    f = u - i0
    c = np.take(corners, i0 @ strides, axis=0)
    lo_x = c[:, 0::2]
    cx = lo_x + (c[:, 1::2] - lo_x) * f[:, 0:1]
    lo_y = cx[:, 0::2]
    cy = lo_y + (cx[:, 1::2] - lo_y) * f[:, 1:2]
    return cy[:, 0] + (cy[:, 1] - cy[:, 0]) * f[:, 2] + beyond


@pytest.mark.parametrize("key", ["yellow_cup", "apple"])
def test_grid_sdf_read_equals_the_row_wise_reference(key):
    spec = CATALOG[key]
    g = sdf_for(spec)
    rng = np.random.default_rng(3)
    ext = np.array(spec.dims_m)
    pts = rng.uniform(-0.7, 0.7, (5000, 3)) * ext  # inside, near the surface, and beyond the grid
    expected = _grid_read_reference(g, pts)
    # on the grid the arithmetic is the same, bit for bit; beyond it the distance to the grid box is summed in
    # another order than einsum's (a last-bit difference, on points more than the padding away from the object)
    inside = np.all((pts >= g.origin_m) & (pts <= g.origin_m + g.spacing_m * (np.asarray(g.shape) - 1)), axis=1)
    assert 1000 < inside.sum() < len(pts)
    for layout in (pts, np.ascontiguousarray(pts.T).T):  # (n, 3) rows; the taxel model's transposed (3, n)
        d = g.distance(layout)
        assert np.array_equal(d[inside], expected[inside])
        np.testing.assert_allclose(d[~inside], expected[~inside], rtol=1e-15, atol=0)
    assert np.array_equal(g.distance(pts[:1]), expected[:1]) or not inside[0]


def test_a_cached_grid_reads_back_bit_for_bit_without_rebuilding(tmp_path, monkeypatch):
    import trimesh

    import workbench.objects.grid_sdf as grid_module
    from workbench.objects.grid_sdf import GridSDF, cached_grid_sdf, grid_cache_key

    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.02)
    built = cached_grid_sdf(mesh, spacing_m=0.004, cache_dir=tmp_path)
    files = list(tmp_path.glob("*.npz"))
    assert [f.name for f in files] == [grid_cache_key(mesh, spacing_m=0.004, padding_m=0.005) + ".npz"]
    fresh = GridSDF(mesh, spacing_m=0.004)
    assert np.array_equal(built.values, fresh.values)

    def no_build(*args, **kwargs):
        raise AssertionError("the grid was rebuilt instead of read from the cache")

    monkeypatch.setattr(grid_module, "nearest_triangle_distance", no_build)
    again = cached_grid_sdf(mesh, spacing_m=0.004, cache_dir=tmp_path)
    pts = np.random.default_rng(0).uniform(-0.03, 0.03, size=(500, 3))
    assert np.array_equal(again.distance(pts), fresh.distance(pts))
    assert again.shape == fresh.shape and np.array_equal(again.origin_m, fresh.origin_m)


def test_the_grid_cache_key_follows_the_geometry_and_an_unreadable_file_is_rebuilt(tmp_path):
    import trimesh

    from workbench.objects.grid_sdf import cached_grid_sdf, grid_cache_key

    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.02)
    moved = mesh.copy()
    moved.vertices[0] += 1e-9
    key = grid_cache_key(mesh, spacing_m=0.004, padding_m=0.005)
    assert key != grid_cache_key(moved, spacing_m=0.004, padding_m=0.005)
    assert key != grid_cache_key(mesh, spacing_m=0.003, padding_m=0.005)
    (tmp_path / f"{key}.npz").write_bytes(b"not a grid")
    sdf = cached_grid_sdf(mesh, spacing_m=0.004, cache_dir=tmp_path)
    assert sdf.distance(np.zeros((1, 3)))[0] < -0.015  # the sphere's centre, 20 mm inside
    with np.load(tmp_path / f"{key}.npz") as f:  # replaced by the rebuilt grid
        assert np.array_equal(f["values"], sdf.values)
