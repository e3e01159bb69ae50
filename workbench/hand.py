"""The simulated iCub v2 right hand: 9 motors, the real couplings, a DC motor model, hall-effect encoders.

Motors (iCub arm joints 7..15, METHOD.md) and the joints they drive (coupling of the iCub Gazebo model):

    adduction         index_0 = -q, ring_0 = q, little_0 = q   (position; middle_0 is held at 0)
    thumb_opposition  thumb_0 = q                               (position)
    thumb_proximal    thumb_1 = q                               (voltage: DC motor model)
    thumb_distal      thumb_2 = thumb_3 = q/2                   (position)
    index_proximal    index_1 = q                               (voltage)
    index_distal      index_2 = index_3 = q/2                   (position)
    middle_proximal   middle_1 = q                              (voltage)
    middle_distal     middle_2 = middle_3 = q/2                 (position)
    ring_little       ring_1..3 = little_1..3 = q/3             (position)

Frames: the hand's base link `r_hand` is the palm; fingers extend along -x, the palm faces -y, and the finger
joints flex about their local z (positive = closing). All angles in radians inside; encoders in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pybullet as p

from workbench import paths
from workbench.errors import ConfigError
from workbench.features import ENCODER_CHANNELS

Finger = Literal["thumb", "index", "middle", "ring", "little"]

MOTORS: tuple[str, ...] = (
    "adduction", "thumb_opposition", "thumb_proximal", "thumb_distal", "index_proximal",
    "index_distal", "middle_proximal", "middle_distal", "ring_little",
)
#: Motors driven by a voltage-like (PWM) command through the DC motor model; the others are position-controlled.
VOLTAGE_MOTORS: tuple[str, ...] = ("thumb_proximal", "index_proximal", "middle_proximal")

#: motor -> ((joint suffix, ratio joint/motor), ...)
COUPLING: dict[str, tuple[tuple[str, float], ...]] = {
    "adduction": (("index_0", -1.0), ("ring_0", 1.0), ("little_0", 1.0)),
    "thumb_opposition": (("thumb_0", 1.0),),
    "thumb_proximal": (("thumb_1", 1.0),),
    "thumb_distal": (("thumb_2", 0.5), ("thumb_3", 0.5)),
    "index_proximal": (("index_1", 1.0),),
    "index_distal": (("index_2", 0.5), ("index_3", 0.5)),
    "middle_proximal": (("middle_1", 1.0),),
    "middle_distal": (("middle_2", 0.5), ("middle_3", 0.5)),
    "ring_little": tuple((f"{f}_{k}", 1.0 / 3.0) for f in ("ring", "little") for k in (1, 2, 3)),
}
#: Joints that no motor drives: held at zero by a position servo.
UNACTUATED: tuple[str, ...] = ("middle_0",)

#: Centre of the palm box in the palm frame (m), as generated in urdf/generate_hand.py.
PALM_CENTER_M = (-0.031, 0.009, 0.0125)

FINGERTIP_LINK = {f: f"r_hand_{f}_3" for f in ("thumb", "index", "middle", "ring", "little")}


@dataclass(frozen=True)
class MotorModelConfig:
    """DC motor, gearbox and tendon of a proximal joint, seen at the joint.

    torque = stall_torque * clip(u, -1, 1) - (stall_torque / no_load_speed) * joint_velocity, saturated at
    +-stall_torque: the linear torque-speed curve of a DC motor driven by a PWM duty cycle u (the voltage-like
    command of the iCub's low-level controller). Values: the iCub fingertip pushes up to about 10 N at 65 mm from
    the proximal joint (0.65 N m), and a finger closes fully (1.6 rad) in about 0.3 s at full command.

    The rotor's inertia, reflected through the gearbox (J_rotor * N^2), dominates a geared finger's dynamics: a
    0.65 g cm^2 rotor behind a 1:256 reduction is 4e-3 kg m^2 at the joint, about 100 times the finger links'
    own 4e-5 kg m^2. It is added to the proximal link's inertia about its joint axis (`armature_kg_m2`). Besides
    being physical, it is what keeps the explicit back-EMF term -(stall/no_load)*omega numerically stable at a
    1 ms step: k*dt/J = 0.1, where the bare links give 4.7 (unstable above 2; measured, urdf/README.md).

    Attributes:
        stall_torque_n_m: joint torque at u = 1 and zero speed (N m).
        no_load_speed_rad_s: joint speed at u = 1 and zero load (rad/s).
        armature_kg_m2: reflected rotor inertia at the joint (kg m^2).
    """

    stall_torque_n_m: float = 0.65
    no_load_speed_rad_s: float = 6.0
    armature_kg_m2: float = 1.0e-3

    def __post_init__(self) -> None:
        if not self.stall_torque_n_m > 0:
            raise ConfigError.out_of_range("stall_torque_n_m", self.stall_torque_n_m, "> 0")
        if not self.no_load_speed_rad_s > 0:
            raise ConfigError.out_of_range("no_load_speed_rad_s", self.no_load_speed_rad_s, "> 0")
        if not self.armature_kg_m2 >= 0:
            raise ConfigError.out_of_range("armature_kg_m2", self.armature_kg_m2, ">= 0")

    def torque(self, command: np.ndarray, velocity_rad_s: np.ndarray) -> np.ndarray:
        tau = self.stall_torque_n_m * (np.clip(command, -1.0, 1.0) - velocity_rad_s / self.no_load_speed_rad_s)
        return np.clip(tau, -self.stall_torque_n_m, self.stall_torque_n_m)


@dataclass(frozen=True)
class HandConfig:
    """The hand's actuation and contact settings.

    Attributes:
        motor: the proximal DC motor model.
        position_max_torque_n_m: torque limit of the position-controlled joints (N m).
        position_gain: PyBullet position-servo gain (dimensionless, 0..1]; stiff enough that a 5 N fingertip force
            deflects a distal joint by less than 1 degree.
        velocity_gain: PyBullet velocity-servo gain (dimensionless).
        fingertip_stiffness_n_per_m: contact stiffness of the fingertip's soft cover (N/m); Bullet puts it in
            series with the object's. 8 kN/m: the 2 mm silicone cover compresses about 0.25 mm under 2 N.
        fingertip_damping_n_s_per_m: contact damping of the fingertip cover (N s/m).
        link_friction: lateral friction coefficient of the fingers' silicone cover and the palm.
        fingertip_spinning_friction_m: torsional friction lever of the fingertip pad (m). The soft pad touches
            over a patch of radius a ~ 3.5 mm under the grip, and a patch under uniform pressure resists torsion
            with (2/3) mu N a; Bullet combines spinning friction as s_tip * mu_object + s_object * mu_tip, so
            s_tip = (2/3) a = 2.3 mm. Without it a pinched box swung about the pinch line after the operator let
            go (0.1 m/s, undamped: measured on the pudding box).
        joint_damping_n_m_s: viscous damping of every joint (N m s/rad), tendon and bearing losses.
    """

    motor: MotorModelConfig = MotorModelConfig()
    position_max_torque_n_m: float = 1.5
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    fingertip_stiffness_n_per_m: float = 8000.0
    fingertip_damping_n_s_per_m: float = 40.0
    link_friction: float = 1.0
    fingertip_spinning_friction_m: float = 0.0023
    joint_damping_n_m_s: float = 0.002

    def __post_init__(self) -> None:
        checks = {
            "position_max_torque_n_m": (self.position_max_torque_n_m > 0, "> 0"),
            "position_gain": (0 < self.position_gain <= 1, "in (0, 1]"),
            "velocity_gain": (0 < self.velocity_gain <= 10, "in (0, 10]"),
            "fingertip_stiffness_n_per_m": (self.fingertip_stiffness_n_per_m > 0, "> 0"),
            "fingertip_damping_n_s_per_m": (self.fingertip_damping_n_s_per_m >= 0, ">= 0"),
            "link_friction": (0 <= self.link_friction <= 5, "in [0, 5]"),
            "fingertip_spinning_friction_m": (0 <= self.fingertip_spinning_friction_m <= 0.01, "in [0, 0.01] m"),
            "joint_damping_n_m_s": (self.joint_damping_n_m_s >= 0, ">= 0"),
        }
        for name, (ok, expected) in checks.items():
            if not ok:
                raise ConfigError.out_of_range(name, getattr(self, name), expected)


class Hand:
    """The hand loaded into a PyBullet client, with motor-level commands.

    Position targets and voltage commands are latched: `apply()` (called by `World.step` before every physics
    step) turns them into joint motor commands; voltage motors are re-evaluated every step because the motor
    torque depends on the joint speed.
    """

    def __init__(self, client: int, *, config: HandConfig = HandConfig(),
                 base_position_m=(0.0, 0.0, 0.0), base_orientation_xyzw=(0.0, 0.0, 0.0, 1.0)):
        self.client = client
        self.config = config
        self.body = p.loadURDF(str(paths.HAND_URDF), base_position_m, base_orientation_xyzw, useFixedBase=True,
                               flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        self.link_index: dict[str, int] = {}
        self.joint_index: dict[str, int] = {}
        lower, upper = {}, {}
        for j in range(p.getNumJoints(self.body, physicsClientId=client)):
            info = p.getJointInfo(self.body, j, physicsClientId=client)
            link = info[12].decode()
            self.link_index[link] = j
            if info[2] == p.JOINT_REVOLUTE:
                suffix = link.removeprefix("r_hand_")
                self.joint_index[suffix] = j
                lower[suffix], upper[suffix] = info[8], info[9]
        self.joint_lower, self.joint_upper = lower, upper
        self.fingertip_links = {f: self.link_index[name] for f, name in FINGERTIP_LINK.items()}
        # Per-finger link sets, for contact queries (palm = -1 belongs to none).
        self.finger_links: dict[str, tuple[int, ...]] = {
            f: tuple(self.joint_index[f"{f}_{k}"] for k in range(4)) for f in FINGERTIP_LINK
        }
        self._encoder_joints = [self.joint_index[c] for c in ENCODER_CHANNELS]
        self._voltage_joints = [self.joint_index[COUPLING[m][0][0]] for m in VOLTAGE_MOTORS]
        self._position_joints = sorted(
            {self.joint_index[j] for m in MOTORS if m not in VOLTAGE_MOTORS for j, _ in COUPLING[m]}
            | {self.joint_index[j] for j in UNACTUATED}
        )
        self.motor_limits = self._motor_limits()
        self._configure_dynamics()
        self.commands = np.zeros(len(VOLTAGE_MOTORS))
        self.position_targets = {m: 0.0 for m in MOTORS if m not in VOLTAGE_MOTORS}
        self._joint_targets = np.zeros(len(self._position_joints))
        self._targets_dirty = True

    # -- setup -----------------------------------------------------------------------------------------------
    def _motor_limits(self) -> dict[str, tuple[float, float]]:
        limits = {}
        for motor, joints in COUPLING.items():
            lo, hi = -np.inf, np.inf
            for joint, ratio in joints:
                a, b = self.joint_lower[joint] / ratio, self.joint_upper[joint] / ratio
                lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
            limits[motor] = (float(lo), float(hi))
        return limits

    def _configure_dynamics(self) -> None:
        c, cfg = self.client, self.config
        p.changeDynamics(self.body, -1, lateralFriction=cfg.link_friction, physicsClientId=c)
        for j in self.joint_index.values():
            p.changeDynamics(self.body, j, lateralFriction=cfg.link_friction, jointDamping=cfg.joint_damping_n_m_s,
                             linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        for j in self.fingertip_links.values():
            p.changeDynamics(self.body, j, contactStiffness=cfg.fingertip_stiffness_n_per_m,
                             contactDamping=cfg.fingertip_damping_n_s_per_m,
                             spinningFriction=cfg.fingertip_spinning_friction_m, physicsClientId=c)
        for j in self._voltage_joints:  # reflected rotor inertia about the flexion axis (local z, see MotorModel)
            ixx, iyy, izz = p.getDynamicsInfo(self.body, j, physicsClientId=c)[2]
            p.changeDynamics(self.body, j, localInertiaDiagonal=[ixx, iyy, izz + cfg.motor.armature_kg_m2],
                             physicsClientId=c)
        # Voltage motors: PyBullet's default velocity servo off, so the joint only feels our torque.
        p.setJointMotorControlArray(self.body, self._voltage_joints, p.VELOCITY_CONTROL,
                                    forces=[0.0] * len(self._voltage_joints), physicsClientId=c)

    # -- commands --------------------------------------------------------------------------------------------
    def set_voltage(self, motor: str, command: float) -> None:
        """Voltage-like command of a proximal motor, a PWM duty cycle in [-1, 1] (clipped)."""
        try:
            i = VOLTAGE_MOTORS.index(motor)
        except ValueError:
            raise ConfigError(f"motor {motor!r} takes no voltage command; voltage motors: "
                              f"{', '.join(VOLTAGE_MOTORS)}") from None
        self.commands[i] = float(np.clip(command, -1.0, 1.0))

    def set_position(self, motor: str, q_rad: float) -> None:
        """Position target of a position-controlled motor (motor angle, rad), clipped to its range."""
        if motor not in self.position_targets:
            raise ConfigError(f"motor {motor!r} is not position-controlled; position motors: "
                              f"{', '.join(self.position_targets)}")
        lo, hi = self.motor_limits[motor]
        self.position_targets[motor] = float(np.clip(q_rad, lo, hi))
        self._targets_dirty = True

    def reset(self, motor_positions: dict[str, float]) -> None:
        """Teleport the joints to motor positions (rad) at rest; position targets follow, voltages go to 0."""
        self.commands[:] = 0.0
        for motor, joints in COUPLING.items():
            q = float(np.clip(motor_positions.get(motor, 0.0), *self.motor_limits[motor]))
            if motor in self.position_targets:
                self.position_targets[motor] = q
            for joint, ratio in joints:
                p.resetJointState(self.body, self.joint_index[joint], q * ratio, 0.0, physicsClientId=self.client)
        for joint in UNACTUATED:
            p.resetJointState(self.body, self.joint_index[joint], 0.0, 0.0, physicsClientId=self.client)
        self._targets_dirty = True

    def apply(self) -> None:
        """Send the latched commands to PyBullet; called before every physics step."""
        c = self.client
        if self._targets_dirty:
            targets = {self.joint_index[j]: 0.0 for j in UNACTUATED}
            for motor, q in self.position_targets.items():
                for joint, ratio in COUPLING[motor]:
                    targets[self.joint_index[joint]] = q * ratio
            self._joint_targets = np.array([targets[j] for j in self._position_joints])
            n = len(self._position_joints)
            p.setJointMotorControlArray(
                self.body, self._position_joints, p.POSITION_CONTROL, targetPositions=self._joint_targets.tolist(),
                forces=[self.config.position_max_torque_n_m] * n, positionGains=[self.config.position_gain] * n,
                velocityGains=[self.config.velocity_gain] * n, physicsClientId=c)
            self._targets_dirty = False
        velocities = np.array([s[1] for s in p.getJointStates(self.body, self._voltage_joints, physicsClientId=c)])
        torques = self.config.motor.torque(self.commands, velocities)
        p.setJointMotorControlArray(self.body, self._voltage_joints, p.TORQUE_CONTROL, forces=torques.tolist(),
                                    physicsClientId=c)

    # -- sensing ---------------------------------------------------------------------------------------------
    def joint_positions(self) -> dict[str, float]:
        """Every revolute joint's angle (rad), keyed by suffix (`thumb_1`, ...)."""
        names = list(self.joint_index)
        states = p.getJointStates(self.body, [self.joint_index[n] for n in names], physicsClientId=self.client)
        return {n: s[0] for n, s in zip(names, states)}

    def motor_positions(self) -> dict[str, float]:
        """Each motor's angle (rad), read through its first coupled joint."""
        q = self.joint_positions()
        return {m: q[js[0][0]] / js[0][1] for m, js in COUPLING.items()}

    def encoders_deg(self) -> np.ndarray:
        """The 15 hall-effect encoder channels (`features.ENCODER_CHANNELS` order), degrees, shape (15,)."""
        states = p.getJointStates(self.body, self._encoder_joints, physicsClientId=self.client)
        return np.degrees([s[0] for s in states])

    def link_position(self, link: str) -> np.ndarray:
        """World position (m) of a link frame, e.g. `r_hand_middle_1` (the proximal joint axis)."""
        return np.array(p.getLinkState(self.body, self.link_index[link], computeForwardKinematics=True,
                                       physicsClientId=self.client)[4])

    def link_position_base(self) -> np.ndarray:
        """World position (m) of the palm's centre (the palm box of the URDF)."""
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return np.array(pos) + rot @ np.array(PALM_CENTER_M)

    def link_pose(self, link_index: int) -> tuple[np.ndarray, np.ndarray]:
        """World position (m) and orientation (xyzw) of a link frame, by PyBullet link index."""
        s = p.getLinkState(self.body, link_index, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(s[4]), np.array(s[5])
