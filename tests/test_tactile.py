"""The taxel model against values that can be computed by hand, probes of known shape, and a real pushed fingertip."""

import numpy as np
import pybullet as p
import pytest
from scipy.spatial.transform import Rotation

from workbench.sim import tactile
from workbench.core.errors import ConfigError
from workbench.objects.catalog import load_catalog
from workbench.objects.sdf import SphereSDF
from workbench.sim.tactile import (TAXEL_NORMALS, TAXEL_POSITIONS_M, TactileConfig,
                               finalize_counts, force_estimate_n, pad_probe_pose, taxel_responses)
from workbench.sim.world import World, WorldConfig

CFG = TactileConfig().noise_free()
#: Hard object on the fingertip cover: Bullet's series stiffness of the 8 kN/m cover and a 200 kN/m object.
K_SERIES = tactile.CALIBRATION_STIFFNESS_N_PER_M


def probe(kind: str, force_n: float, x_m: float = -0.0103, angle_rad: float = 0.0, cfg=CFG) -> np.ndarray:
    """`tactile.probe_counts` with the noise-free settings."""
    return tactile.probe_counts(kind, force_n, cfg, x_m, angle_rad)


def participation(counts: np.ndarray) -> float:
    """Effective number of loaded taxels, (sum s)^2 / sum s^2."""
    return float(counts.sum() ** 2 / (counts**2).sum())


PROBES = tactile.PROBES


def test_twelve_taxels_from_the_reference_file():
    assert TAXEL_POSITIONS_M.shape == (12, 3)
    np.testing.assert_allclose(np.linalg.norm(TAXEL_NORMALS, axis=1), 1.0)
    np.testing.assert_allclose(TAXEL_POSITIONS_M[11], [-0.0209, 0.0, 0.0])


def test_the_field_carries_exactly_the_solver_force_whatever_the_geometry():
    # the loads on the cover's points add up to the normal force, for any shape and depth
    geo = tactile.sensor_geometry(CFG)
    for radius, depth in ((0.015, 1e-4), (0.0375, 4e-4), (0.03, 8e-3)):
        rot, centre, _ = pad_probe_pose(-0.0122, 0.2, radius, depth)
        delta = -tactile.object_points(SphereSDF(radius), rot, centre, CFG)
        loads = tactile.pressure_loads(delta, 2.5, CFG)
        assert loads.sum() == pytest.approx(2.5, rel=1e-12)
        assert loads.min() >= 0.0
        # the patch is where the sphere overlaps the undeformed cover: no load far from the contact
        far = np.linalg.norm(geo.points_taxel_m - (centre - radius * (centre - [centre[0], 0, 0])
                                                   / np.linalg.norm(centre[1:])), axis=1) > 0.012
        assert loads[far].sum() < 1e-9 * loads.sum() or depth > 1e-3
    # a sphere that does not reach the cover loads nothing
    rot, centre, _ = pad_probe_pose(-0.0122, 0.0, 0.015, -1e-3)
    assert tactile.pressure_loads(-tactile.object_points(SphereSDF(0.015), rot, centre, CFG), 1.0, CFG) is None


def test_an_unknown_probe_is_refused_with_the_kinds_it_knows():
    with pytest.raises(ConfigError, match="unknown probe 'cone'.*'face', 'edge' or 'sphereD'"):
        probe("cone", 3.0)


def test_four_probes_at_3n_give_different_patterns():
    # Measured (noise-free; docs/scripts/taxel_patterns.py of commit dbd7cb9 printed them):
    # taxels > 10 counts: face 3, edge 4, sphere30 4, sphere75 4;
    # effective number of loaded taxels face 4.56 > sphere75 3.50 > sphere30 3.09, edge 2.81;
    # correlations face-edge 0.79, face-sphere30 0.88, face-sphere75 0.94, edge-sphere30 0.987,
    # edge-sphere75 0.945, sphere30-sphere75 0.985.
    counts = {k: probe(k, 3.0) for k in PROBES}
    n_eff = {k: participation(c) for k, c in counts.items()}
    assert n_eff["face"] > 1.2 * n_eff["sphere75"]
    assert n_eff["sphere75"] > 1.1 * n_eff["sphere30"]
    corr = np.corrcoef(np.array([counts[k] for k in PROBES]))
    assert corr[0, 1:].max() < 0.96  # the face's band against the others
    assert corr[2, 3] < 0.995  # a small and a large sphere
    # the face loads a band along the finger: both taxel rows and the tip row respond
    face = counts["face"]
    assert face[[5, 6, 7]].sum() > 0.8 * face[[0, 1, 2]].sum() and face[9] > 10
    # the edge across the finger loads a line: the row under it carries most of the response
    edge = counts["edge"]
    assert edge[[0, 1, 2]].sum() > 0.65 * edge.sum()
    assert edge[[0, 1, 2]].sum() > 2.5 * edge[[5, 6, 7]].sum()
    # the small sphere is a spot: its peak taxel carries the largest share
    shares = {k: c.max() / c.sum() for k, c in counts.items()}
    assert shares["sphere30"] > shares["sphere75"] > shares["face"]


