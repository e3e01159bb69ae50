"""HandEnv's contract: reset / observe / step, determinism bit for bit (fresh or reused client), the replay of an
episode's commands, errors that name what was wrong."""

import numpy as np
import pandas as pd
import pytest

from workbench.sim.env import FINGERTIP_ORDER, PINCH_FINGERS, HandEnv, Observation
from workbench.core.errors import ConfigError, WorkbenchError
from workbench.protocol.features import ENCODER_CHANNELS
from workbench.sim.hand import MOTORS
from workbench.objects.catalog import load_catalog
from workbench.protocol.trial import TrialConfig, run_trial

CLOSE = {"thumb_proximal": 0.15, "middle_proximal": 0.15}


def _episode(env: HandEnv, key: str, seed: int, ticks: int = 25) -> list[Observation]:
    obs, _ = env.reset(object_key=key, seed=seed)
    out = [obs]
    for _ in range(ticks):
        env.step(CLOSE)
        out.append(env.observe())
    return out


def _assert_same(a: list[Observation], b: list[Observation]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.time_s == y.time_s
        for f in FINGERTIP_ORDER:
            np.testing.assert_array_equal(x.taxels_counts[f], y.taxels_counts[f])
            assert x.force_n[f] == y.force_n[f]
        np.testing.assert_array_equal(x.encoders_deg, y.encoders_deg)
        np.testing.assert_array_equal(x.motor_positions_rad, y.motor_positions_rad)
        np.testing.assert_array_equal(x.contact_m, y.contact_m)


def test_reset_observe_step_give_the_robots_senses_with_ground_truth_apart():
    with HandEnv() as env:
        obs, info = env.reset(object_key="tennis_ball", seed=1)
        assert obs.time_s == pytest.approx(0.004)  # open and place: one physics step each
        assert set(obs.taxels_counts) == set(FINGERTIP_ORDER) == set(obs.force_n)
        assert all(v.shape == (12,) and np.all((v >= 0) & (v <= 255)) for v in obs.taxels_counts.values())
        assert obs.encoders_deg.shape == (len(ENCODER_CHANNELS),) and obs.motor_positions_rad.shape == (len(MOTORS),)
        assert obs.contact_m.shape == (2, 3)
        # ground truth only in info, never in the observation
        assert not any("object" in name and "position_rad" not in name for name in vars(obs))
        assert info["object_position_m"].shape == (3,) and set(info["contact_force_n"]) == set(FINGERTIP_ORDER)
        assert info["placement"].position_m and np.isfinite(info["presentation_move_m"])
        assert env.holding
        # the object is presented between the open fingertips: nothing touches it yet
        assert all(v == 0.0 for v in info["contact_force_n"].values())
        for _ in range(60):
            env.step(CLOSE, n_ticks=1)
            obs = env.observe(PINCH_FINGERS)
            if all(obs.force_n[f] > 0.15 for f in PINCH_FINGERS):
                break
        assert set(obs.taxels_counts) == set(PINCH_FINGERS)
        assert all(obs.force_n[f] > 0.15 for f in PINCH_FINGERS), obs.force_n
        assert obs.time_s == pytest.approx(env.time_s) and obs.time_s > 0.1
        assert obs.motor("thumb_proximal") > 0.05  # the proximal motors closed under the duty cycle
        np.testing.assert_array_equal(obs.voltage_commands, [0.15, 0.0, 0.15])
        env.release()
        assert not env.holding
        frame = env.frame()
        assert "r_hand" in frame.links and len(frame.links) == len(env.hand.link_index) + 1
        assert np.all(np.isfinite(frame.object_pose))


def test_garbage_ground_truth_changes_no_observation(monkeypatch):
    """What the env knows of the object and reports as ground truth never reaches what the robot senses.

    The sensors feel the physical scene (PyBullet's bodies, contacts and the object's shape, as a real fingertip
    feels a real object); what the env keeps beside it is its knowledge: the catalog entry (mass, friction,
    stiffness, size, pinch width), the operator's draw and the pose, speed and solver forces it reports. Two envs
    run the same episode; in one, every read of the sensors happens with all of that knowledge replaced by
    garbage (restored for the physics steps, which legitimately use the object's model): every observation must
    be the same, bit for bit."""
    import dataclasses

    from workbench.sim.world import World

    def garbage_spec(spec):
        fields = {f.name: getattr(spec, f.name) for f in dataclasses.fields(spec)}
        fields.update(mass_kg=1e3, friction=9.0, spinning_friction=1.0, rolling_friction=1.0, grasp_width_m=0.5,
                      dims_m=tuple(0.5 for _ in spec.dims_m), contact_stiffness_n_per_m=1.0,
                      contact_damping_n_s_per_m=1e6, softness="soft" if spec.softness != "soft" else "hard")
        out = object.__new__(type(spec))
        for name, value in fields.items():
            object.__setattr__(out, name, value)
        return out

    far = (np.array([1e3, -1e3, 1e3]), (0.5, 0.5, 0.5, 0.5))
    truth = {(World, "object_pose"): lambda self: far,
             (World, "object_velocity"): lambda self: (np.full(3, 1e3), np.full(3, 1e3)),
             (World, "contact_force_n"): lambda self, links: 1e9,
             (HandEnv, "object_position_m"): lambda self: far[0],
             (HandEnv, "recent_object_positions_m"): lambda self: [far[0]] * 20,
             (HandEnv, "info"): lambda self: {"object_position_m": far[0], "contact_force_n": {}}}
    original_observe = HandEnv.observe
    reads = []

    def observe_with_garbage(self, *args, **kwargs):
        kept = {"spec": self.spec, "placement": self.placement, "world_spec": self.world.object_spec,
                "recent": self._recent, "seen": {k: getattr(*k) for k in truth}}
        self.spec = self.world.object_spec = garbage_spec(kept["spec"])
        self.placement = dataclasses.replace(kept["placement"], dx_m=1.0, dy_m=-1.0, dz_m=1.0, roll_rad=3.0,
                                             position_m=(1e3, 1e3, 1e3), orientation_xyzw=(0.5, 0.5, 0.5, 0.5))
        self._recent = [far[0]] * 20
        for (owner, name), fake in truth.items():
            setattr(owner, name, fake)
        try:
            assert self.info()["object_position_m"][0] == 1e3 and self.world.object_pose()[0][0] == 1e3
            reads.append(self.time_s)
            return original_observe(self, *args, **kwargs)
        finally:
            for (owner, name), value in kept["seen"].items():
                setattr(owner, name, value)
            self.spec, self.placement, self.world.object_spec = kept["spec"], kept["placement"], kept["world_spec"]
            self._recent = kept["recent"]

    for key in ("tennis_ball", "sponge"):
        with HandEnv() as env:
            plain = _episode(env, key, seed=5, ticks=40)
        monkeypatch.setattr(HandEnv, "observe", observe_with_garbage)
        with HandEnv() as env:
            fooled = _episode(env, key, seed=5, ticks=40)
        monkeypatch.setattr(HandEnv, "observe", original_observe)
        assert len(reads) == 41  # every observation of the episode was read with the garbage in place
        reads.clear()
        # the episode touches the object, so the observations carry the contact the garbage would have changed
        assert max(o.force_n["thumb"] for o in plain) > 0.1 and max(o.force_n["middle"] for o in plain) > 0.1
        _assert_same(plain, fooled)
        assert all(x.object_position_rad == y.object_position_rad or (np.isnan(x.object_position_rad)
                   and np.isnan(y.object_position_rad)) for x, y in zip(plain, fooled))
        assert all(x.pinch_width_m == y.pinch_width_m for x, y in zip(plain, fooled))


def test_same_seed_same_episode_in_a_fresh_and_in_a_reused_env():
    with HandEnv() as fresh:
        a = _episode(fresh, "sponge", 5)
    with HandEnv() as reused:
        _episode(reused, "golf_ball", 2)  # an episode with another object first
        b = _episode(reused, "sponge", 5)
        c = _episode(reused, "sponge", 6)
    _assert_same(a, b)
    assert any(not np.array_equal(x.encoders_deg, y.encoders_deg) for x, y in zip(b, c))  # the seed matters


@pytest.mark.slow
def test_trials_in_a_reused_env_equal_trials_in_fresh_ones_bit_for_bit():
    """The dataset's rows (features, extras, phase ends, placement) and the recorded series of a few trials, each
    in its own new HandEnv, against the same trials one after another in one env."""
    trials = [("tennis_ball", "stabilized", 0), ("sponge", "benchmark", 1)]
    config = TrialConfig()
    fresh = []
    for key, cond, seed in trials:
        with HandEnv(config.env) as env:
            fresh.append(run_trial(key, cond, seed, config=config, record_series=True, env=env))
    with HandEnv(config.env) as env:
        reused = [run_trial(key, cond, seed, config=config, record_series=True, env=env) for key, cond, seed in trials]
    default = [run_trial(key, cond, seed, config=config, record_series=True) for key, cond, seed in trials]
    # deep enough to compare: past the stabilization (whatever the outcome), with a series of every tick
    assert all("squeeze" in r.phase_end_s for r in fresh) and all(len(r.series) > 100 for r in fresh)
    for x, y, z in zip(fresh, reused, default):
        for other in (y, z):
            assert (x.status, x.message, x.features, x.extras, x.phase_end_s, x.placement, x.sim_time_s) == \
                (other.status, other.message, other.features, other.extras, other.phase_end_s, other.placement,
                 other.sim_time_s)
            pd.testing.assert_frame_equal(x.series, other.series)


@pytest.mark.slow
def test_replaying_an_episodes_commands_reproduces_its_physics():
    with HandEnv() as env:
        env.command_log = []
        result = run_trial("golf_ball", "benchmark", 3, env=env)
        log, env.command_log = env.command_log, None
        end = env.object_position_m()
        assert "squeeze" in result.phase_end_s and len(log) > 100
        assert log[0].holding and not log[-1].holding  # the operator let go on the way
        assert not log[0].torque_limits_n_m and log[-1].torque_limits_n_m.keys() == {"ring_little"}  # the wrap's
        env.reset(object_key="golf_ball", seed=3, observe=False)
        env.replay(log)
        np.testing.assert_array_equal(end, env.object_position_m())
        assert env.time_s == result.sim_time_s


def test_push_acts_on_the_object_until_withdrawn():
    """A released object falls at g; pushed down with its weight besides, at 2 g (away from the fingers in
    either case); the push stops with push(None)."""
    heights = {}
    with HandEnv() as env:
        for push in (False, True):
            env.reset(object_key="golf_ball", seed=0, observe=False)
            env.release()
            start = env.object_position_m()
            if push:
                env.push((0.0, 0.0, -env.object_spec.mass_kg * 9.81))
            env.step(n_ticks=5)  # 0.1 s: g t^2 / 2 = 49 mm
            heights[push] = env.object_position_m()[2] - start[2]
            env.push(None)
            v0 = env.info()["object_velocity_m_s"][2]
            env.step()
            heights[push, "after"] = env.info()["object_velocity_m_s"][2] - v0  # one tick of g alone
    assert heights[False] == pytest.approx(-0.049, abs=0.003)
    assert heights[True] == pytest.approx(-0.098, abs=0.005)
    assert heights[True, "after"] == pytest.approx(-9.81 * 0.02, rel=0.05)  # not 2 g: Bullet's linear damping


def test_bad_input_names_what_was_expected():
    with HandEnv() as env:
        with pytest.raises(WorkbenchError, match="unknown object .tenis_ball."):
            env.reset(object_key="tenis_ball", seed=0)
        env.reset(object_key="tennis_ball", seed=0, observe=False)
        with pytest.raises(ConfigError, match="unknown motor 'thumb'; known: adduction"):
            env.step({"thumb": 0.1})
        with pytest.raises(ConfigError, match="unknown fingertip"):
            env.observe(("pinky",))
        with pytest.raises(ConfigError, match="seed"):
            env.reset(object_key="tennis_ball", seed=-1)


@pytest.mark.parametrize("key", load_catalog().keys[:3])
def test_every_observation_is_finite(key):
    with HandEnv() as env:
        for obs in _episode(env, key, 0, ticks=10):
            assert np.isfinite(obs.time_s) and np.isfinite(obs.object_position_rad)
            assert all(np.all(np.isfinite(v)) for v in obs.taxels_counts.values())
            assert np.all(np.isfinite(obs.encoders_deg)) and np.all(np.isfinite(obs.contact_m))


def _cp(on_fingertip, normal):
    """A closest point as pybullet.getClosestPoints returns it: [6] on the fingertip, [7] its normal."""
    return (0, 0, 0, 0, 0, (0.0, 0.0, 0.0), tuple(on_fingertip), tuple(normal), 0.0)


def test_a_pinch_is_antipodal_when_the_touch_line_lies_in_both_friction_cones():
    from workbench.sim.env import pinch_is_antipodal

    # opposed flat faces, touches facing each other: holds at any friction
    faces = (_cp((-0.03, 0, 0), (1, 0, 0)), _cp((0.03, 0, 0), (-1, 0, 0)))
    assert pinch_is_antipodal(faces, 0.1)
    # on a sphere's shoulders, normals tilted 45 deg up: held only if atan(mu) >= 45 deg
    s = np.sqrt(0.5)
    shoulders = (_cp((-0.02, 0, 0.02), (s, 0, -s)), _cp((0.02, 0, 0.02), (-s, 0, -s)))
    assert not pinch_is_antipodal(shoulders, 0.8)  # 38.7 deg cone
    assert pinch_is_antipodal(shoulders, 1.05)  # 46.4 deg cone
    # opposed faces, but the touches 20 mm apart along them across a 35 mm box: the line tilts 29.7 deg
    offset = (_cp((-0.0175, 0, 0.0), (1, 0, 0)), _cp((0.0175, 0, 0.02), (-1, 0, 0)))
    assert not pinch_is_antipodal(offset, 0.5)  # 26.6 deg
    assert pinch_is_antipodal(offset, 0.6)  # 31.0 deg
    # a fingertip on the object's top face pushes down, not across
    top = (_cp((-0.03, 0, 0), (0, 0, -1)), _cp((0.03, 0, 0), (-1, 0, 0)))
    assert not pinch_is_antipodal(top, 0.9)
    assert not pinch_is_antipodal((_cp((0, 0, 0), (1, 0, 0)), _cp((0, 0, 0), (-1, 0, 0))), 1.0)


def test_a_pinch_on_the_cones_edge_holds_no_load_but_not_the_objects_weight():
    import math

    from workbench.sim.env import pinch_is_antipodal

    def across(tilt_deg, width=0.073):  # opposed faces (normals along x), the touches offset sideways (y)
        dy = width * math.tan(math.radians(tilt_deg))
        return (_cp((-width / 2, -dy / 2, 0), (1, 0, 0)), _cp((width / 2, dy / 2, 0), (-1, 0, 0)))

    # the gelatin box: mu 0.3 (cone 16.7 deg), 0.95 N, 4 N grip. At 15.5 deg each fingertip's tangential load is
    # 4 sin(15.5) = 1.07 N across and 0.48 N up: 1.17 N > 0.3 x 4 cos(15.5) = 1.16 N, so it slides once let go
    assert pinch_is_antipodal(across(15.5), 0.3)
    assert not pinch_is_antipodal(across(15.5), 0.3, grip_n=4.0, weight_n=0.95)
    assert pinch_is_antipodal(across(10.0), 0.3, grip_n=4.0, weight_n=0.95)  # 0.83 N against 1.18 N
    # squared faces: the weight alone must fit the cone, 0.48 N <= 1.2 N at 4 N, not at 1 N
    assert pinch_is_antipodal(across(0.0), 0.3, grip_n=4.0, weight_n=0.95)
    assert not pinch_is_antipodal(across(0.0), 0.3, grip_n=1.0, weight_n=0.95)
    # no weight: the condition is Nguyen's, whatever the grip
    assert pinch_is_antipodal(across(16.0), 0.3, grip_n=4.0, weight_n=0.0)


def test_the_penetration_of_a_pressed_fingertip_balances_the_densified_contact_spring():
    from workbench.sim.world import SoftnessConfig

    cfg = SoftnessConfig()
    assert cfg.penetration_m(4.0, 2.0e5, 0.07) == 4.0 / 2.0e5  # rigid: the linear spring
    assert cfg.penetration_m(0.0, 600.0, 0.072) == 0.0
    depth = cfg.penetration_m(4.0, 600.0, 0.072)  # the sponge at the 4 N grip
    delta_d = cfg.densification_strain * 0.072 / 2
    assert 600.0 * (1 + (depth / delta_d) ** 2) * depth == pytest.approx(4.0, rel=1e-9)
    assert cfg.stiffness_n_per_m(depth, 600.0, 0.072) == 600.0 * (1 + (depth / delta_d) ** 2)  # the world's law
    assert cfg.stiffness_n_per_m(-0.001, 600.0, 0.072) == 600.0  # apart: the catalog's spring
    assert 0.004 < depth < 4.0 / 600.0  # densified: shallower than the linear spring's 6.7 mm


@pytest.mark.slow
def test_a_physics_step_at_which_the_explicit_tendons_diverge_fails_the_trial_and_names_the_joint():
    """The tendon springs and the motors' back-EMF are explicit torques, stable for the default hand at 2 ms,
    divergent at 2.1 ms; there the ring and little joints flip between PyBullet's +-100 rad/s clamps at every step
    while the object may still look held (58 of 400 such trials were recorded ok at 2.5 ms before this check).
    The step stops them with a reason instead of recording that trial as a grasp."""
    import re
    from dataclasses import replace

    from workbench.sim.env import HAND_OSCILLATION_RAD_S, PhysicsDiverged

    cfg = TrialConfig()
    wide = replace(cfg, world=replace(cfg.world, physics=replace(cfg.world.physics, time_step_s=0.0025)))
    r = run_trial("golf_ball", "benchmark", 0, config=wide)
    assert r.status == "physics_error", r.message
    m = re.search(r"hand joint (\w+) reversing at (\d+) rad/s .* at this 2.5 ms step", r.message)
    assert m, r.message
    assert int(m.group(2)) > HAND_OSCILLATION_RAD_S
    # the gym-facing call raises the same error
    with HandEnv(wide.env) as env:
        env.reset(object_key="golf_ball", seed=0, observe=False)
        with pytest.raises(PhysicsDiverged, match="hand joint"):
            env.step({"thumb_proximal": 0.12, "middle_proximal": 0.12}, n_ticks=100)
    # at the default step the same trial is held
    ok = run_trial("golf_ball", "benchmark", 0)
    assert ok.status == "ok", ok.message


def test_the_fingertip_reach_bounds_how_far_the_proximal_joint_moves_the_fingertip():
    # the presentation search steps over grid angles on this bound: it must hold at every distal angle. The
    # fingertip is two capsules; each point of one lies within its radius of its axis segment, so the farthest of
    # the segments' ends from the proximal axis, plus the radius, is the shapes' farthest point
    from workbench.core.bullet import pybullet as p

    with HandEnv() as env:
        env.reset(object_key="golf_ball", seed=0, observe=False)
        hand, c = env.world.hand, env.world.client
        for f in PINCH_FINGERS:
            reach = hand.fingertip_reach_m(f)
            joint, tip = hand.joint_index[f"{f}_1"], hand.fingertip_links[f]
            shapes = p.getCollisionShapeData(hand.body, tip, physicsClientId=c)
            assert {s[2] for s in shapes} == {p.GEOM_CAPSULE}
            farthest = 0.0
            for distal in np.linspace(*hand.motor_limits[f"{f}_distal"], 7):
                hand.reset({f"{f}_distal": float(distal), f"{f}_proximal": 0.3})
                state = p.getLinkState(hand.body, joint, computeForwardKinematics=True, physicsClientId=c)
                origin = np.array(state[4])
                axis = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)[:, 2]  # flexion about local z
                com = p.getLinkState(hand.body, tip, computeForwardKinematics=True, physicsClientId=c)
                for shape in shapes:
                    length, radius = shape[3][0], shape[3][1]
                    for end in (-0.5 * length, 0.5 * length):
                        # the shape's frame is given in the link's inertial frame; a capsule lies along its z
                        frame = p.multiplyTransforms(com[0], com[1], shape[5], shape[6])
                        point = p.multiplyTransforms(*frame, (0.0, 0.0, end), (0.0, 0.0, 0.0, 1.0))[0]
                        r = np.array(point) - origin
                        farthest = max(farthest, float(np.linalg.norm(r - (r @ axis) * axis)) + radius)
            # tight for the straight finger (up to PyBullet's float rounding, far below PREVIEW_SPARE_M); a bound
            # much looser than the shapes would step over few angles
            assert farthest <= reach + 1e-7 and reach < farthest + 0.02, (f, farthest, reach)


