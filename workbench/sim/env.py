"""The hand as a public, steppable environment: the robot's senses out, its 9 motors' commands in.

    env = HandEnv()
    obs, info = env.reset(object_key="tennis_ball", seed=3)   # the operator presents the object
    env.step({"thumb_proximal": 0.12, "middle_proximal": 0.12}, n_ticks=5)
    obs = env.observe()                                         # taxels, force estimates, encoders, motors, time
    env.close()

One control tick is `EnvConfig.control_period_s` (20 ms, the iCub's controller period); the physics steps at
`PhysicsConfig.time_step_s` (2 ms) in between. `reset` draws the operator's placement and every sensor's noise
from streams spawned from its seed (`workbench.core.seeds.episode_streams`), so the same seed and the same commands
give a bit-identical episode, in a fresh environment or in one reused across episodes (one PyBullet client per
HandEnv, emptied and rebuilt at each reset). The observation holds only what the robot senses; ground truth (the
object's pose and speed, the solver's contact forces) is apart, in `info()`. The operator's presentation (its
distribution and its search) is `workbench.sim.presentation`. The paper's exploratory protocol is a scripted
policy over this class (`workbench.protocol.trial`); `workbench.sim.gym` wraps it for gymnasium.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
from workbench.core.bullet import pybullet as p

from workbench.core.errors import ConfigError, SimulationError
from workbench.core.seeds import check_seed, episode_streams
from workbench.objects.catalog import catalog_file, open_catalog
from workbench.sim import presentation, tactile
from workbench.sim.hand import MOTORS, VOLTAGE_MOTORS
from workbench.sim.object_position import object_position_rad
from workbench.sim.observation import Frame, Observation
# the operator's presentation: what `reset` draws and searches with (re-exported: callers import them from here)
from workbench.sim.presentation import (ANTIPODAL, CARRIES_WEIGHT, FITS, HANG_M, NO_FIT, OPEN_POSE, PINCH_FINGERS,
                                        PREVIEW_COARSE_STEP_RAD, PREVIEW_GAP_RANGE_M, PREVIEW_SPARE_M,
                                        PREVIEW_STEP_RAD, OperatorConfig, Placement, draw_placement,
                                        level_orientation, pinch_is_antipodal, square_orientation)
from workbench.sim.tactile import PAD_POINT_TAXEL_M
from workbench.sim.world import HAND_BASE_ORIENTATION_XYZW, HAND_BASE_POSITION_M, World, WorldConfig

__all__ = ["ANTIPODAL", "CARRIES_WEIGHT", "FINGERTIP_ORDER", "FITS", "HAND_OSCILLATION_RAD_S", "HANG_M", "NO_FIT",
           "OPEN_POSE", "PAD_POINT_TAXEL_M", "PINCH_FINGERS", "PREVIEW_COARSE_STEP_RAD", "PREVIEW_GAP_RANGE_M",
           "PREVIEW_SPARE_M", "PREVIEW_STEP_RAD", "RECENT_TICKS", "CommandRecord", "EnvConfig", "Frame", "HandEnv",
           "Observation", "PhysicsDiverged", "pinch_is_antipodal"]

FINGERTIP_ORDER = ("thumb", "index", "middle", "ring", "little")
#: The pad point in the fingertip link's frame (m), computed once as `_contact_point` computed it at every read
_PAD_POINT_LINK_M = tactile.TAXEL_TO_LINK @ PAD_POINT_TAXEL_M
#: Ground-truth object positions kept for `info()["recent_object_positions_m"]` (control ticks).
RECENT_TICKS = 20


@dataclass(frozen=True)
class EnvConfig:
    """What the environment needs: the scene, the operator, the control period, and the grips the operator's
    presentation is judged at. The defaults are a default trial's (`workbench.protocol.config.TrialConfig.env`
    builds the one of a trial's settings).

    Attributes:
        world: the scene: physics, foam softness, the hand, the tactile sensors.
        operator: how the operator places the object.
        control_period_s: one control tick (s), rounded to whole physics steps (`HandEnv.dt_ctrl_s`).
        operator_grip_n: the operator's hand holds the object with at most its weight plus this force (N).
        grip_init_n: the grip each fingertip presses with once the operator has let go (N, the protocol's
            stabilization grip): the presentation search wants a pinch that carries the object's weight at it.
        grip_squeeze_n: the strongest grip the fingertips will press with (N, the protocol's squeeze): the search
            previews the fingertips pressed as deep.
        catalog: a user catalog folder or its catalog.json, extending the built-in objects (stored as the absolute
            path of the file); unset: the built-in objects only.
    """

    world: WorldConfig = field(default_factory=WorldConfig)
    operator: OperatorConfig = field(default_factory=OperatorConfig)
    control_period_s: float = 0.02
    operator_grip_n: float = 3.0
    grip_init_n: float = 4.0
    grip_squeeze_n: float = 6.0
    catalog: str | None = None

    def __post_init__(self) -> None:
        for name in ("control_period_s", "grip_init_n", "grip_squeeze_n"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError.out_of_range(name, v, "a finite value > 0")
        if not (isinstance(self.operator_grip_n, (int, float)) and math.isfinite(self.operator_grip_n)
                and self.operator_grip_n >= 0):
            raise ConfigError.out_of_range("operator_grip_n", self.operator_grip_n, "a finite value >= 0 (N)")
        if self.catalog is not None:
            if not (isinstance(self.catalog, str) and self.catalog.strip()):
                raise ConfigError.out_of_range("catalog", self.catalog, "a path (a non-empty string) or None")
            # the absolute file, so that worker processes find the same one
            object.__setattr__(self, "catalog", str(catalog_file(self.catalog)))


@dataclass(frozen=True)
class CommandRecord:
    """One control tick's latched commands, as `HandEnv.step` applied them (`HandEnv.command_log`).

    Attributes:
        commands: motor -> duty cycle (voltage motors) or angle (rad).
        holding: the operator still held the object.
        push_n: the perturbation force (N, world), or None.
        torque_limits_n_m: tendon-coupled motor -> its torque bound (N m, `HandEnv.limit_torque`); absent: none.
    """

    commands: Mapping[str, float]
    holding: bool
    push_n: tuple[float, float, float] | None
    torque_limits_n_m: Mapping[str, float] = field(default_factory=dict)


class PhysicsDiverged(SimulationError):
    """During `HandEnv.step`, the object's state became non-finite or faster than 10 m/s, or a motor- or
    tendon-driven joint oscillated at the physics step's own period (HAND_OSCILLATION_RAD_S)."""


#: A motor- or tendon-driven joint whose speed reverses at two physics steps in a row, each time above this
#: (rad/s), is the explicit torques diverging (`Hand.step_oscillation`; at a 2.2 ms step such a flip grows by 1.27
#: per step to PyBullet's 100 rad/s clamp). At the default 2 ms step: the motors' no-load speed is 6 rad/s, the
#: fastest driven joint in 60 trials of the protocol (each object, both conditions, sampled per tick) ran at
#: 3.6 rad/s, and random gym policies' target jumps (72 seeds x 3 objects x 100 ticks) reversed a joint at every
#: step at most at 24.6 rad/s, decaying (docs/scripts/joint_speeds.py as of commit dbd7cb9; docs/env.md, "The physics step").
HAND_OSCILLATION_RAD_S = 50.0


class HandEnv:
    """The simulated iCub hand and one presented object, stepped at the control period.

    Args:
        config: what the environment needs (`EnvConfig`; default: the defaults). A richer settings object whose
            `env` attribute is an EnvConfig is taken too, by duck typing (the protocol's
            `workbench.protocol.config.TrialConfig`, so that `HandEnv(trial_config)` keeps working): the
            environment uses its `env`, and keeps the object itself as `source_config`.
        gui: open PyBullet's own window (needs a display).

    Attributes:
        config: the `EnvConfig` in use.
        source_config: what the constructor was given: that EnvConfig, or the settings object it came from.

    Commands (`step`, `command`): a mapping motor -> value; the 3 proximal motors (`hand.VOLTAGE_MOTORS`) take a
    PWM duty cycle in [-1, 1], the 6 others a motor angle (rad, clipped to its range). Commands are latched: a
    motor left out keeps its last command.
    """

    def __init__(self, config: EnvConfig | None = None, *, gui: bool = False):
        source = EnvConfig() if config is None else config
        if not isinstance(source, EnvConfig):
            config = getattr(source, "env", None)
            if not isinstance(config, EnvConfig):
                raise ConfigError(f"HandEnv: config of type {type(source).__name__}; expected an EnvConfig, or "
                                  "settings whose `env` is one (a TrialConfig)")
        else:
            config = source
        self.config: EnvConfig = config
        self.source_config = source
        self.world = World(config.world, gui=gui)
        self.tactile_config = config.world.tactile
        dt = config.world.physics.time_step_s
        self.substeps = max(1, int(round(config.control_period_s / dt)))
        self.dt_ctrl_s = self.substeps * dt
        self.seed: int | None = None
        self.spec = None
        self.presentation_antipodal = False
        self.placement: Placement | None = None
        self._recent: list[np.ndarray] = []
        self._episodes = 0
        self._push = None
        #: when a list, `step` appends each tick's latched commands to it (`CommandRecord`): the bench replays
        #: them to time the bare stepping of an episode
        self.command_log: list[CommandRecord] | None = None

    # -- episode ---------------------------------------------------------------------------------------------
    @property
    def hand(self):
        """The `hand.Hand` (its configuration, limits, link indices); commands go through `step`/`command`."""
        return self.world.hand

    @property
    def time_s(self) -> float:
        return self.world.time_s

    @property
    def object_spec(self):
        return self.spec

    def reset(self, *, object_key: str, seed: int, observe: bool = True) -> tuple[Observation | None, dict]:
        """Open the hand and have the operator present an object, as in the protocol's first two phases.

        The hand opens (`OPEN_POSE`, one physics step); the operator draws a placement from the seed's
        placement stream (`presentation.draw_placement`), moves it clear of every link but the two fingertips
        (`presentation.clear_of_hand`) and holds it there with a hand of limited strength; one physics step.

        Args:
            object_key: catalog key (built-in objects, and the config's user catalog).
            seed: seeds the placement and every sensor's noise.
            observe: return the first observation (all five fingertips); False: None, and no sensor draws yet,
                for a policy that reads the fingertips it needs itself (the scripted protocol).

        Returns:
            (observation or None, info): the first observation and `info()` plus "placement" (the drawn
            `presentation.Placement`), "presented_pose" (position (3,) m, orientation xyzw: where the operator holds
            it), "presentation_move_m" (how far from the drawn pose), "presentation_antipodal" (whether its pinch
            is antipodal, `pinch_is_antipodal`) and "opened_s" (the time the hand was open).

        Raises:
            ConfigError: unknown object or bad seed.
        """
        seed = check_seed(seed)
        spec = open_catalog(self.config.catalog)[object_key]
        if self._episodes:
            self.world.reset()  # the same client, emptied and rebuilt as a fresh one is
        self._episodes += 1
        self.seed, self.spec = seed, spec
        # one seed, independent streams: the placement, each fingertip's sensing, the encoders, each fingertip's
        # reads for a recording or a viewer (so that watching an episode never changes its draws)
        streams = episode_streams(seed)
        self.rng = streams.placement
        self.noise_rng = dict(zip(FINGERTIP_ORDER, streams.sensing))
        self.encoder_rng = streams.encoders
        self.view_noise_rng = dict(zip(FINGERTIP_ORDER, streams.viewing))
        self._recent = []
        self._push = None
        w, hand = self.world, self.world.hand
        hand.reset(OPEN_POSE)
        w.step(1)
        opened = w.time_s
        thumb_pad, middle_pad = self.pad_points()
        # the informed operator pinches along the catalog's pinch axis (local x); the uninformed one along the
        # principal axis a pinch takes first (`presentation.principal_pinch_axis`), the object turned to put it
        # where local x would be
        axis = 0 if self.config.operator.informed else presentation.principal_pinch_axis(spec)
        width_m = spec.grasp_width_m if axis == 0 else presentation.object_extents_m(spec)[axis]
        closed = self.closed_pads(width_m)
        self.placement = draw_placement(self.rng, thumb_pad_m=thumb_pad, middle_pad_m=middle_pad,
                                        grasp_width_m=width_m, config=self.config.operator,
                                        pinch_centre_m=(closed[0] + closed[1]) / 2.0)
        drawn_xyzw = presentation.pinch_on_axis(self.placement.orientation_xyzw, axis)
        w.add_object(spec, position_m=self.placement.position_m, orientation_xyzw=drawn_xyzw)
        held, move = self.clear_of_hand(
            np.array(self.placement.position_m), drawn_xyzw,
            level_xyzw=presentation.pinch_on_axis(level_orientation(self.placement, thumb_pad, middle_pad), axis),
            square_xyzw=presentation.pinch_on_axis(square_orientation(*closed), axis))
        w.hold_object(*held, max_force_n=spec.mass_kg * self.config.world.physics.gravity_m_s2
                      + self.config.operator_grip_n)
        w.step(1)
        info = self.info()
        info.update({"placement": self.placement, "presentation_move_m": move, "opened_s": opened,
                     "presented_pose": held, "presentation_antipodal": self.presentation_antipodal})
        return (self.observe() if observe else None), info

    def release(self) -> None:
        """The operator lets go of the object."""
        self.world.release_object()

    @property
    def holding(self) -> bool:
        """The operator still holds the object (until `release`)."""
        return self.world.holding

    def replay(self, log: Sequence[CommandRecord]) -> None:
        """Step through recorded ticks (`command_log` of an episode from the same reset): the same commands, the
        operator's release and pushes at the same ticks, no sensing. From the same reset this reproduces the
        episode's physics bit for bit; the bench times it as the floor of an episode's wall time."""
        hand = self.world.hand
        for rec in log:
            if self.world.holding and not rec.holding:
                self.release()
            self.push(rec.push_n)
            limits = hand.torque_limits()
            if rec.torque_limits_n_m != limits:
                for motor in set(limits) | set(rec.torque_limits_n_m):
                    hand.limit_torque(motor, rec.torque_limits_n_m.get(motor))
            self.step(rec.commands)

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> "HandEnv":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- senses ----------------------------------------------------------------------------------------------
    def observe(self, fingertips: Sequence[str] = FINGERTIP_ORDER, *, watched: bool = False) -> Observation:
        """Read the robot's sensors now.

        Each read draws sensor noise from the seed's streams; reading a fingertip that is not needed costs time
        and draws from its stream, so a policy names the ones it decides on.

        Args:
            fingertips: the fingertips to read (from their own sensing streams).
            watched: also read the other fingertips, from separate viewer streams that never change the sensing
                streams' draws (recordings and live viewers).
        """
        w, obj = self.world, self.world.object_body
        unknown = [f for f in fingertips if f not in FINGERTIP_ORDER]
        if unknown:
            raise ConfigError(f"unknown fingertip(s) {', '.join(map(repr, unknown))}; known: "
                              f"{', '.join(FINGERTIP_ORDER)}")
        taxels = {f: w.fingertips[f].read(obj, self.noise_rng[f]) for f in fingertips}
        if watched:
            taxels.update({f: w.fingertips[f].read(obj, self.view_noise_rng[f]) for f in w.fingertips
                           if f not in taxels})
        force = {f: float(tactile.force_estimate_n(taxels[f], self.tactile_config)) for f in taxels}
        hand = w.hand
        enc = hand.encoders_deg(self.encoder_rng)
        # the hand's pose as the robot computes it: forward kinematics from its encoders and motor angles
        q = hand.sensed_angles_rad(enc)
        chains = hand.fingers_link_poses(PINCH_FINGERS, q)
        contact = {f: self._contact_point(chains[f][3], taxels.get(f)) for f in PINCH_FINGERS}
        a, b = chains["thumb"][1][0], chains["middle"][1][0]
        alpha = object_position_rad(a, b, contact["thumb"], contact["middle"])
        # np.linalg.norm's arithmetic on a 3-vector, on floats: (x x + y y) + z z, then the square root
        (x0, y0, z0), (x1, y1, z1) = contact["thumb"].tolist(), contact["middle"].tolist()
        dx, dy, dz = x0 - x1, y0 - y1, z0 - z1
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        motors = hand.motor_positions()
        return Observation(time_s=w.time_s, taxels_counts=taxels, force_n=force, encoders_deg=enc,
                           motor_positions_rad=np.array([motors[m] for m in MOTORS]),
                           voltage_commands=hand.commands.copy(),
                           contact_m=np.array([contact["thumb"], contact["middle"]]), object_position_rad=alpha,
                           pinch_width_m=d)

    @staticmethod
    def _contact_point(fingertip_pose: tuple[np.ndarray, np.ndarray], counts: np.ndarray | None) -> np.ndarray:
        """Contact point (world, m): the response-weighted centroid of the taxels, or the pad centre if none
        (or the fingertip was not read)."""
        pos, rot = fingertip_pose
        total = counts.sum() if counts is not None else 0.0
        if not total > 0:
            return pos + rot @ _PAD_POINT_LINK_M
        return pos + rot @ (tactile.TAXEL_TO_LINK @ ((counts @ tactile.TAXEL_POSITIONS_M) / total))

    def info(self) -> dict:
        """Ground truth, never a sense: the object's pose and speed, its positions over the last control ticks,
        and the solver's normal force between each finger and the object.

        Returns:
            {"time_s", "object_position_m" (3,), "object_orientation_xyzw" (4,), "object_velocity_m_s" (3,),
            "recent_object_positions_m" (n <= 20, 3), "contact_force_n": {finger: N}}.
        """
        w = self.world
        out = {"time_s": w.time_s}
        if w.object_body is not None:
            pos, orn = w.object_pose()
            out.update({"object_position_m": pos, "object_orientation_xyzw": orn,
                        "object_velocity_m_s": w.object_velocity()[0],
                        "recent_object_positions_m": np.array(self._recent).reshape(-1, 3),
                        "contact_force_n": {f: w.contact_force_n(w.hand.finger_links[f]) for f in FINGERTIP_ORDER}})
        return out

    def motor_positions(self) -> dict[str, float]:
        """Each motor's angle (rad), as its own encoder reads it (no noise: `hand.Hand.motor_positions`)."""
        return self.world.hand.motor_positions()

    def object_position_m(self) -> np.ndarray:
        """Ground truth: the object's position (m) now."""
        return self.world.object_pose()[0]

    def recent_object_positions_m(self) -> list[np.ndarray]:
        """Ground truth: the object's positions after each of the last `RECENT_TICKS` control ticks (m)."""
        return list(self._recent)

    def frame(self) -> Frame:
        """The hand's link poses and the object's pose, for viewers."""
        w, hand = self.world, self.world.hand
        links = {"r_hand": np.array([*HAND_BASE_POSITION_M, *HAND_BASE_ORIENTATION_XYZW])}
        for name, index in hand.link_index.items():
            pos, orn = hand.link_pose(index)
            links[name] = np.concatenate([pos, orn])
        pose = np.full(7, np.nan)
        if w.object_body is not None:
            pos, orn = w.object_pose()
            pose[:3], pose[3:] = pos, orn
        return Frame(time_s=w.time_s, links=links, object_pose=pose)

    # -- acting ----------------------------------------------------------------------------------------------
    def command(self, commands: Mapping[str, float]) -> None:
        """Latch motor commands: duty cycles of the voltage motors, angles (rad) of the others."""
        hand = self.world.hand
        for motor, value in commands.items():
            if motor in VOLTAGE_MOTORS:
                hand.set_voltage(motor, value)
            elif motor in MOTORS:
                hand.set_position(motor, value)
            else:
                raise ConfigError(f"unknown motor {motor!r}; known: {', '.join(MOTORS)}")

    def limit_torque(self, motor: str, torque_n_m: float | None) -> None:
        """Bound a tendon-coupled motor's torque (N m; None lifts the bound) from the next step on: its servo stalls
        where its tendons' load reaches the bound (`Hand.limit_torque`). `reset` lifts every bound; the command
        log records them, so that `replay` applies them at the same ticks."""
        self.world.hand.limit_torque(motor, torque_n_m)

    def push(self, force_n) -> None:
        """Push the object at its centre of mass with a world-frame force (3,) N during the following `step`s,
        until `push(None)` (the demonstrations' perturbation)."""
        self._push = None if force_n is None else [float(v) for v in force_n]

    def step(self, commands: Mapping[str, float] | None = None, n_ticks: int = 1) -> None:
        """Latch `commands` (if any), then advance `n_ticks` control ticks.

        At each tick the soft object's contact stiffness follows its compression (`world.SoftnessConfig`), then
        the physics steps `substeps` times with the hand's motor model applied before each step.

        Raises:
            PhysicsDiverged: the object's state became non-finite or faster than 10 m/s, or a motor- or
                tendon-driven joint reversed at every physics step faster than HAND_OSCILLATION_RAD_S (the
                explicit torques diverged).
        """
        if commands:
            self.command(commands)
        w = self.world
        for _ in range(n_ticks):
            if self.command_log is not None:
                hand = w.hand
                self.command_log.append(CommandRecord(
                    commands={**dict(zip(VOLTAGE_MOTORS, hand.commands.tolist())), **hand.position_targets},
                    holding=w.holding, push_n=None if self._push is None else tuple(self._push),
                    torque_limits_n_m=hand.torque_limits()))
            w.update_softness()
            if self._push is None:
                w.step(self.substeps)
            else:
                for _ in range(self.substeps):
                    pos, _ = p.getBasePositionAndOrientation(w.object_body, physicsClientId=w.client)
                    p.applyExternalForce(w.object_body, -1, self._push, pos, p.WORLD_FRAME,
                                         physicsClientId=w.client)
                    w.step(1)
            pos, _ = w.object_pose()
            lin, _ = w.object_velocity()
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(lin))) or np.linalg.norm(lin) > 10.0:
                raise PhysicsDiverged(f"object state diverged (speed {np.linalg.norm(lin):.1f} m/s)")
            joint, speed = w.hand.step_oscillation()
            if speed > HAND_OSCILLATION_RAD_S:
                raise PhysicsDiverged(
                    f"hand joint {joint} reversing at {speed:.0f} rad/s or more at every physics step: the explicit "
                    f"motor and tendon torques diverged at this {1e3 * w.config.physics.time_step_s:g} ms step (the "
                    f"default hand is stable at 2 ms, diverges at 2.1 ms: docs/env.md)")
            self._recent.append(pos)
            if len(self._recent) > RECENT_TICKS:
                del self._recent[0]

    # -- the operator's presentation (`workbench.sim.presentation`: kinematic previews, ground-truth geometry) -----
    def pad_points(self) -> tuple[np.ndarray, np.ndarray]:
        """The thumb's and middle's pad points (world, m), from PyBullet's link poses (`presentation.pad_points`)."""
        return presentation.pad_points(self.world.hand)

    def gap_m(self, finger: str) -> float:
        """Distance (m) between a fingertip and the object (0 when touching): ground truth (`presentation.gap_m`)."""
        return presentation.gap_m(self.world, finger)

    def closed_pads(self, width_m: float) -> tuple[np.ndarray, np.ndarray]:
        """The pad points with both proximal joints closed until they are `width_m` apart; the hand is put back
        open (`presentation.closed_pads`)."""
        return presentation.closed_pads(self.world.hand, width_m)

    def clear_of_hand(self, position: np.ndarray, orientation_xyzw, level_xyzw=None,
                      square_xyzw=None) -> tuple[tuple[np.ndarray, tuple], float]:
        """The operator's search for the presented object (`presentation.clear_of_hand`), at this environment's
        grips; sets `presentation_antipodal`.

        Returns:
            ((position (3,), orientation xyzw) of the presentation, the move it needed (m; NaN: none fitted)).
        """
        held, move, self.presentation_antipodal = presentation.clear_of_hand(
            self.world, self.spec, position, orientation_xyzw, grip_n=self.config.grip_init_n,
            press_grip_n=self.config.grip_squeeze_n, level_xyzw=level_xyzw, square_xyzw=square_xyzw,
            informed=self.config.operator.informed)
        return held, move
