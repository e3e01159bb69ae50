"""A gymnasium adapter of `workbench.sim.env.HandEnv` (the optional extra `gym`: `pip install -e .[gym]`).

    import gymnasium as gym
    import workbench.sim.gym  # registers ENV_ID
    env = gym.make("workbench/iCubHandPinch-v0")
    obs, info = env.reset(seed=3, options={"object": "tennis_ball"})
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

(`gym.make("workbench.sim.gym:workbench/iCubHandPinch-v0")` imports the module itself.)

Action: the 9 motors (`hand.MOTORS` order), shape (9,), each in [-1, 1]: the 3 proximal motors' PWM duty
cycles, and the 6 others' motor angles mapped linearly onto their ranges (-1 the lower limit, 1 the upper;
`HandGymEnv.action_of` turns angles into actions). One step is one 20 ms control tick.

Observation, shape (92,): what the robot senses, in `OBSERVATION_LAYOUT` order: the 5 fingertips' 12 taxels
(counts 0..255; thumb, index, middle, ring, little), their 5 force estimates (N), the 15 encoders (deg), the 9
motors' angles (rad), the time (s), and what the robot computes from these alone: the object position alpha_o
(rad) and the contact points' distance d (m). Ground truth (object pose and speed, contact forces) is in `info` only.

The episode: the operator presents the object (as in the protocol: `HandEnv.reset`) and lets go
`PinchTaskConfig.release_after_s` after both the thumb's and the middle's force estimates first exceed the contact
threshold (what an operator sees: the fingers closed on it). Reward: 1 for every tick with both the thumb and the
middle finger pressing above the contact threshold after the operator let go (the object held in a pinch),
else 0. Terminated: the object fell more than `drop_distance_m` below where it was presented (ground truth), or
the physics diverged. Truncated: after `max_ticks` ticks. Nothing is drawn here: viewers belong in `web/`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from workbench.core.errors import ConfigError
from workbench.sim.env import FINGERTIP_ORDER, EnvConfig, HandEnv, PhysicsDiverged
from workbench.sim.hand import ENCODER_CHANNELS, MOTORS, VOLTAGE_MOTORS
from workbench.sim.pinch_task import PinchTaskConfig
from workbench.sim.tactile import MAX_COUNTS, N_TAXELS, calibration_counts_per_n

ENV_ID = "workbench/iCubHandPinch-v0"
#: (name, size) of the observation's parts, in order.
OBSERVATION_LAYOUT: tuple[tuple[str, int], ...] = (
    ("taxels_counts", len(FINGERTIP_ORDER) * N_TAXELS), ("force_n", len(FINGERTIP_ORDER)),
    ("encoders_deg", len(ENCODER_CHANNELS)), ("motor_positions_rad", len(MOTORS)), ("time_s", 1),
    ("object_position_rad", 1), ("pinch_width_m", 1),
)


class HandGymEnv(gym.Env):
    """`HandEnv` behind gymnasium's `Env` interface.

    Args:
        object_key: the object presented when `reset` gets no `options={"object": KEY}`.
        config: the environment's settings (`EnvConfig`; default: the defaults), or a trial's settings
            (`workbench.protocol.config.TrialConfig`, by duck typing as `HandEnv` takes them).
        max_ticks: ticks before the episode is truncated (default 300: 6 s, a trial's length).
        task: the pinch task's thresholds; default: the `pinch_task` of a trial's settings given as `config`,
            else `PinchTaskConfig()`.
    """

    metadata = {"render_modes": []}

    def __init__(self, object_key: str = "tennis_ball", config: EnvConfig | None = None, max_ticks: int = 300, *,
                 task: PinchTaskConfig | None = None):
        if not (isinstance(max_ticks, int) and max_ticks >= 1):
            raise ConfigError.out_of_range("max_ticks", max_ticks, "an integer >= 1")
        if task is None:
            task = getattr(config, "pinch_task", None) or PinchTaskConfig()
        if not isinstance(task, PinchTaskConfig):
            raise ConfigError(f"HandGymEnv: task of type {type(task).__name__}; expected a PinchTaskConfig")
        self.task = task
        self.env = HandEnv(config)
        self.object_key = object_key
        self.max_ticks = max_ticks
        hand = self.env.hand
        limits = hand.motor_limits
        self._low = np.array([-1.0 if m in VOLTAGE_MOTORS else limits[m][0] for m in MOTORS])
        self._high = np.array([1.0 if m in VOLTAGE_MOTORS else limits[m][1] for m in MOTORS])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(len(MOTORS),), dtype=np.float32)
        n_taxels = len(FINGERTIP_ORDER) * N_TAXELS
        # bounds with margins: a joint pressed past its limit (soft limits) reads a little beyond it
        enc_lo = [np.degrees(hand.joint_lower[c]) - 10.0 for c in ENCODER_CHANNELS]
        enc_hi = [np.degrees(hand.joint_upper[c]) + 10.0 for c in ENCODER_CHANNELS]
        # ||sum_i s_i n_i|| <= sum_i s_i <= 12 * 255 counts
        force_max = N_TAXELS * MAX_COUNTS / calibration_counts_per_n(self.env.tactile_config)
        t_max = (max_ticks + 1) * self.env.dt_ctrl_s
        obs_low = np.concatenate([np.zeros(n_taxels + len(FINGERTIP_ORDER)), enc_lo, self._low - 0.2,
                                  [0.0, 0.0, 0.0]])
        obs_high = np.concatenate([np.full(n_taxels, MAX_COUNTS), np.full(len(FINGERTIP_ORDER), force_max), enc_hi,
                                   self._high + 0.2, [t_max, np.pi, 0.5]])  # d: at most the hand's span
        self.observation_space = spaces.Box(obs_low.astype(np.float32), obs_high.astype(np.float32),
                                            dtype=np.float32)
        self._ticks = 0
        self._touched_s: float | None = None
        self._start_z = 0.0

    def action_of(self, commands: dict[str, float]) -> np.ndarray:
        """The action (9,) for motor commands of all 9 motors (duty cycles; angles in rad)."""
        missing = [m for m in MOTORS if m not in commands]
        if missing:
            raise ConfigError(f"commands for {', '.join(missing)} missing; expected all of {', '.join(MOTORS)}")
        value = np.array([commands[m] for m in MOTORS], dtype=float)
        return np.clip(2.0 * (value - self._low) / (self._high - self._low) - 1.0, -1.0, 1.0).astype(np.float32)

    def commands_of(self, action: np.ndarray) -> dict[str, float]:
        """The motor commands (duty cycles; angles in rad) of an action (9,) in [-1, 1]."""
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        value = self._low + (a + 1.0) / 2.0 * (self._high - self._low)
        return dict(zip(MOTORS, value.tolist()))

    @staticmethod
    def part(observation: np.ndarray, name: str) -> np.ndarray:
        """One part of a flat observation by its `OBSERVATION_LAYOUT` name (e.g. "force_n": shape (5,))."""
        start = 0
        for part_name, n in OBSERVATION_LAYOUT:
            if part_name == name:
                return observation[start:start + n]
            start += n
        raise ConfigError(f"unknown observation part {name!r}; known: "
                          f"{', '.join(n for n, _ in OBSERVATION_LAYOUT)}")

    @staticmethod
    def vector(obs) -> np.ndarray:
        """An `env.Observation` (all five fingertips read) as the flat observation (92,), float32."""
        return np.concatenate([
            np.concatenate([obs.taxels_counts[f] for f in FINGERTIP_ORDER]),
            [obs.force_n[f] for f in FINGERTIP_ORDER], obs.encoders_deg, obs.motor_positions_rad, [obs.time_s],
            [obs.object_position_rad, obs.pinch_width_m],
        ]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Present an object: `options={"object": KEY}` (default: the constructor's); `seed` seeds the placement
        and the sensors (None: drawn from the env's generator, itself seeded by the first seeded reset)."""
        super().reset(seed=seed)
        options = dict(options or {})
        key = options.pop("object", self.object_key)
        if options:
            raise ConfigError(f"unknown reset option(s) {', '.join(map(repr, options))}; expected 'object'")
        trial_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        obs, info = self.env.reset(object_key=key, seed=trial_seed)
        self._ticks, self._touched_s = 0, None
        self._start_z = float(info["object_position_m"][2])
        info = self._gym_info(info)
        info["seed"] = trial_seed
        return self.vector(obs), info

    def step(self, action):
        action = np.asarray(action, dtype=float)
        if action.shape != (len(MOTORS),) or not np.all(np.isfinite(action)):
            raise ConfigError(f"action of shape {action.shape}: expected {len(MOTORS)} finite motor commands "
                              f"({', '.join(MOTORS)})")
        env, pc = self.env, self.task
        try:
            env.step(self.commands_of(action))
        except PhysicsDiverged as exc:
            obs = env.observe()
            info = self._gym_info(env.info())
            info["failure"] = str(exc)
            return self.vector(obs), 0.0, True, False, info
        self._ticks += 1
        obs = env.observe()
        pinched = all(obs.force_n[f] > pc.contact_threshold_n for f in ("thumb", "middle"))
        if pinched and self._touched_s is None:
            self._touched_s = obs.time_s
        if env.holding and self._touched_s is not None and obs.time_s - self._touched_s >= pc.release_after_s:
            env.release()
        info = self._gym_info(env.info())
        fell = bool(info["object_position_m"][2] < self._start_z - pc.drop_distance_m)
        reward = 1.0 if pinched and not env.holding else 0.0
        return self.vector(obs), reward, fell, self._ticks >= self.max_ticks, info

    def _gym_info(self, info: dict) -> dict:
        out = dict(info)
        out["operator_holding"] = self.env.holding
        return out

    def close(self) -> None:
        self.env.close()


gym.register(id=ENV_ID, entry_point="workbench.sim.gym:HandGymEnv")
