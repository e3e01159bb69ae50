"""The hand as a public, steppable environment: the robot's senses out, its 9 motors' commands in.

    env = HandEnv()
    obs, info = env.reset(object_key="tennis_ball", seed=3)   # the operator presents the object
    env.step({"thumb_proximal": 0.12, "middle_proximal": 0.12}, n_ticks=5)
    obs = env.observe()                                         # taxels, force estimates, encoders, motors, time
    env.close()

One control tick is `ProtocolConfig.control_period_s` (20 ms, the iCub's controller period); the physics steps at
`PhysicsConfig.time_step_s` (2 ms) in between. `reset` draws the operator's placement and every sensor's noise
from streams spawned from its seed, so the same seed and the same commands give a bit-identical episode, in a
fresh environment or in one reused across episodes (one PyBullet client per HandEnv, emptied and rebuilt at each
reset). The observation holds only what the robot senses; ground truth (the object's pose and speed, the solver's
contact forces) is apart, in `info()`. The paper's exploratory protocol is a scripted policy over this class
(`workbench.protocol.trial`); `workbench.sim.gym` wraps it for gymnasium.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
from workbench.core.bullet import pybullet as p

from workbench.sim import tactile
from workbench.protocol.controllers import object_position_rad
from workbench.core.errors import ConfigError, SimulationError
from workbench.protocol.features import ENCODER_CHANNELS
from workbench.sim.hand import MOTORS, VOLTAGE_MOTORS
from workbench.objects.catalog import open_catalog
from workbench.sim.presentation import Placement, draw_placement, level_orientation, square_orientation
from workbench.protocol.results import check_seed
from workbench.protocol.config import TrialConfig
from workbench.sim.world import HAND_BASE_ORIENTATION_XYZW, HAND_BASE_POSITION_M, World

#: The open hand (motor angles, rad): thumb opposed, distal joints slightly flexed, the pinch aperture about 90 mm.
OPEN_POSE: dict[str, float] = {
    "adduction": 0.0, "thumb_opposition": 1.33, "thumb_proximal": 0.0, "thumb_distal": 0.4,
    "index_proximal": 0.0, "index_distal": 0.0, "middle_proximal": 0.2, "middle_distal": 0.4, "ring_little": 0.0,
}
#: A point on the fingertip pad (taxel frame, m): between taxels 1 and 6, on the cover's surface.
PAD_POINT_TAXEL_M = np.array([-0.0122, 0.0065, 0.0])
PINCH_FINGERS = ("thumb", "middle")
FINGERTIP_ORDER = ("thumb", "index", "middle", "ring", "little")
#: The presented object's centre sits at least this far below the fingertips' touch line (m): a pinched object
#: is a pendulum about the pinch axis, stable only with its centre of mass below it; 2 mm covers the shift of
#: the contact centroid as the covers compress under the grip (about 1 mm at 3 N).
HANG_M = 0.002
#: Joint increment of the kinematic approach preview (rad): 0.5 mm of fingertip travel at 65 mm from the joint.
PREVIEW_STEP_RAD = 0.008
#: The preview first closes in steps of this (rad, 2.6 mm of fingertip travel: less than any object's width).
PREVIEW_COARSE_STEP_RAD = 0.04
#: The preview steps over the grid angles at which its fingertip cannot yet touch: those it reaches moving less than
#: its gap to the object less this (m, for Bullet's collision margins; `Hand.fingertip_reach_m` bounds the move);
#: within this range (m) the gap is measured, beyond it taken as this.
PREVIEW_SPARE_M = 0.0002
PREVIEW_GAP_RANGE_M = 0.05
#: A presentation's rank in the operator's search (`HandEnv.clear_of_hand`): no fit; only the two fingertips
#: reach the object; and its pinch is antipodal; and the pinch also carries the object's weight.
NO_FIT, FITS, ANTIPODAL, CARRIES_WEIGHT = 0, 1, 2, 3
#: Ground-truth object positions kept for `info()["recent_object_positions_m"]` (control ticks).
RECENT_TICKS = 20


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


def pinch_is_antipodal(touches: Sequence[tuple], friction: float, *, grip_n: float = 1.0,
                       weight_n: float = 0.0) -> bool:
    """Whether a two-finger pinch can hold: each fingertip's push lies inside its friction cone.

    Two soft fingers hold an object against small loads only if the line joining their contacts lies within
    the friction cone (half-angle atan(mu)) at each (Nguyen 1988, "Constructing force-closure grasps", IJRR
    7(3)). A fingertip that meets a shoulder of a curved object or the edge of a thin one presses along a
    normal tilted past atan(mu) and squeezes the object out of the pinch: the rubber duck pinched above its
    belly's widest section was dropped in 4 of 20 trials of each condition that way (docs/holding.md).

    With `weight_n` > 0 the pinch must also carry the object's weight once the operator lets go: each fingertip
    pushes `grip_n` along the touch line and carries half the weight (straight up, world z; the two equal,
    symmetric covers share the tangential load equally), and that sum must lie inside its cone. A pinch on the
    cone's edge holds with no load and slides under the weight (the gelatin box pinched with one fingertip on
    its rounded edge, docs/holding.md); with `weight_n` = 0 this is Nguyen's condition alone.

    Args:
        touches: the thumb's and the middle fingertip's closest points to the object, as PyBullet's
            `getClosestPoints(object, hand, ...)` returns them (positionOnB [6] on the fingertip,
            contactNormalOnB [7] pointing from the fingertip toward the object: the direction it pushes).
        friction: the effective friction coefficient of the fingertip against the object.
        grip_n: the normal force each fingertip presses with when the pinch carries the weight (N).
        weight_n: the object's weight (N).
    """
    (thumb_cp, middle_cp) = touches
    line = np.asarray(middle_cp[6], float) - np.asarray(thumb_cp[6], float)
    length = float(np.linalg.norm(line))
    if length < 1e-9:
        return False
    line /= length
    lift = np.array([0.0, 0.0, 0.5 * weight_n])
    cos_cone = math.cos(math.atan(friction))
    for push, cp in ((grip_n * line + lift, thumb_cp), (-grip_n * line + lift, middle_cp)):
        if float(np.asarray(cp[7], float) @ push) < cos_cone * float(np.linalg.norm(push)):
            return False
    return True


class PhysicsDiverged(SimulationError):
    """During `HandEnv.step`, the object's state became non-finite or faster than 10 m/s, or a motor- or
    tendon-driven joint oscillated at the physics step's own period (HAND_OSCILLATION_RAD_S)."""


