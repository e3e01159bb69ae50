"""The senses' fast paths give the bits the plain computation gives (issue 27, "less outside the solver").

A fingertip read that skips the cover points which provably cannot be loaded (`Fingertip._culled_loads`, for the
SDFs of `CULLED_SDFS`) must find the same loaded points, in the same order, with the same loads, as evaluating the
SDF at all 647 points; the Lipschitz bounds it rests on must hold; and the observation's arithmetic written out on
floats (forward kinematics of both pinch fingers at once, the object position, the force estimate, the pinch width)
must equal numpy's, bit for bit. The trial-level proof is the fingerprint tests (tests/test_same_results.py,
test_same_outputs.py, test_same_presentations.py), unchanged by these paths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from workbench.objects.catalog import open_catalog
from workbench.objects.sdf import (BoxSDF, CupSDF, CylinderSDF, EllipsoidSDF, GridSDF, SphereSDF, UnionSDF,
                                   sdf_for)
from workbench.sim.object_position import object_position_rad
from workbench.sim.tactile import (CULLED_SDFS, Fingertip, ObjectGeometry, TactileConfig, calibration_counts_per_n,
                                   force_estimate_n, force_vector_counts)
from workbench.sim.taxel_response import _sparse_loads
from workbench.sim.world import World, WorldConfig

CFG = TactileConfig()
SPACING = CFG.sample_spacing_m


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a).tobytes()


def _full_loads(tip: Fingertip, sdf, a: np.ndarray, b: np.ndarray, force: float):
    """The read without the cull: the SDF at every cover point (what `Fingertip.raw` does for other SDFs)."""
    geo = tip._geo
    return _sparse_loads(-sdf.distance((a @ geo.points_link_t + b[:, None]).T), force, SPACING, geo.areas_m2)


class _Counting:
    """An SDF that counts the points it is asked about (to check that the cull skips some)."""

    def __init__(self, sdf):
        self.sdf, self.points = sdf, 0
        self.lipschitz_bound = sdf.lipschitz_bound

    def distance(self, points_m):
        self.points += len(points_m)
        return self.sdf.distance(points_m)


def _pose_touching(tip: Fingertip, sdf, rng: np.random.Generator, depth_m: float):
    """A link -> object map (a, b) that puts the object's surface `depth_m` into the pad (the smallest signed
    distance over the cover points equals -depth_m, to within 1e-9 m): the pad point comes in from 0.2 m along a
    random direction from the object's centre in 1 mm steps until it is that deep, then bisection."""
    geo = tip._geo
    pad = np.array([-0.0122, 0.0065, 0.0]) * np.array([-1.0, 1.0, -1.0])  # a pad point, link frame
    for _ in range(100):
        a = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)

        def nearest(t: float) -> float:  # the smallest signed distance with the pad point at t u
            b = t * u - a @ pad
            return float(sdf.distance((a @ geo.points_link_t + b[:, None]).T).min())

        hi = 0.2
        while hi > 0.0 and nearest(hi - 0.001) >= -depth_m:
            hi -= 0.001
        if hi > 0.0:  # else the pad missed the object (an open cup's hollow): another direction
            break
    else:
        raise AssertionError(f"no pose {depth_m} m deep into {sdf!r} in 100 directions")
    lo = hi - 0.001
    for _ in range(60):
        t = 0.5 * (lo + hi)
        if nearest(t) < -depth_m:
            lo = t
        else:
            hi = t
    return a, hi * u - a @ pad


def _walk(tip: Fingertip, sdf, rng: np.random.Generator, n: int, depth_m: float):
    """Poses of a held object: small random moves about a touching pose, a jump to a new touching pose now and
    then, and grazing poses where the nearest cover point sits within micrometres of the loading threshold."""
    a, b = _pose_touching(tip, sdf, rng, depth_m)
    for i in range(n):
        if i % 50 == 49:
            a, b = _pose_touching(tip, sdf, rng, depth_m)
        elif i % 50 == 25:
            # grazing: the nearest point's intrusion within 1e-9 m of -spacing / 2 (loaded or not by a hair)
            a, b = _pose_touching(tip, sdf, rng, -0.5 * SPACING + rng.uniform(-1e-9, 1e-9))
        else:
            a = Rotation.from_rotvec(rng.normal(scale=2e-3, size=3)).as_matrix() @ a
            b = b + rng.normal(scale=2e-5, size=3)
        yield a, b


