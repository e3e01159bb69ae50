"""How the operator presents an object to the pinch, and what a failed trial says about why it failed."""

import re

import numpy as np
import pybullet as p
import pytest

from workbench.data.dataset import trial_seed
from workbench.sim.env import HANG_M, OPEN_POSE, PINCH_FINGERS, HandEnv
from workbench.sim.presentation import draw_placement
from workbench.protocol.trial import ProtocolConfig, TrialConfig, run_trial

#: Real trials and presentations in PyBullet.
pytestmark = pytest.mark.slow


def _presented(key: str, k: int):
    """The environment after the presentation of trial k (collection seed 0), the drawn placement and the
    presentation the operator chose for it (position, orientation xyzw) and its info."""
    env = HandEnv(TrialConfig().env)
    _, info = env.reset(object_key=key, seed=trial_seed(0, key, k), observe=False)
    pos, orn = info["presented_pose"]
    return env, np.array(info["placement"].position_m), np.asarray(pos), orn, info


@pytest.mark.parametrize("key, most_m", [("chips_can", 0.010), ("tomato_soup_can", 0.010), ("wood_cube", 0.016),
                                         ("sponge_cube", 0.016)])
def test_presentation_hangs_the_object_from_the_pinch_near_its_centre(key, most_m):
    """The operator moves a tall can or a small cube only as far as it must: at the presentation it clears the
    open fingertips, both fingertips touch it before any other link does, its centre hangs at least HANG_M
    below the touch line (a pendulum about the pinch axis), and the touch line stays in the middle of its
    height, not at an edge. (The old preview moved
    the cans 14 mm down, so that they were pinched 12 mm above their axis and wedged out.)"""
    for k in range(3):
        t, drawn, pos, orn, info = _presented(key, k)
        try:
            move = np.linalg.norm(pos - drawn)
            # moves are whole 1 mm steps: 10 of them may read 10.000000000000002 mm
            assert move <= most_m + 1e-9, (key, k, move)
            assert info["presentation_move_m"] == pytest.approx(move, abs=1e-3)
            t.world.set_object_kinematic(pos.tolist(), orn)
            pose = dict(OPEN_POSE)
            c, obj, hand = t.world.client, t.world.object_body, t.hand
            hand.reset(pose)  # handed between the open fingertips, clear of both
            assert all(t.gap_m(f) >= 0.001 - 1e-9 for f in PINCH_FINGERS), (key, k)
            touch_z = []
            for f in PINCH_FINGERS:
                tip, motor = hand.fingertip_links[f], f"{f}_proximal"
                while not (cps := p.getClosestPoints(obj, hand.body, 0.0, linkIndexB=tip, physicsClientId=c)):
                    assert pose[motor] < hand.motor_limits[motor][1], (key, k, f)
                    pose[motor] += 0.008
                    hand.reset(pose)
                touch_z.append(min(cps, key=lambda cp: cp[8])[5][2])
            tips = {hand.fingertip_links[f] for f in PINCH_FINGERS}
            others = [-1] + [j for j in hand.link_index.values() if j not in tips]
            assert not any(p.getClosestPoints(obj, hand.body, 0.0, linkIndexB=j, physicsClientId=c) for j in others)
            above = float(np.mean(touch_z)) - pos[2]
            assert HANG_M - 1e-9 <= above < 0.6 * t.object_spec.grasp_width_m / 2, (key, k, above)
        finally:
            t.world.close()


def test_a_dropped_trial_says_in_which_phase_which_fingertip_and_how_far():
    weak = TrialConfig(protocol=ProtocolConfig(grip_init_n=0.3, grip_squeeze_n=0.3))
    r = run_trial("chips_can", "benchmark", trial_seed(0, "chips_can", 0), config=weak)
    assert r.status == "dropped", r.message
    m = re.fullmatch(r"(the object left the hand|both fingertips lost the object) during (\w+) at [\d.]+ s: "
                     r"(?:(thumb|middle) fingertip lost contact first \((\w+), [\d.]+ s\)|both fingertips still "
                     r"touching \(the object slid between them\)); object moved (\d+) mm \((-?\d+) mm down\) "
                     r"from where it was grasped", r.message)
    assert m, r.message
    assert m.group(2) in ("stabilize", "squeeze", "wrap")
    assert int(m.group(6)) > 0  # a dropped object falls