#: A motor- or tendon-driven joint whose speed reverses at two physics steps in a row, each time above this
#: (rad/s), is the explicit torques diverging (`Hand.step_oscillation`; at a 2.2 ms step such a flip grows by 1.27
#: per step to PyBullet's 100 rad/s clamp). At the default 2 ms step: the motors' no-load speed is 6 rad/s, the
#: fastest driven joint in 60 trials of the protocol (each object, both conditions, sampled per tick) ran at
#: 3.6 rad/s, and random gym policies' target jumps (72 seeds x 3 objects x 100 ticks) reversed a joint at every
#: step at most at 24.6 rad/s, decaying (`python docs/scripts/joint_speeds.py`; docs/env.md, "The physics step").
HAND_OSCILLATION_RAD_S = 50.0


@dataclass(frozen=True)
class Observation:
    """What the robot senses at one control tick, and what it computes from that alone.

    Attributes:
        time_s: simulated time (s).
        taxels_counts: fingertip -> its 12 taxel responses (raw counts 0..255, shape (12,)), for the fingertips
            read (`HandEnv.observe(fingertips=...)`; all five by default).
        force_n: fingertip -> the paper's force estimate ||sum_i s_i n_i|| / K_cal (N), same keys.
        encoders_deg: the 15 hall-effect channels, `features.ENCODER_CHANNELS` order, shape (15,) (deg).
        motor_positions_rad: the 9 motors' own angles, `hand.MOTORS` order, shape (9,) (rad).
        voltage_commands: the latched duty cycles of the 3 proximal motors, `hand.VOLTAGE_MOTORS` order (3,).
        contact_m: thumb and middle contact points (world, m), from the taxel centroids and forward kinematics
            of the encoders, shape (2, 3).
        object_position_rad: alpha_o (paper, Fig. 2) from `contact_m` and the sensed proximal joint axes (rad).
        pinch_width_m: d, the distance between the two contact points (m).
    """

    time_s: float
    taxels_counts: Mapping[str, np.ndarray]
    force_n: Mapping[str, float]
    encoders_deg: np.ndarray
    motor_positions_rad: np.ndarray
    voltage_commands: np.ndarray
    contact_m: np.ndarray
    object_position_rad: float
    pinch_width_m: float

    def encoders(self, channels: Sequence[str]) -> np.ndarray:
        """The named encoder channels (deg), in the order given."""
        index = {c: i for i, c in enumerate(ENCODER_CHANNELS)}
        return np.array([self.encoders_deg[index[c]] for c in channels])

    def motor(self, name: str) -> float:
        """One motor's angle (rad)."""
        return float(self.motor_positions_rad[MOTORS.index(name)])