def _mesh_sdfs():
    catalog = open_catalog(None)
    return [(key, sdf_for(catalog[key])) for key in ("apple", "potted_meat_can", "pear")]


@pytest.mark.parametrize("key,sdf", _mesh_sdfs(), ids=lambda v: v if isinstance(v, str) else "")
def test_a_culled_grid_read_equals_the_full_read_bit_for_bit(key, sdf):
    assert isinstance(sdf, CULLED_SDFS)
    tip = Fingertip(-1, 0, 0, config=CFG)
    counting = _Counting(sdf)
    g = ObjectGeometry(counting, np.eye(3), np.zeros(3))
    rng = np.random.default_rng(7)
    reads, loaded, grazing = 0, 0, 0
    for depth in (0.0004, 0.003):  # a light touch, a deep press
        for a, b in _walk(tip, sdf, rng, 150, depth):
            full = _full_loads(tip, sdf, a, b, 2.5)
            culled = tip._culled_loads(1, g, sdf.lipschitz_bound, a, b, 2.5)
            assert (full is None) == (culled is None)
            if full is not None:
                assert _bits(full[0]) == _bits(culled[0]) and _bits(full[1]) == _bits(culled[1])
                loaded += 1
            sdf_all = sdf.distance((a @ tip._geo.points_link_t + b[:, None]).T)
            grazing += bool(np.abs(sdf_all - 0.5 * SPACING).min() < 1e-8)
            reads += 1
    assert loaded > reads // 2 and grazing >= 4, (loaded, grazing)
    # the cull skipped most of the cover: fewer than half the points were evaluated on average
    assert counting.points < 0.5 * reads * len(tip._geo.areas_m2), counting.points / reads


@pytest.mark.parametrize("sdf", [SphereSDF(0.033), BoxSDF((0.03, 0.02, 0.025)), CylinderSDF(0.033, 0.1),
                                 CupSDF(0.04, 0.08, 0.004, 0.005),
                                 UnionSDF((SphereSDF(0.02, (0.0, 0.0, 0.01)), SphereSDF(0.015, (0.0, 0.01, -0.02))))],
                         ids=lambda s: type(s).__name__)
def test_the_cull_is_exact_for_every_sdf_with_a_bound(sdf):
    """The analytic SDFs are not culled in a read (the bookkeeping costs more than their points), but their bounds
    are proven: culling with them gives the full read's bits too."""
    tip = Fingertip(-1, 0, 0, config=CFG)
    g = ObjectGeometry(sdf, np.eye(3), np.zeros(3))
    rng = np.random.default_rng(3)
    for a, b in _walk(tip, sdf, rng, 120, 0.0008):
        full = _full_loads(tip, sdf, a, b, 1.0)
        culled = tip._culled_loads(1, g, sdf.lipschitz_bound, a, b, 1.0)
        assert (full is None) == (culled is None)
        if full is not None:
            assert _bits(full[0]) == _bits(culled[0]) and _bits(full[1]) == _bits(culled[1])


def test_a_new_object_on_the_same_body_id_starts_the_bounds_afresh():
    """The bounds belong to one ObjectGeometry: a reset world may reuse the body id for another object."""
    (_, apple), (_, can) = _mesh_sdfs()[:2]
    tip = Fingertip(-1, 0, 0, config=CFG)
    rng = np.random.default_rng(5)
    a, b = _pose_touching(tip, apple, rng, 0.001)
    tip._culled_loads(1, ObjectGeometry(apple, np.eye(3), np.zeros(3)), apple.lipschitz_bound, a, b, 1.0)
    a2, b2 = _pose_touching(tip, can, rng, 0.001)
    culled = tip._culled_loads(1, ObjectGeometry(can, np.eye(3), np.zeros(3)), can.lipschitz_bound, a2, b2, 1.0)
    full = _full_loads(tip, can, a2, b2, 1.0)
    assert _bits(full[0]) == _bits(culled[0]) and _bits(full[1]) == _bits(culled[1])