@pytest.mark.slow
@pytest.mark.parametrize("key", ["tennis_ball", "tomato_soup_can", "sponge", "gelatin_box"])
def test_the_presentation_search_stepping_over_angles_finds_what_the_step_by_step_scan_finds(key, monkeypatch):
    import math

    from workbench.sim.hand import Hand

    def presentations() -> list:
        out = []
        with HandEnv() as env:
            for seed in range(4):
                _, info = env.reset(object_key=key, seed=seed, observe=False)
                out.append((info["presented_pose"], info["presentation_move_m"], info["presentation_antipodal"]))
        return out

    fast = presentations()
    monkeypatch.setattr(Hand, "fingertip_reach_m", lambda self, finger: math.inf)  # no angle stepped over
    assert repr(presentations()) == repr(fast)


def test_the_env_config_holds_what_the_environment_needs_of_a_trials_settings():
    """`TrialConfig.env` carries the world, the operator, the control period, the operator's grip margin and the
    presentation's grips; the defaults agree, so `HandEnv()` is a default trial's environment."""
    from dataclasses import replace

    from workbench.protocol.config import ProtocolConfig
    from workbench.sim.env import EnvConfig

    assert TrialConfig().env == EnvConfig()
    protocol = ProtocolConfig(control_period_s=0.01, operator_grip_n=2.0, grip_init_n=3.5, grip_squeeze_n=7.0)
    config = replace(TrialConfig(), protocol=protocol)
    env = config.env
    assert (env.world, env.operator, env.catalog) == (config.world, config.operator, config.catalog)
    assert (env.control_period_s, env.operator_grip_n, env.grip_init_n, env.grip_squeeze_n) == (0.01, 2.0, 3.5, 7.0)
    with pytest.raises(ConfigError, match="control_period_s"):
        EnvConfig(control_period_s=0.0)
    with pytest.raises(ConfigError, match="operator_grip_n"):
        EnvConfig(operator_grip_n=-1.0)


