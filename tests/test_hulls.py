"""The hull budget (workbench.objects.hulls): what a cut keeps, how far it may move the contact, and that the
built-in set and `objects add` both use it."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from workbench.objects.hulls import HULL_TOLERANCE_M, distance_outside, reduce_hull, visual_error_m
from workbench.core.paths import OBJECTS_DIR


def _sphere_points(n: int, radius: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    return radius * v / np.linalg.norm(v, axis=1, keepdims=True)


def test_every_vertex_of_the_part_lies_within_the_tolerance_of_the_kept_hull():
    pts = _sphere_points(600, 0.03)
    cut = reduce_hull(pts)
    assert cut.n_input == 600 and 20 < len(cut.vertices) < 600
    exact = distance_outside(pts, cut.vertices, cut.faces)
    assert exact.max() <= HULL_TOLERANCE_M + 1e-12
    assert cut.error_m == pytest.approx(exact.max())
    # the kept vertices are the part's own: the cut hull lies inside the part, never outside it
    assert all(np.any(np.all(pts == v, axis=1)) for v in cut.vertices)


def test_a_tighter_tolerance_keeps_more_vertices_and_the_cut_is_deterministic():
    pts = _sphere_points(600, 0.03, seed=1)
    loose, tight = reduce_hull(pts, 0.5e-3), reduce_hull(pts, 0.05e-3)
    assert len(loose.vertices) < len(tight.vertices)
    again = reduce_hull(pts, 0.5e-3)
    assert np.array_equal(loose.vertices, again.vertices) and np.array_equal(loose.faces, again.faces)


def test_a_box_keeps_its_eight_corners():
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-2, 2) for z in (-3, 3)], float) * 0.01
    extra = np.array([[0.0, 0.0, 0.03], [0.01, 0.0, 0.0], [0.0, 0.005, 0.0]])  # on faces and inside
    cut = reduce_hull(np.vstack([corners, extra]))
    assert len(cut.vertices) == 8 and cut.error_m == 0.0


def test_the_faces_are_wound_outward():
    cut = reduce_hull(_sphere_points(300, 0.02, seed=2))
    mesh = trimesh.Trimesh(cut.vertices, cut.faces, process=False)
    assert mesh.is_watertight and mesh.volume > 0


@pytest.mark.parametrize("bad", [0.0, -1e-4, float("nan")])
def test_a_tolerance_that_is_not_a_positive_distance_is_refused(bad):
    with pytest.raises(ValueError, match="expected a positive distance"):
        reduce_hull(_sphere_points(50, 0.02), bad)


def test_the_visual_error_is_the_depth_of_the_shown_surface_outside_the_contact_surface():
    cube = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    inner = trimesh.creation.box(extents=(0.0176, 0.0176, 0.0176))  # 1.2 mm inside on every face
    err = visual_error_m(np.asarray(cube.vertices), [(np.asarray(inner.vertices), np.asarray(inner.faces))], 0.001)
    # a cube's corner lies 1.2 * sqrt(3) mm from the inner cube's corner; the margin takes 1 mm of it
    assert err == pytest.approx(1.2e-3 * np.sqrt(3) - 1e-3, abs=1e-9)


@pytest.mark.parametrize("key", ["potted_meat_can", "chips_can", "apple"])
def test_the_committed_parts_lie_within_the_budget_of_the_shape_they_were_cut_from(key):
    """Every vertex of a part as the shape generates it lies within the tolerance of the committed (cut) part,
    and the cut kept fewer vertices."""
    from workbench.objects.ycb.geometry import collision_elements
    from workbench.objects.ycb.sources import SOURCES

    src = next(s for s in SOURCES if s.key == key)
    _, generated = collision_elements(src)
    assert generated
    for fname, part in generated.items():
        committed = trimesh.load(OBJECTS_DIR / "meshes" / fname, force="mesh", process=False)
        exact = distance_outside(np.asarray(part.vertices), np.asarray(committed.vertices),
                                 np.asarray(committed.faces))
        assert exact.max() <= HULL_TOLERANCE_M + 2e-6, fname  # + the OBJ files' micrometre rounding
        assert len(committed.vertices) <= len(part.vertices), fname
