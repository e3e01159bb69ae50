"""The gymnasium adapter: registered, passes gymnasium's environment checker, seeded episodes repeat bit for bit,
the pinch reward and the object option work."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from workbench.core.errors import ConfigError  # noqa: E402
from workbench.sim.gym import ENV_ID, OBSERVATION_LAYOUT, HandGymEnv  # noqa: E402
from workbench.sim.hand import MOTORS  # noqa: E402


def test_passes_gymnasiums_environment_checker():
    env = gym.make(ENV_ID)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        assert env.observation_space.shape == (sum(n for _, n in OBSERVATION_LAYOUT),)
        assert env.action_space.shape == (len(MOTORS),)
    finally:
        env.close()


def test_same_seed_same_episode_and_the_object_option():
    env = HandGymEnv(max_ticks=15)
    try:
        def episode(seed, key):
            obs, info = env.reset(seed=seed, options={"object": key})
            rng = np.random.default_rng(0)
            out = [obs]
            for _ in range(15):
                obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 9).astype(np.float32))
                out.append(obs)
            return np.array(out), truncated

        a, truncated = episode(4, "sponge")
        b, _ = episode(4, "sponge")
        c, _ = episode(4, "golf_ball")
        np.testing.assert_array_equal(a, b)
        assert truncated  # after max_ticks
        assert not np.array_equal(a, c)
        with pytest.raises(ConfigError, match="unknown reset option"):
            env.reset(seed=0, options={"objet": "sponge"})
        with pytest.raises(ConfigError, match="expected 9 finite motor commands"):
            env.step(np.zeros(3))
    finally:
        env.close()


def test_a_closing_pinch_is_rewarded_once_the_operator_lets_go():
    """Closing thumb and middle at the approach duty: both fingertips press, the operator lets go, the pinch
    holds the ball (reward 1 per tick), and a pinch opened again drops it (terminated)."""
    env = HandGymEnv(object_key="tennis_ball", max_ticks=200)
    try:
        env.reset(seed=2)
        from workbench.sim.env import OPEN_POSE

        close = env.action_of({**OPEN_POSE, "thumb_proximal": 0.12, "middle_proximal": 0.12, "index_proximal": 0.0})
        rewards, held = [], []
        for _ in range(80):
            _, reward, terminated, _, info = env.step(close)
            rewards.append(reward)
            held.append(info["operator_holding"])
            assert not terminated
        assert held[0] and not held[-1]
        assert all(r == 1.0 for r in rewards[-30:]) and rewards[0] == 0.0
        open_ = env.action_of({**OPEN_POSE, "thumb_proximal": -0.5, "middle_proximal": -0.5,
                               "index_proximal": 0.0})
        for _ in range(100):
            _, reward, terminated, _, info = env.step(open_)
            if terminated:
                break
        assert terminated and reward == 0.0
    finally:
        env.close()


def test_registered_at_its_entry_point_with_the_pinch_task_of_a_trials_settings():
    from workbench.protocol.config import ProtocolConfig, TrialConfig
    from workbench.sim.pinch_task import PinchTaskConfig

    assert gym.spec(ENV_ID).entry_point == "workbench.sim.gym:HandGymEnv"
    assert TrialConfig().pinch_task == PinchTaskConfig()  # the defaults agree
    config = TrialConfig(protocol=ProtocolConfig(contact_threshold_n=0.2, release_after_s=0.5))
    env = HandGymEnv(config=config, max_ticks=5)
    try:
        assert env.task == PinchTaskConfig(contact_threshold_n=0.2, release_after_s=0.5)
        assert env.env.config == config.env
    finally:
        env.close()