@pytest.mark.parametrize("sdf", [SphereSDF(0.02, (0.001, 0.0, 0.0)), BoxSDF((0.01, 0.02, 0.005)),
                                 CylinderSDF(0.015, 0.04), CupSDF(0.03, 0.05, 0.003, 0.004),
                                 *[s for _, s in _mesh_sdfs()]],
                         ids=lambda s: type(s).__name__)
def test_the_lipschitz_bounds_hold(sdf):
    rng = np.random.default_rng(11)
    p = rng.normal(scale=0.04, size=(20000, 3))  # inside, near and beyond the grids' boxes
    q = p + rng.normal(scale=rng.choice([1e-4, 1e-3, 1e-2], size=(20000, 1)), size=(20000, 3))
    slope = np.abs(sdf.distance(p) - sdf.distance(q)) / np.linalg.norm(p - q, axis=1)
    assert slope.max() <= sdf.lipschitz_bound
    if isinstance(sdf, GridSDF):
        assert 1.0 <= sdf.lipschitz_bound < 2.5  # about sqrt(3 + 1): node values of a distance, plus the box's


def test_no_bound_where_none_is_proven():
    assert EllipsoidSDF((0.03, 0.02, 0.01)).lipschitz_bound is None
    assert UnionSDF((SphereSDF(0.01), EllipsoidSDF((0.03, 0.02, 0.01)))).lipschitz_bound is None
    assert UnionSDF((SphereSDF(0.01), BoxSDF((0.01, 0.01, 0.01)))).lipschitz_bound == 1.0


def _grid_distance_as_before(g: GridSDF, points_m: np.ndarray) -> np.ndarray:
    """GridSDF.distance as it was written before its fast path (the reference for its bits)."""
    q = np.asarray(points_m, dtype=float).T
    clamped = np.minimum(np.maximum(q, g._lower_col), g._upper_col)
    out = q - clamped
    beyond = np.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    u = (clamped - g._lower_col) * (1.0 / g.spacing_m)
    i0 = np.minimum(u.astype(np.intp), g._last_cell)
    f = u - i0
    cell = i0[0] * g._cell_strides[0] + i0[1] * g._cell_strides[1] + i0[2]
    c = np.take(g._corners_t, cell, axis=1)
    lo_x = c[0::2]
    cx = lo_x + (c[1::2] - lo_x) * f[0]
    lo_y = cx[0::2]
    cy = lo_y + (cx[1::2] - lo_y) * f[1]
    return cy[0] + (cy[1] - cy[0]) * f[2] + beyond


@pytest.mark.parametrize("scale_m", [0.005, 0.02, 0.06])  # all within the grid box, some beyond, most beyond
def test_grid_distance_keeps_its_bits(scale_m):
    _, sdf = _mesh_sdfs()[0]
    rng = np.random.default_rng(2)
    for n in (1, 7, 647, 5000):
        pts = rng.normal(scale=scale_m, size=(n, 3))
        assert _bits(sdf.distance(pts)) == _bits(_grid_distance_as_before(sdf, pts))