def test_a_hand_env_takes_an_env_config_or_a_trials_settings_and_the_protocol_checks_they_agree():
    from workbench.protocol.trial import ScriptedProtocol
    from workbench.sim.env import EnvConfig

    config = TrialConfig()
    with HandEnv(config) as env:  # duck typing: its `env`
        assert env.config == config.env and env.source_config is config
        ScriptedProtocol(env, "benchmark")  # the protocol takes the settings the env was built from
    with HandEnv(EnvConfig(control_period_s=0.01)) as env:
        assert env.substeps == 5
        with pytest.raises(ConfigError, match="another EnvConfig"):
            ScriptedProtocol(env, "benchmark")  # the default trial's settings do not fit this env
    with pytest.raises(ConfigError, match="expected an EnvConfig"):
        HandEnv(object())


def test_an_episodes_streams_are_the_children_of_its_seeds_sequence_in_order():
    """`HandEnv.reset(seed=s)` draws the placement from child 0 of SeedSequence(s).spawn(12), each fingertip's
    sensing from 1-5, the encoders from 6 and each fingertip's viewing from 7-11."""
    from workbench.core.seeds import episode_streams

    streams = episode_streams(12345)
    got = [streams.placement, *streams.sensing, streams.encoders, *streams.viewing]
    expected = [np.random.default_rng(s) for s in np.random.SeedSequence(12345).spawn(12)]
    assert len(got) == 12
    for a, b in zip(got, expected):
        np.testing.assert_array_equal(a.random(4), b.random(4))