def test_a_trial_without_contact_says_how_far_the_fingertip_stayed():
    r = run_trial("golf_ball", "benchmark", 0, config=TrialConfig(protocol=ProtocolConfig(approach_timeout_s=0.05)))
    assert r.status == "no_contact"
    assert re.search(r"found no contact in 0\.1 s of approach \((thumb|middle) \d+ mm from it", r.message), r.message


def test_placement_is_drawn_around_the_pinch_point_of_the_objects_width():
    from workbench.core.errors import ConfigError
    from workbench.sim.presentation import OperatorConfig, pinch_frame

    thumb, middle = np.array([0.0, 0.0, 0.2]), np.array([0.09, 0.0, 0.2])
    centre = np.array([0.046, -0.009, 0.197])  # where the pads meet a 27 mm cube: across and below the open line
    cfg = OperatorConfig()
    frame = pinch_frame(thumb, middle)
    offsets = []
    for seed in range(200):
        pl = draw_placement(np.random.default_rng(seed), thumb_pad_m=thumb, middle_pad_m=middle,
                            grasp_width_m=0.0266, config=cfg, pinch_centre_m=centre)
        offsets.append(frame.T @ (np.array(pl.position_m) - centre))
    offsets = np.array(offsets)
    assert np.all(np.abs(offsets[:, 0]) <= cfg.axial_range_m + 1e-12)
    assert np.all(np.abs(offsets[:, 1:]) <= cfg.lateral_range_m + 1e-12)
    assert np.abs(offsets.mean(axis=0)).max() < 0.001  # centred on the given point, not on the open midpoint
    # same draws without a centre: around the open pads' midpoint
    pl = draw_placement(np.random.default_rng(0), thumb_pad_m=thumb, middle_pad_m=middle, grasp_width_m=0.0266)
    np.testing.assert_allclose(np.array(pl.position_m) - (thumb + middle) / 2, offsets[0] + 0 * centre, atol=1e-12)
    # an object that fills the aperture once the centre's own shift along the pinch axis is counted
    with pytest.raises(ConfigError, match="does not fit"):
        draw_placement(np.random.default_rng(0), thumb_pad_m=thumb, middle_pad_m=middle, grasp_width_m=0.085,
                       pinch_centre_m=np.array([0.047, 0.0, 0.2]))
    with pytest.raises(ConfigError, match="pinch_centre_m"):
        draw_placement(np.random.default_rng(0), thumb_pad_m=thumb, middle_pad_m=middle, grasp_width_m=0.03,
                       pinch_centre_m=np.array([np.nan, 0.0, 0.2]))


@pytest.mark.parametrize("k", [13, 17, 18, 19])
def test_the_duck_is_handed_over_with_an_antipodal_pinch_and_held(k):
    """Collection seed 0, trials 13 and 17-19: the old presentation put a fingertip on the duck's shoulder, above
    its belly's widest section, where the normal tilts past the 38.7 deg friction cone (mu 0.8); the duck was
    squeezed out just after the operator let go, in both conditions. The operator now finds an antipodal pinch."""
    env, _, _, _, info = _presented("rubber_duck", k)
    env.close()
    assert info["presentation_antipodal"], k
    r = run_trial("rubber_duck", "stabilized", trial_seed(0, "rubber_duck", k))
    assert r.status == "ok", r.message
    assert r.extras["presentation_antipodal"] == 1.0