def test_force_estimate_and_object_position_keep_numpys_bits():
    rng = np.random.default_rng(4)
    kcal = calibration_counts_per_n(CFG)
    for _ in range(3000):
        counts = np.rint(rng.uniform(0, 255, size=12) * (rng.uniform(size=12) < 0.5))
        f = force_estimate_n(counts, CFG)
        assert isinstance(f, np.float64)
        assert _bits(f) == _bits(np.linalg.norm(force_vector_counts(counts), axis=-1) / kcal)
        a, b, ct, cm = (rng.normal(scale=0.05, size=3) for _ in range(4))
        o = (a + b) / 2.0
        ob, oc = b - o, (ct + cm) / 2.0 - o
        assert object_position_rad(a, b, ct, cm) == math.atan2(float(np.linalg.norm(np.cross(ob, oc))),
                                                               float(ob @ oc))
    # several fingertips at once keep the vectorised norm
    many = rng.uniform(0, 255, size=(5, 12))
    assert _bits(force_estimate_n(many, CFG)) == _bits(np.linalg.norm(force_vector_counts(many), axis=-1) / kcal)


def _link_poses_as_before(hand, finger: str, q_rad: dict) -> list:
    """Hand.finger_link_poses as it was written before its first link was computed once (the reference)."""
    pos, rot = hand._base_pose
    out = []
    for j in range(4):
        name = f"{finger}_{j}"
        xyz, r0 = hand._origins[name]
        c, s = math.cos(q_rad[name]), math.sin(q_rad[name])
        rz = np.eye(3)
        rz[0, 0], rz[0, 1], rz[1, 0], rz[1, 1] = c, -s, s, c
        pos = pos + rot @ xyz
        rot = rot @ r0 @ rz
        out.append((pos, rot))
    return out


def test_forward_kinematics_of_several_fingers_at_once_keeps_the_bits():
    with World(WorldConfig()) as w:
        hand = w.hand
        rng = np.random.default_rng(9)
        for _ in range(200):
            q = {name: float(v) for name, v in zip(hand.joint_index, rng.uniform(-0.3, 1.6, len(hand.joint_index)))}
            fingers = tuple(rng.permutation(["thumb", "index", "middle", "ring", "little"])[:rng.integers(1, 6)])
            many = hand.fingers_link_poses(fingers, q)
            for f in fingers:
                ref = _link_poses_as_before(hand, f, q)
                one = hand.finger_link_poses(f, q)
                for (p0, r0), (p1, r1), (p2, r2) in zip(ref, one, many[f]):
                    assert _bits(p0) == _bits(p1) == _bits(p2) and _bits(r0) == _bits(r1) == _bits(r2)


def test_an_observation_keeps_the_bits_of_the_plain_computation():
    """Contact points, alpha_o and the pinch width of `HandEnv.observe`, recomputed the plain numpy way from the
    observation's own encoders and taxels."""
    from workbench.protocol.trial import ScriptedProtocol
    from workbench.sim.env import HandEnv
    from workbench.sim.tactile import PAD_POINT_TAXEL_M, TAXEL_POSITIONS_M, TAXEL_TO_LINK

    with HandEnv() as env:
        ScriptedProtocol(env, "benchmark", stop_after="stabilize").run("tennis_ball", 0)
        hand = env.world.hand
        for tick in range(12):
            obs = env.observe(("thumb", "middle") if tick % 3 else ("thumb",))
            q = hand.sensed_angles_rad(obs.encoders_deg)
            contact = []
            for f in ("thumb", "middle"):
                pos, rot = _link_poses_as_before(hand, f, q)[3]
                counts = obs.taxels_counts.get(f)
                total = counts.sum() if counts is not None else 0.0
                local = (counts @ TAXEL_POSITIONS_M) / total if total > 0 else PAD_POINT_TAXEL_M
                contact.append(pos + rot @ (TAXEL_TO_LINK @ local))
            assert _bits(obs.contact_m) == _bits(np.array(contact))
            a, b = _link_poses_as_before(hand, "thumb", q)[1][0], _link_poses_as_before(hand, "middle", q)[1][0]
            o = (a + b) / 2.0
            ob, oc = b - o, (contact[0] + contact[1]) / 2.0 - o
            assert obs.object_position_rad == math.atan2(float(np.linalg.norm(np.cross(ob, oc))), float(ob @ oc))
            assert obs.pinch_width_m == float(np.linalg.norm(contact[0] - contact[1]))
            env.step(n_ticks=1)