@pytest.mark.parametrize("kind", PROBES)
def test_force_estimate_is_within_15_percent_anywhere_on_the_pad(kind):
    # measured over this 5 x 5 grid at 2 N: face 0.93-0.95, edge 0.95-1.12, sphere30 0.91-1.07, sphere75 0.93-1.02
    ratios = []
    for x in (-0.0103, -0.0112, -0.0122, -0.0131, -0.0141):
        for angle in np.radians([-30, -15, 0, 15, 30]):
            ratios.append(float(force_estimate_n(probe(kind, 2.0, x, angle), CFG)) / 2.0)
    assert min(ratios) > 0.85 and max(ratios) < 1.15, (min(ratios), max(ratios))


@pytest.mark.parametrize("kind", PROBES)
def test_responses_grow_monotonically_with_force(kind):
    forces = (0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0)
    counts = np.array([probe(kind, f, -0.0122) for f in forces])
    assert np.all(np.diff(counts, axis=0) >= 0)  # no taxel ever drops as the push grows
    assert np.all(np.diff(counts.sum(axis=1)) > 0)
    est = [float(force_estimate_n(c, CFG)) for c in counts]
    assert np.all(np.diff(est) > 0)


def test_softer_contact_spreads_over_more_taxels_under_the_same_force():
    # the same 64 mm ball at 3 N: hard (0.39 mm overlap) and a foam (3 N on 500 N/m: 6 mm overlap)
    hard = probe("sphere64", 3.0, -0.0122)
    rot, centre, _ = pad_probe_pose(-0.0122, 0.0, 0.032, 3.0 / 500.0)
    soft = finalize_counts(taxel_responses(SphereSDF(0.032), rot, centre, 3.0, CFG), CFG, None)
    assert participation(soft) > 1.3 * participation(hard)
    assert soft.max() < hard.max()


def test_counts_saturate_at_255():
    counts = probe("sphere30", 25.0)
    assert counts.max() == 255 and counts.min() >= 0


def test_noise_free_is_exact_and_repeatable_and_noise_is_seeded():
    raw = taxel_responses(SphereSDF(0.015), *pad_probe_pose(-0.0122, 0.0, 0.015, 3.0 / K_SERIES)[:2], 3.0, CFG)
    a = finalize_counts(raw, CFG, np.random.default_rng(1))
    np.testing.assert_array_equal(a, finalize_counts(raw, CFG, None))
    np.testing.assert_array_equal(a, np.clip(np.rint(raw), 0, 255))
    noisy = TactileConfig()
    assert noisy.imperfect and not noisy.noise_free().imperfect
    imp = tactile.Imperfections.draw(np.random.default_rng(3), noisy, 0.0)
    b1 = finalize_counts(raw, noisy, np.random.default_rng(3), imperfections=imp, time_s=2.0)
    imp2 = tactile.Imperfections.draw(np.random.default_rng(3), noisy, 0.0)
    b2 = finalize_counts(raw, noisy, np.random.default_rng(3), imperfections=imp2, time_s=2.0)
    np.testing.assert_array_equal(b1, b2)
    assert not np.array_equal(b1, a)  # the imperfections change the counts...
    assert np.abs(b1 - a).max() < 0.25 * a.max()  # ...by a few counts and a few per cent
    with pytest.raises(ConfigError, match="noise_counts"):
        TactileConfig(noise_counts=-1)
    with pytest.raises(ConfigError, match="gain_spread"):
        TactileConfig(gain_spread=0.9)


def test_imperfections_at_rest_stay_below_the_contact_threshold():
    # Nothing touches: only offsets, drift and noise. The force estimate of an untouched fingertip must stay
    # below the protocol's 0.15 N contact threshold once the driver subtracts its touch threshold (measured:
    # at most 0.095 N over 200 draws x 3 times).
    cfg = TactileConfig()
    worst = 0.0
    for seed in range(200):
        rng = np.random.default_rng(seed)
        imp = tactile.Imperfections.draw(rng, cfg, 0.0)
        for t in (0.0, 3.0, 6.0):
            c = finalize_counts(np.zeros(12), cfg, rng, imperfections=imp, time_s=t)
            worst = max(worst, float(force_estimate_n(c, cfg)))
    assert worst < 0.15


