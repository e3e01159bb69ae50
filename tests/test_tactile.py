"""The taxel model against values that can be computed by hand, and a real pushed fingertip."""

import numpy as np
import pybullet as p
import pytest
from scipy.spatial.transform import Rotation

from workbench import tactile
from workbench.errors import ConfigError
from workbench.objects import load_catalog
from workbench.tactile import (PAD_TAXELS, TAXEL_NORMALS, TAXEL_POSITIONS_M, TactileConfig, finalize_counts,
                               force_estimate_n, taxel_responses)
from workbench.world import World, WorldConfig

CFG = TactileConfig()


def _push(taxel, force, depth):
    point = TAXEL_POSITIONS_M[taxel] + 0.002 * TAXEL_NORMALS[taxel]
    return taxel_responses(point[None], -TAXEL_NORMALS[taxel][None], np.array([force]), np.array([depth]), CFG)


def test_twelve_taxels_from_the_reference_file():
    assert TAXEL_POSITIONS_M.shape == (12, 3)
    np.testing.assert_allclose(np.linalg.norm(TAXEL_NORMALS, axis=1), 1.0)
    np.testing.assert_allclose(TAXEL_POSITIONS_M[11], [-0.0209, 0.0, 0.0])


def test_known_push_on_a_taxel_gives_the_hand_computed_response():
    # A 1 N hard push over taxel 6: the patch radius is sqrt(R * d), the spread sigma^2 = cover^2 + a^2/5,
    # and taxel 6's response is G * F * A_e / (2 pi sigma^2) (it sits at the centre, normal aligned).
    depth = 1.0 / 8000.0
    s = _push(6, 1.0, depth)
    a2 = CFG.fingertip_radius_m * depth
    var = CFG.cover_spread_m**2 + a2 / 5.0
    expected = CFG.gain_counts_per_n * CFG.electrode_area_m2 / (2 * np.pi * var)
    assert s[6] == pytest.approx(expected, rel=1e-9)
    assert s.argmax() == 6
    assert s[11] < 0.01 * s[6]  # the tip taxel, 9 mm away, hardly sees it


def test_force_estimate_of_a_pure_normal_push_over_a_taxel_matches_within_20_percent():
    # Over a taxel the estimate reads high (the calibration is the pad's average), most at low force where the
    # counts are few and rounding shows: measured 0.94-1.19 of the push over 0.5-4 N on the six pad taxels.

    for taxel in PAD_TAXELS:
        for force in (0.5, 1.0, 2.0, 4.0):
            counts = finalize_counts(_push(taxel, force, force / 8000.0), CFG, None)
            assert float(force_estimate_n(counts, CFG)) == pytest.approx(force, rel=0.20), (taxel, force)


def test_counts_saturate_at_255_and_noise_is_seeded():
    counts = finalize_counts(_push(6, 20.0, 20.0 / 8000), CFG, None)
    assert counts.max() == 255 and counts.min() >= 0
    noisy = TactileConfig(noise_counts=2.0)
    a = finalize_counts(_push(6, 1.0, 1 / 8000), noisy, np.random.default_rng(3))
    b = finalize_counts(_push(6, 1.0, 1 / 8000), noisy, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ConfigError, match="noise_counts"):
        TactileConfig(noise_counts=-1)


def test_force_estimate_is_within_15_percent_anywhere_on_the_pad():
    # measured: 0.87-1.11 of a 2 N push over this 5 x 5 grid
    for x in (-0.0103, -0.0112, -0.0122, -0.0131, -0.0141):
        for angle in np.radians([-30, -15, 0, 15, 30]):
            n = np.array([0.0, np.cos(angle), np.sin(angle)])
            point = np.array([x, 0.0, 0.0]) + 0.0064 * n
            s = taxel_responses(point[None], -n[None], np.array([2.0]), np.array([2.0 / 8000]), CFG)
            assert float(force_estimate_n(finalize_counts(s, CFG, None), CFG)) == pytest.approx(2.0, rel=0.15)


def test_softer_contact_spreads_over_more_taxels_under_the_same_force():
    force = 3.0
    hard = finalize_counts(_push(6, force, force / 8000.0), CFG, None)
    soft = finalize_counts(_push(6, force, force / 500.0), CFG, None)
    assert (soft > 5).sum() > (hard > 5).sum()
    assert soft.max() < hard.max()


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
        counts = w.fingertips["thumb"].read(w.object_body)
        true = w.contact_force_n((link,))
    return counts, true


def test_simulated_push_of_a_known_weight_is_estimated_within_15_percent():
    counts, true = _press("rubiks_cube", 2.0)
    assert true == pytest.approx(2.0, rel=0.05)
    assert float(force_estimate_n(counts, CFG)) == pytest.approx(2.0, rel=0.15)
    assert (counts > 0).sum() >= 2