@dataclass(frozen=True)
class Frame:
    """What a viewer draws: the hand's links and the object, ground truth.

    Attributes:
        time_s: simulated time (s).
        links: link name (`r_hand`, `r_hand_thumb_0`, ...) -> world pose (7,): position (m), quaternion xyzw.
        object_pose: the object's own frame in the world (7,): position (m), quaternion xyzw; NaN without object.
    """

    time_s: float
    links: Mapping[str, np.ndarray]
    object_pose: np.ndarray = field(default_factory=lambda: np.full(7, np.nan))


class HandEnv:
    """The simulated iCub hand and one presented object, stepped at the control period.

    Args:
        config: the trial's settings (`protocol.TrialConfig`; default: the defaults).
        gui: open PyBullet's own window (needs a display).

    Commands (`step`, `command`): a mapping motor -> value; the 3 proximal motors (`hand.VOLTAGE_MOTORS`) take a
    PWM duty cycle in [-1, 1], the 6 others a motor angle (rad, clipped to its range). Commands are latched: a
    motor left out keeps its last command.
    """

    def __init__(self, config: "TrialConfig | None" = None, *, gui: bool = False):
        if config is None:

            config = TrialConfig()
        self.config = config
        self.world = World(config.world, gui=gui)
        self.tactile_config = config.world.tactile
        dt = config.world.physics.time_step_s
        self.substeps = max(1, int(round(config.protocol.control_period_s / dt)))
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
        placement stream (`operator.draw_placement`), moves it clear of every link but the two fingertips
        (`clear_of_hand`) and holds it there with a hand of limited strength; one physics step.

        Args:
            object_key: catalog key (built-in objects, and the config's user catalog).
            seed: seeds the placement and every sensor's noise.
            observe: return the first observation (all five fingertips); False: None, and no sensor draws yet,
                for a policy that reads the fingertips it needs itself (the scripted protocol).

        Returns:
            (observation or None, info): the first observation and `info()` plus "placement" (the drawn
            `operator.Placement`), "presented_pose" (position (3,) m, orientation xyzw: where the operator holds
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
        # One seed, independent streams: the operator's placement (child 0), each fingertip's sensor noise for the
        # reads the robot decides on (1-5), the encoders' noise (6), and each fingertip's noise for reads made
        # only for a recording or a viewer (7-11), so that watching an episode never changes its draws. Children
        # are appended, never reordered: spawn(n) begins with the children of spawn(m < n).
        seqs = np.random.SeedSequence(seed).spawn(12)
        self.rng = np.random.default_rng(seqs[0])
        self.noise_rng = {f: np.random.default_rng(s) for f, s in zip(FINGERTIP_ORDER, seqs[1:6])}
        self.encoder_rng = np.random.default_rng(seqs[6])
        self.view_noise_rng = {f: np.random.default_rng(s) for f, s in zip(FINGERTIP_ORDER, seqs[7:12])}
        self._recent = []
        self._push = None
        w, hand = self.world, self.world.hand
        hand.reset(OPEN_POSE)
        w.step(1)
        opened = w.time_s
        thumb_pad, middle_pad = self.pad_points()
        closed = self.closed_pads(spec.grasp_width_m)
        self.placement = draw_placement(self.rng, thumb_pad_m=thumb_pad, middle_pad_m=middle_pad,
                                        grasp_width_m=spec.grasp_width_m, config=self.config.operator,
                                        pinch_centre_m=(closed[0] + closed[1]) / 2.0)
        w.add_object(spec, position_m=self.placement.position_m, orientation_xyzw=self.placement.orientation_xyzw)
        held, move = self.clear_of_hand(np.array(self.placement.position_m), self.placement.orientation_xyzw,
                                        level_xyzw=level_orientation(self.placement, thumb_pad, middle_pad),
                                        square_xyzw=square_orientation(*closed))
        w.hold_object(*held, max_force_n=spec.mass_kg * self.config.world.physics.gravity_m_s2
                      + self.config.protocol.operator_grip_n)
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
        chains = {f: hand.finger_link_poses(f, q) for f in PINCH_FINGERS}
        contact = {f: self._contact_point(chains[f][3], taxels.get(f)) for f in PINCH_FINGERS}
        a, b = chains["thumb"][1][0], chains["middle"][1][0]
        alpha = object_position_rad(a, b, contact["thumb"], contact["middle"])
        d = float(np.linalg.norm(contact["thumb"] - contact["middle"]))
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
        local = (counts @ tactile.TAXEL_POSITIONS_M) / total if total > 0 else PAD_POINT_TAXEL_M
        return pos + rot @ (tactile.TAXEL_TO_LINK @ local)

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

    # -- the operator's presentation (kinematic previews, ground truth geometry) ------------------------------
    def pad_points(self) -> tuple[np.ndarray, np.ndarray]:
        """The thumb's and middle's pad points (world, m), from PyBullet's link poses."""
        hand, out = self.world.hand, []
        for f in PINCH_FINGERS:
            pos, orn = hand.link_pose(hand.fingertip_links[f])
            rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            out.append(pos + rot @ (tactile.TAXEL_TO_LINK @ PAD_POINT_TAXEL_M))
        return out[0], out[1]

    def gap_m(self, finger: str) -> float:
        """Distance (m) between a fingertip and the object (0 when touching): ground truth."""
        w = self.world
        cps = p.getClosestPoints(w.object_body, w.hand.body, 1.0, linkIndexB=w.hand.fingertip_links[finger],
                                 physicsClientId=w.client)
        return max(0.0, min((cp[8] for cp in cps), default=math.inf))

    def closed_pads(self, width_m: float) -> tuple[np.ndarray, np.ndarray]:
        """The thumb's and middle's pad points (world, m) with both proximal joints closed (kinematically, in
        PREVIEW_STEP_RAD steps) until the pads are `width_m` apart. The hand is put back in its open pose."""
        hand = self.world.hand
        pose = dict(OPEN_POSE)
        for i in range(400):
            thumb, middle = self.pad_points()
            if np.linalg.norm(middle - thumb) <= width_m:
                break
            for m in ("thumb_proximal", "middle_proximal"):
                pose[m] = min(hand.motor_limits[m][1], pose[m] + PREVIEW_STEP_RAD)
            if i == 0:  # every joint at rest in the pose once, then only the two closing motors move
                hand.reset(pose)
            else:
                for m in ("thumb_proximal", "middle_proximal"):
                    hand.reset_motor(m, pose[m])
        hand.reset(OPEN_POSE)
        return thumb, middle

    def clear_of_hand(self, position: np.ndarray, orientation_xyzw, level_xyzw=None,
                      square_xyzw=None) -> tuple[tuple[np.ndarray, tuple], float]:
        """Present the object so that only the thumb and middle fingertips will reach it.

        The operator holds the object between the fingertips, not against the palm or the phalanges. A
        candidate pose must clear both open fingertips by 1 mm; then the hand's closing is previewed
        kinematically: thumb and middle proximal joints close, each on its own, until its fingertip touches the
        object (the approach stops the finger there); then every hand link other than the two fingertips must
        clear the object (else a phalanx meets it first and blocks the fingertip), and the object's centre must
        hang at least HANG_M below the line through the two touch points.

        The operator tries an orientation and the same turned by +-90 deg about the pinch axis, moving the object
        out, perpendicular to the pinch axis (mostly down, away from the palm), in 1 mm steps up to 40 mm, and
        stops each at the smallest move whose pinch is antipodal (`pinch_is_antipodal`: the touch line inside
        both friction cones; `presentation_antipodal` says whether the presentation is); moved further, an
        object is pinched nearer its edge (a tall can is held lying under the fingers, not through the palm,
        and large boxes are pinched near an edge, as a person hands them over). Of these it wants one whose
        pinch also carries the object's weight: previewed pressed as deep as the protocol's strongest grip, the
        squeeze's, presses the fingertips in (`SoftnessConfig.penetration_m`: 6.5 mm in the sponge, 0.03 mm in a
        rigid box), no other hand link touching the object there, each fingertip pushing the stabilization grip
        along the touch line plus half the weight up inside its cone. The
        orientations, in turn until one carries the weight: the drawn one; levelled (`level_xyzw`: the drawn
        yaw without its roll and pitch, as a person straightens a thin sponge whose tilt put a fingertip over
        its edge); squared (`square_xyzw`: the object's pinch axis on the line between the pads as they close
        to its width, no roll, pitch or yaw, as a person hands a slippery box over with its faces square to
        the fingertips: the drawn yaw alone, up to 15 deg, tilts the touch line past the gelatin box's 16.7 deg
        cone). Without one that carries the weight it takes an antipodal pinch (the drawn orientation first,
        then the smallest move); without that, the smallest move that fits (a thin box pinched near its corner
        by fingertips at different heights). The hand is put back in its open pose afterwards.

        The preview used to close both fingers until the two pad points were the object's width apart; the
        fingertips' rounded covers then sank 5-10 mm into the object and the middle phalanx overlapped it, so
        the object was moved 14-20 mm further out than needed and the fingertips met it near its top edge:
        the cause of most failed trials (docs/holding.md).

        Returns:
            ((position (3,), orientation xyzw) of the presentation, the move it needed (m; NaN: none fitted)).
        """
        from scipy.spatial.transform import Rotation

        w = self.world
        hand, c, obj = w.hand, w.client, w.object_body
        thumb_pad, middle_pad = self.pad_points()
        axis = (middle_pad - thumb_pad) / np.linalg.norm(middle_pad - thumb_pad)
        out = position - hand.link_position_base()
        out -= (out @ axis) * axis
        out /= np.linalg.norm(out)
        tips = {hand.fingertip_links["thumb"], hand.fingertip_links["middle"]}
        others = frozenset([-1] + [j for j in hand.link_index.values() if j not in tips])
        reach = {f: hand.fingertip_reach_m(f) for f in PINCH_FINGERS}
        hand.reset(OPEN_POSE)

        def near(link: int, gap_m: float) -> bool:
            return bool(p.getClosestPoints(obj, hand.body, gap_m, linkIndexB=link, physicsClientId=c))

        def any_near(links: frozenset, gap_m: float) -> bool:
            """Whether any of these links is within gap_m of the object: one query of the whole hand, the
            same pairs as one query per link."""
            return any(cp[4] in links for cp in p.getClosestPoints(obj, hand.body, gap_m, physicsClientId=c))

        def gap(link: int) -> float:
            cps = p.getClosestPoints(obj, hand.body, PREVIEW_GAP_RANGE_M, linkIndexB=link, physicsClientId=c)
            return min((cp[8] for cp in cps), default=PREVIEW_GAP_RANGE_M)

        def deepest(link: int):
            """The link's deepest point on the object (PyBullet's closest-point tuple); None when apart."""
            cps = p.getClosestPoints(obj, hand.body, 0.0, linkIndexB=link, physicsClientId=c)
            return min(cps, key=lambda cp: cp[8]) if cps else None

        def fits() -> int:
            """Preview the approach at the object's current pose: both fingertips touch, nothing else does.
            Returns the presentation's rank: NO_FIT, FITS, ANTIPODAL or CARRIES_WEIGHT."""
            pose = dict(OPEN_POSE)
            # only the two proximal motors move in the preview: the rest of the hand stays as the search's first
            # reset left it, open
            for f in PINCH_FINGERS:
                hand.reset_motor(f"{f}_proximal", pose[f"{f}_proximal"])
            if any(near(hand.fingertip_links[f], 0.001) for f in PINCH_FINGERS):
                return NO_FIT  # handed between the open fingertips, not against one (it would start pressed)
            for f in PINCH_FINGERS:
                motor, tip = f"{f}_proximal", hand.fingertip_links[f]
                hi = hand.motor_limits[motor][1]
                for step in (PREVIEW_COARSE_STEP_RAD, PREVIEW_STEP_RAD):  # coarse, then back one step and fine
                    if step == PREVIEW_STEP_RAD and pose[motor] > OPEN_POSE[motor]:
                        pose[motor] = max(OPEN_POSE[motor], pose[motor] - PREVIEW_COARSE_STEP_RAD)
                        hand.reset_motor(motor, pose[motor])
                    while not near(tip, 0.0):
                        # the grid angles ahead at which the fingertip cannot touch yet (it moves at most reach[f]
                        # per radian): stepped over without a query, the same angles in the same additions
                        for _ in range(max(0, int((gap(tip) - PREVIEW_SPARE_M) / (reach[f] * step)))):
                            if pose[motor] >= hi:
                                break
                            pose[motor] = min(hi, pose[motor] + step)
                        if pose[motor] >= hi:
                            hand.reset_motor(motor, pose[motor])  # the hand left as the step-by-step scan leaves it
                            return NO_FIT  # this fingertip closes past the object
                        pose[motor] = min(hi, pose[motor] + step)
                        hand.reset_motor(motor, pose[motor])
            if any_near(others, 0.001):
                return NO_FIT
            # the object must hang from the pinch: its centre (its centre of mass, uniform primitives) at least
            # HANG_M below the line through the two touch points, else it balances on the fingertips and
            # topples about the pinch axis (the wood cube, pinched below its centre)
            touches = [deepest(hand.fingertip_links[f]) for f in PINCH_FINGERS]  # both touch: each closed until near
            touch_z = [cp[5][2] for cp in touches]
            if w.object_pose()[0][2] > float(np.mean(touch_z)) - HANG_M:
                return NO_FIT
            if not pinch_is_antipodal(touches, self.spec.friction):
                return FITS
            # pressed: each fingertip closed on until it sinks as deep as the squeeze's grip presses it (a soft
            # object's fingertip sinks millimetres, and near a thin object's edge the contact's normal then turns
            # toward its top or bottom face: the sponge squeezed out over its 14 mm edge)
            pressed = []
            for f, point in zip(PINCH_FINGERS, touches):
                motor, tip = f"{f}_proximal", hand.fingertip_links[f]
                hi = hand.motor_limits[motor][1]
                while -point[8] < depth_m and pose[motor] < hi:
                    pose[motor] = min(hi, pose[motor] + PREVIEW_STEP_RAD)
                    hand.reset_motor(motor, pose[motor])
                    point = deepest(tip)
                    if point is None:
                        return ANTIPODAL  # the pressed fingertip passes the object: it would slide off it
                pressed.append(point)
            if any_near(others, 0.0):
                # a phalanx reaches the object once the fingertips have sunk in (the thumb's middle phalanx on the
                # sponge's top face): it pushes the object where no force sensor sees it
                return ANTIPODAL
            if pinch_is_antipodal(pressed, self.spec.friction, grip_n=grip_n, weight_n=weight_n):
                return CARRIES_WEIGHT
            return ANTIPODAL

        # per orientation, the smallest move that gives an antipodal pinch (else the smallest that fits); among
        # those the highest rank (CARRIES_WEIGHT > ANTIPODAL > FITS), then a drawn orientation before a levelled
        # one before a squared one, then the smallest move
        grip_n = self.config.protocol.grip_init_n
        weight_n = self.spec.mass_kg * self.config.world.physics.gravity_m_s2
        # as deep as the squeeze presses: a pinch judged at the 4 N grip alone put the sponge's fingertips on its
        # edges' rims, which the 6 N squeeze pressed over them (docs/holding.md)
        depth_m = self.config.world.softness.penetration_m(self.config.protocol.grip_squeeze_n,
                                                           self.spec.contact_stiffness_n_per_m,
                                                           self.spec.grasp_width_m)
        best = None  # (sort key, position, orientation)
        tries = [(0, orientation_xyzw, turn) for turn in (0.0, np.pi / 2, -np.pi / 2)]
        for group, xyzw in ((1, level_xyzw), (2, square_xyzw)):
            if xyzw is not None:
                tries += [(group, xyzw, turn) for turn in (0.0, np.pi / 2, -np.pi / 2)]
        for group, drawn, turn in tries:
            if group and best is not None and best[0][0] == -CARRIES_WEIGHT and best[0][1] < group:
                break  # levelled, then squared, only when what came before gives no pinch that carries the weight
            orn = tuple((Rotation.from_rotvec(turn * axis) * Rotation.from_quat(drawn)).as_quat())
            for k in range(41):
                if best is not None and best[0][0] == -CARRIES_WEIGHT and k >= best[0][2]:
                    break
                pos = position + 0.001 * k * out
                w.set_object_kinematic(pos.tolist(), orn)
                w.detect_collisions()
                rank = fits()
                key = (-rank, group, k)
                if rank and (best is None or key < best[0]):
                    best = (key, pos, orn)
                if rank >= ANTIPODAL:
                    break  # this orientation's smallest antipodal move: moved further, it is pinched nearer an edge
        self.presentation_antipodal = best is not None and -best[0][0] >= ANTIPODAL
        hand.reset(OPEN_POSE)
        if best is None:
            return (position + 0.04 * out, tuple(orientation_xyzw)), math.nan
        return (best[1], best[2]), 0.001 * best[0][2]