def _press(key: str, weight_n: float):
    """Rest a catalog object of known weight on the upturned thumb pad and read the taxels."""
    with World(WorldConfig()) as w:
        h = w.hand
        h.reset({"thumb_opposition": 1.33})
        link = h.fingertip_links["thumb"]
        pos, orn = h.link_pose(link)
        rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        normal = rot @ (tactile.TAXEL_TO_LINK @ np.array([0.0, 1.0, 0.0]))
        # turn gravity so that it pushes the object straight onto the pad
        p.setGravity(*(-normal * weight_n / load_catalog()[key].mass_kg), physicsClientId=w.client)
        spec = load_catalog()[key]
        centre = pos + rot @ (tactile.TAXEL_TO_LINK @ np.array([-0.0122, 0.0065, 0.0])) + normal * (
            spec.grasp_width_m / 2 + 0.0005)
        # the cube's local x (a face normal) along the pad normal, so that a face lies flat on the pad
        x = normal
        y = np.cross([0.0, 0.0, 1.0], x)
        y /= np.linalg.norm(y)
        orn = Rotation.from_matrix(np.column_stack([x, y, np.cross(x, y)])).as_quat()
        w.add_object(spec, position_m=centre.tolist(), orientation_xyzw=orn.tolist())
        # slide along the pad normal only (the joint axis is in the object's frame: its local x)
        p.createConstraint(w.object_body, -1, -1, -1, p.JOINT_PRISMATIC, [1, 0, 0], [0, 0, 0], centre.tolist(),
                           childFrameOrientation=orn.tolist(), physicsClientId=w.client)
        p.setJointMotorControlArray(h.body, list(h.joint_index.values()), p.POSITION_CONTROL,
                                    targetPositions=[p.getJointState(h.body, j, physicsClientId=w.client)[0]
                                                     for j in h.joint_index.values()],
                                    forces=[50.0] * len(h.joint_index), physicsClientId=w.client)
        for _ in range(400):
            p.stepSimulation(physicsClientId=w.client)
        counts = w.fingertips["thumb"].read(w.object_body)  # no Generator: noise-free
        true = w.contact_force_n((link,))
    return counts, true


def test_simulated_push_of_a_known_weight_is_estimated_within_15_percent():
    counts, true = _press("rubiks_cube", 2.0)
    assert true == pytest.approx(2.0, rel=0.05)
    assert float(force_estimate_n(counts, CFG)) == pytest.approx(2.0, rel=0.15)
    assert (counts > 0).sum() >= 2


def test_simulated_pushes_of_a_face_and_a_ball_differ_as_the_geometry_says():
    # The same 3 N in PyBullet, centred between the taxel rows: the cube's face loads a band along the pad that
    # reaches the tip row, the golf ball a patch under the pad. Measured: face [9 58 9 0 0 9 58 9 3 15 3 0],
    # ball [10 68 10 0 0 10 65 10 2 8 2 0]; effective loaded taxels 4.10 and 3.67.
    face, f_true = _press("rubiks_cube", 3.0)
    ball, b_true = _press("golf_ball", 3.0)
    assert f_true == pytest.approx(3.0, rel=0.05) and b_true == pytest.approx(3.0, rel=0.05)
    for counts in (face, ball):
        assert float(force_estimate_n(counts, CFG)) == pytest.approx(3.0, rel=0.15)
    assert participation(face) > 1.05 * participation(ball)
    assert face[9] > 1.5 * ball[9]  # the band reaches the tip row
    assert ball.max() > 1.1 * face.max()  # the same force, more concentrated


@pytest.mark.slow
def test_a_trial_with_the_same_seed_reads_the_same_counts():
    from workbench.sim.env import HandEnv
    from workbench.protocol.trial import ScriptedProtocol

    def pinch_counts(seed):
        with HandEnv() as env:
            ScriptedProtocol(env, "benchmark", stop_after="stabilize").run("tennis_ball", seed)
            return env.observe(("thumb",)).taxels_counts["thumb"]

    a, b = pinch_counts(4), pinch_counts(4)
    np.testing.assert_array_equal(a, b)
    assert a.sum() > 0