def test_the_presentation_orientations_share_one_composition():
    from scipy.spatial.transform import Rotation

    from workbench.sim.presentation import Placement, level_orientation, pinch_frame, presentation_orientation, \
        square_orientation

    thumb, middle = np.array([0.01, -0.03, 0.2]), np.array([0.05, 0.02, 0.21])
    frame = pinch_frame(thumb, middle)
    yaw, roll, pitch = 0.2, -0.3, 0.1
    # squared: the object's axes are the pinch frame's
    np.testing.assert_allclose(Rotation.from_quat(square_orientation(thumb, middle)).as_matrix(), frame, atol=1e-12)
    # levelled: the frame turned by the drawn yaw about world up, the drawn roll and pitch dropped
    placement = Placement(0.0, 0.0, 0.0, roll, pitch, yaw, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    np.testing.assert_allclose(Rotation.from_quat(level_orientation(placement, thumb, middle)).as_matrix(),
                               Rotation.from_euler("z", yaw).as_matrix() @ frame, atol=1e-12)
    # drawn: a roll about the pinch axis leaves the object's x on the (turned) pinch axis
    drawn = Rotation.from_quat(presentation_orientation(frame, yaw_rad=yaw, roll_rad=roll)).as_matrix()
    np.testing.assert_allclose(drawn[:, 0], Rotation.from_euler("z", yaw).as_matrix() @ frame[:, 0], atol=1e-12)
    assert abs(drawn[:, 2] @ (Rotation.from_euler("z", yaw).as_matrix() @ frame[:, 2]) - np.cos(roll)) < 1e-12


@pytest.mark.slow
def test_the_presentation_orientations_keep_their_bits():
    """The datasets of protocol 7 were collected with these compositions written out; composing an identity turn
    instead changes a quaternion's last bits (and so a presentation), so a zero turn is left out."""
    from scipy.spatial.transform import Rotation

    from workbench.sim.presentation import Placement, level_orientation, pinch_frame, presentation_orientation, \
        square_orientation

    rng = np.random.default_rng(20000)
    for _ in range(20000):
        thumb, middle = rng.normal(size=3), rng.normal(size=3)
        yaw, roll, pitch = rng.uniform(-0.3, 0.3, 3)
        frame = pinch_frame(thumb, middle)
        z, f = Rotation.from_euler("z", yaw), Rotation.from_matrix(frame)
        local = Rotation.from_euler("xyz", [roll, pitch, 0.0])
        assert presentation_orientation(frame, yaw_rad=yaw, roll_rad=roll, pitch_rad=pitch) == \
            tuple(float(v) for v in (z * f * local).as_quat())
        placement = Placement(0.0, 0.0, 0.0, roll, pitch, yaw, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        assert level_orientation(placement, thumb, middle) == tuple(float(v) for v in (z * f).as_quat())
        assert square_orientation(thumb, middle) == tuple(float(v) for v in f.as_quat())
@pytest.mark.parametrize("k", [2, 17])
def test_the_sponge_is_handed_over_so_that_the_squeeze_presses_only_its_fingertips(k):
    """Collection seed 0, benchmark trials 2 and 17 of protocol 7: the pinch was judged pressed as deep as the 4 N
    grip presses (5.1 mm into the 600 N/m sponge); the thumb's middle phalanx then reached the sponge's top face,
    pushed it where no force sensor sees, and the sponge dropped. The operator now judges the pinch pressed as deep
    as the squeeze presses (6.5 mm), where no link but the two fingertips may touch it, and the sponge is held."""
    env, _, pos, orn, _ = _presented("sponge", k)
    try:
        w, hand = env.world, env.hand
        c, obj = w.client, w.object_body
        spec = env.object_spec
        depth = w.config.softness.penetration_m(env.config.grip_squeeze_n,
                                                spec.contact_stiffness_n_per_m, spec.grasp_width_m)
        assert depth > 0.006  # the sponge: a soft object's fingertips sink millimetres
        w.set_object_kinematic(pos.tolist(), orn)
        pose = dict(OPEN_POSE)
        hand.reset(pose)
        for f in PINCH_FINGERS:
            tip, motor = hand.fingertip_links[f], f"{f}_proximal"
            while max((-cp[8] for cp in p.getClosestPoints(obj, hand.body, 0.0, linkIndexB=tip,
                                                           physicsClientId=c)), default=-1.0) < depth:
                assert pose[motor] < hand.motor_limits[motor][1], (k, f)
                pose[motor] += 0.002
                hand.reset(pose)
        tips = {hand.fingertip_links[f] for f in PINCH_FINGERS}
        touching = [name for name, j in hand.link_index.items() if j not in tips
                    and p.getClosestPoints(obj, hand.body, 0.0, linkIndexB=j, physicsClientId=c)]
        assert not touching, (k, touching)
    finally:
        env.close()
    r = run_trial("sponge", "benchmark", trial_seed(0, "sponge", k))
    assert r.status == "ok", r.message
