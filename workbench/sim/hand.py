"""The simulated iCub v2 right hand: 9 motors, the real couplings, a DC motor model, hall-effect encoders.

Motors (iCub arm joints 7..15, docs/method.md "What the code takes from the paper and the iCub's code") and the joints they drive (coupling of the iCub Gazebo model):

    adduction         index_0 = -q, ring_0 = q, little_0 = q   (position; middle_0 is held at 0)
    thumb_opposition  thumb_0 = q                               (position)
    thumb_proximal    thumb_1 = q                               (voltage: DC motor model)
    thumb_distal      thumb_2 = thumb_3 = q/2                   (position)
    index_proximal    index_1 = q                               (voltage)
    index_distal      index_2 = index_3 = q/2                   (position)
    middle_proximal   middle_1 = q                              (voltage)
    middle_distal     middle_2 = middle_3 = q/2                 (position)
    ring_little       ring_1..3 = little_1..3 = q/3             (position)

The distal and ring+little couplings are elastic tendons (`ELASTIC_MOTORS`, `TendonConfig`): each driven joint is
pulled towards its share of the motor angle (q * ratio) by its own spring and damper, so a phalanx stopped by the
object lets its coupled neighbours go on closing, and ring and little read different angles when only one touches.
That is why the real hand carries a hall-effect encoder on each of these joints. The 15 encoder channels are
quantized and noisy (`EncoderConfig`).

Frames: the hand's base link `r_hand` is the palm; fingers extend along -x, the palm faces -y, and the finger
joints flex about their local z (positive = closing). All angles in radians inside; encoders in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import csv
import math
from dataclasses import replace

import numpy as np

from workbench.core import paths
from workbench.core.bullet import pybullet as p
from workbench.core.errors import ConfigError, SimulationError
from workbench.protocol.features import ENCODER_CHANNELS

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
#: Position-controlled motors whose coupled joints are driven through elastic tendons (spring + damper per joint);
#: the other position motors (adduction, thumb opposition) drive their joints through stiff position servos.
ELASTIC_MOTORS: tuple[str, ...] = ("thumb_distal", "index_distal", "middle_distal", "ring_little")
#: Joints that no motor drives: held at zero by a position servo.
UNACTUATED: tuple[str, ...] = ("middle_0",)

#: Centre of the palm box in the palm frame (m), as generated in urdf/generate_hand.py.
PALM_CENTER_M = (-0.031, 0.009, 0.0125)

FINGERTIP_LINK = {f: f"r_hand_{f}_3" for f in ("thumb", "index", "middle", "ring", "little")}


def _joint_origins() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Joint suffix -> (origin position (3,) m, origin rotation (3, 3)) in the parent link's frame, from the
    kinematic table the URDF is generated from (rpy as URDF: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    out = {}
    with (paths.URDF_DIR / "icub_hand_v2_joints.csv").open() as fh:
        for r in csv.DictReader(line for line in fh if not line.startswith("#")):
            if r["type"] != "revolute":
                continue
            cr, sr = math.cos(float(r["roll"])), math.sin(float(r["roll"]))
            cp, sp = math.cos(float(r["pitch"])), math.sin(float(r["pitch"]))
            cy, sy = math.cos(float(r["yaw"])), math.sin(float(r["yaw"]))
            rot = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                            [-sp, cp * sr, cp * cr]])
            out[r["child"].removeprefix("r_hand_")] = (np.array([float(r["x"]), float(r["y"]), float(r["z"])]), rot)
    return out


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
class TendonConfig:
    """An elastic coupling: a spring and a damper between the motor's coupled command and each driven joint.

    torque_j = clip(k * (ratio_j * q_motor - q_j) - c * qdot_j, +-position_max_torque_n_m), with the motor angle
    q_motor set by its (ideal) position servo, applied as an explicit joint torque at every physics step.

    An explicit spring is stable only if k*dt^2/J stays well below 4 (semi-implicit Euler) and an explicit damper
    only if c*dt/J < 2. The bare distal phalanx has J = 1.2e-6 kg m^2 about its joint (urdf/README.md): at k = 3
    N m/rad and dt = 2 ms that is k*dt^2/J = 10, divergent, and PyBullet's own joint damping (also explicit) of
    0.002 N m s/rad alone diverges there (c*dt/J = 3.3, measured). So every tendon-coupled joint carries an
    armature J_a (a rotational inertia, no mass) that brings k*dt^2/J to 0.24 and c*dt/J to 0.49. It is a
    numerical device: it moves the joints' own resonance against their tendons from about 250 Hz (which a 2 ms
    step cannot resolve) to 39 Hz, above the 25 Hz that the 20 ms control loop can see; the statics (deflection =
    torque / k) are untouched. Values and their reasons: urdf/README.md.

    Attributes:
        stiffness_n_m_per_rad: k, joint torque per radian of lag behind the coupled command (N m/rad).
        damping_n_m_s_per_rad: c, joint torque per joint speed (N m s/rad).
        armature_kg_m2: J_a, added to each tendon-coupled link's inertia about its joint (kg m^2).
    """

    stiffness_n_m_per_rad: float = 3.0
    damping_n_m_s_per_rad: float = 0.012
    armature_kg_m2: float = 4.8e-5

    def __post_init__(self) -> None:
        for name in ("stiffness_n_m_per_rad", "damping_n_m_s_per_rad", "armature_kg_m2"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError.out_of_range(name, v, "a finite value > 0")

    def stability(self, time_step_s: float) -> tuple[float, float]:
        """(k*dt^2/J_a, c*dt/J_a): the explicit spring's and damper's step ratios of one joint alone (the link's
        own inertia, which only adds to J_a, left out). Necessary, not sufficient: each armature is the link's
        inertia, so it also loads the joints upstream of it, and a chain of three tendon-coupled joints has modes
        with less inertia than J_a; the default hand, at 0.24 and 0.49 here, is stable at a 2 ms step and diverges
        at 2.1 ms (0.28, 0.53; measured, docs/env.md), which `HandEnv.step` reports (`step_oscillation`)."""
        return (self.stiffness_n_m_per_rad * time_step_s**2 / self.armature_kg_m2,
                self.damping_n_m_s_per_rad * time_step_s / self.armature_kg_m2)


@dataclass(frozen=True)
class EncoderConfig:
    """The 15 hall-effect joint encoders: analog noise, then quantization over each joint's range.

    A reading is lower + step * clip(round((q + noise - lower) / step), 0, levels - 1), with
    step = (upper - lower) / (levels - 1) and noise ~ N(0, noise_deg^2) drawn from the trial's encoder stream.
    The iCub streams each hall-effect channel as a raw value 0..255 that is mapped linearly onto the joint's range
    (icub-main `iCubFinger::getChainJoints`, default bounds 255..0): 256 levels, 0.35 deg per step over a 90 deg
    joint. Reasons for the noise: urdf/README.md.

    Attributes:
        noise_deg: standard deviation of the analog noise before quantization (deg); 0 disables it.
        levels: quantization levels over each joint's range; 0 disables quantization.
    """

    noise_deg: float = 0.18
    levels: int = 256

    def __post_init__(self) -> None:
        if not (math.isfinite(self.noise_deg) and 0 <= self.noise_deg <= 10):
            raise ConfigError.out_of_range("noise_deg", self.noise_deg, "in [0, 10] deg")
        if not (isinstance(self.levels, int) and (self.levels == 0 or self.levels >= 2)):
            raise ConfigError.out_of_range("levels", self.levels, "0 (off) or an integer >= 2")

    def exact(self) -> "EncoderConfig":
        """The same encoders without noise or quantization (the true joint angles)."""
        return replace(self, noise_deg=0.0, levels=0)

    def step_deg(self, range_deg: float) -> float:
        """Quantization step (deg) over a joint range of `range_deg`; 0 when quantization is off."""
        return range_deg / (self.levels - 1) if self.levels else 0.0


@dataclass(frozen=True)
class HandConfig:
    """The hand's actuation and contact settings.

    Attributes:
        motor: the proximal DC motor model.
        tendon: the elastic couplings of the distal and ring+little motors.
        encoder: the hall-effect joint encoders.
        position_max_torque_n_m: torque limit of the position-controlled joints, stiff servos and tendon springs
            alike (N m).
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
        joint_damping_n_m_s: viscous damping of the joints that are not tendon-coupled (N m s/rad), bearing
            losses; the tendon-coupled joints get theirs from `tendon` (PyBullet applies joint damping explicitly,
            and 0.002 N m s/rad on a 1.2e-6 kg m^2 phalanx alone is unstable at 2 ms: c*dt/J = 3.3 > 2, measured).
    """

    motor: MotorModelConfig = MotorModelConfig()
    tendon: TendonConfig = TendonConfig()
    encoder: EncoderConfig = EncoderConfig()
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
        flags = p.URDF_USE_INERTIA_FROM_FILE
        if p.getConnectionInfo(client)["connectionMethod"] != p.GUI:
            # headless: skip parsing the 1.9 MB of visual meshes (they are only drawn; 60-80 ms of each load)
            flags |= p.URDF_IGNORE_VISUAL_SHAPES
        self.body = p.loadURDF(str(paths.HAND_URDF), base_position_m, base_orientation_xyzw, useFixedBase=True,
                               flags=flags, physicsClientId=client)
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
        self._origins = _joint_origins()
        # the palm's link frame, where loadURDF put it (getBasePositionAndOrientation gives its centre of mass)
        self._base_pose = (np.array(base_position_m, dtype=float),
                           np.array(p.getMatrixFromQuaternion(base_orientation_xyzw)).reshape(3, 3))
        # Per-finger link sets, for contact queries (palm = -1 belongs to none).
        self.finger_links: dict[str, tuple[int, ...]] = {
            f: tuple(self.joint_index[f"{f}_{k}"] for k in range(4)) for f in FINGERTIP_LINK
        }
        self._encoder_joints = [self.joint_index[c] for c in ENCODER_CHANNELS]
        enc_lo = [math.degrees(lower[c]) for c in ENCODER_CHANNELS]
        enc_hi = [math.degrees(upper[c]) for c in ENCODER_CHANNELS]
        self._encoder_lower_deg = enc_lo
        self._encoder_step_deg = [config.encoder.step_deg(hi - lo) for lo, hi in zip(enc_lo, enc_hi)]
        self._voltage_joints = [self.joint_index[COUPLING[m][0][0]] for m in VOLTAGE_MOTORS]
        # Tendon-coupled joints: (motor, ratio) per joint, in one list so that apply() reads and commands them
        # with one PyBullet call each.
        self._spring_joints = [self.joint_index[j] for m in ELASTIC_MOTORS for j, _ in COUPLING[m]]
        self._spring_coupling = [(m, r) for m in ELASTIC_MOTORS for _, r in COUPLING[m]]
        self._torque_joints = self._voltage_joints + self._spring_joints
        self._torque_joint_names = [next(n for n, i in self.joint_index.items() if i == j) for j in self._torque_joints]
        # the torque joints' states as apply() read them before the last three physics steps, newest last
        self._states: list = []
        self._states_1: list = []
        self._states_2: list = []
        self._position_joints = sorted(
            {self.joint_index[j] for m in MOTORS if m not in VOLTAGE_MOTORS and m not in ELASTIC_MOTORS
             for j, _ in COUPLING[m]}
            | {self.joint_index[j] for j in UNACTUATED}
        )
        self.motor_limits = self._motor_limits()
        self._stall_n_m, self._no_load_rad_s = config.motor.stall_torque_n_m, config.motor.no_load_speed_rad_s
        self._tendon_k, self._tendon_c = config.tendon.stiffness_n_m_per_rad, config.tendon.damping_n_m_s_per_rad
        self._tendon_max_n_m = config.position_max_torque_n_m
        self._configure_dynamics()
        self._command_list = [0.0] * len(VOLTAGE_MOTORS)  # the voltage commands, as floats for apply()
        self.position_targets = {m: 0.0 for m in MOTORS if m not in VOLTAGE_MOTORS}
        self._spring_targets = [0.0] * len(self._spring_joints)
        self._targets_dirty = True
        # tendon-coupled motors with a torque limit: (motor, limit, [(index into the tendon joints, ratio)],
        # sum of the squared ratios)
        self._torque_limits: list[tuple[str, float, list[tuple[int, float]], float]] = []
        self._stalled_at: dict[str, float] = {}  # a torque-limited motor's angle at the last physics step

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
        springs = set(self._spring_joints)
        for j in self.joint_index.values():
            # the tendon's damper replaces the joint damping of the tendon-coupled joints (HandConfig)
            p.changeDynamics(self.body, j, lateralFriction=cfg.link_friction,
                             jointDamping=0.0 if j in springs else cfg.joint_damping_n_m_s,
                             linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        for j in self.fingertip_links.values():
            p.changeDynamics(self.body, j, contactStiffness=cfg.fingertip_stiffness_n_per_m,
                             contactDamping=cfg.fingertip_damping_n_s_per_m,
                             spinningFriction=cfg.fingertip_spinning_friction_m, physicsClientId=c)
        # Armatures about the flexion axis (local z): the proximal motors' reflected rotor inertia (MotorModel),
        # the tendon-coupled joints' numerical armature (TendonConfig).
        armature = {j: cfg.motor.armature_kg_m2 for j in self._voltage_joints}
        armature.update({j: cfg.tendon.armature_kg_m2 for j in self._spring_joints})
        for j, extra in armature.items():
            ixx, iyy, izz = p.getDynamicsInfo(self.body, j, physicsClientId=c)[2]
            p.changeDynamics(self.body, j, localInertiaDiagonal=[ixx, iyy, izz + extra], physicsClientId=c)
        # Torque-driven joints: PyBullet's default velocity servo off, so the joint only feels our torque.
        p.setJointMotorControlArray(self.body, self._torque_joints, p.VELOCITY_CONTROL,
                                    forces=[0.0] * len(self._torque_joints), physicsClientId=c)

    # -- commands --------------------------------------------------------------------------------------------
    def set_voltage(self, motor: str, command: float) -> None:
        """Voltage-like command of a proximal motor, a PWM duty cycle in [-1, 1] (clipped)."""
        try:
            i = VOLTAGE_MOTORS.index(motor)
        except ValueError:
            raise ConfigError(f"motor {motor!r} takes no voltage command; voltage motors: "
                              f"{', '.join(VOLTAGE_MOTORS)}") from None
        self._command_list[i] = float(np.clip(command, -1.0, 1.0))

    @property
    def commands(self) -> np.ndarray:
        """The latched voltage commands of `VOLTAGE_MOTORS` (duty cycles in [-1, 1]), a copy: set them with
        `set_voltage`."""
        return np.array(self._command_list)

    def limit_torque(self, motor: str, torque_n_m: float | None) -> None:
        """Bound a tendon-coupled motor's output torque (N m at the motor angle), or lift the bound (None).

        The servo then stops where its tendons' load, sum_j ratio_j * tau_j (virtual work through the coupling),
        reaches the bound, short of its target: a motor driven at a limited voltage stalls against what its
        fingers press on. Without a bound the servo is ideal and its angle is its target. `reset` lifts every
        bound.
        """
        if motor not in ELASTIC_MOTORS:
            raise ConfigError(f"motor {motor!r} has no tendons; tendon-coupled motors: {', '.join(ELASTIC_MOTORS)}")
        self._torque_limits = [entry for entry in self._torque_limits if entry[0] != motor]
        self._stalled_at.pop(motor, None)
        if torque_n_m is not None:
            if not (math.isfinite(torque_n_m) and torque_n_m > 0):
                raise ConfigError.out_of_range("torque_n_m", torque_n_m, "a finite value > 0 (N m), or None")
            joints = [(i, r) for i, (m, r) in enumerate(self._spring_coupling) if m == motor]
            self._torque_limits.append((motor, float(torque_n_m), joints, sum(r * r for _, r in joints)))

    def torque_limits(self) -> dict[str, float]:
        """The tendon-coupled motors' torque bounds now in force (motor -> N m)."""
        return {entry[0]: entry[1] for entry in self._torque_limits}

    def set_position(self, motor: str, q_rad: float) -> None:
        """Position target of a position-controlled motor (motor angle, rad), clipped to its range.

        The motor's servo is ideal: its angle is the target. Stiffly coupled joints follow through PyBullet's
        position servo; tendon-coupled joints (`ELASTIC_MOTORS`) through their springs.
        """
        if motor not in self.position_targets:
            raise ConfigError(f"motor {motor!r} is not position-controlled; position motors: "
                              f"{', '.join(self.position_targets)}")
        lo, hi = self.motor_limits[motor]
        self.position_targets[motor] = float(np.clip(q_rad, lo, hi))
        self._targets_dirty = True

    def reset(self, motor_positions: dict[str, float]) -> None:
        """Teleport the joints to motor positions (rad) at rest; position targets follow, voltages go to 0, torque
        bounds (`limit_torque`) are lifted."""
        self._command_list = [0.0] * len(VOLTAGE_MOTORS)
        self._torque_limits, self._stalled_at = [], {}
        for motor, joints in COUPLING.items():
            lo, hi = self.motor_limits[motor]
            q = float(min(max(motor_positions.get(motor, 0.0), lo), hi))
            if motor in self.position_targets:
                self.position_targets[motor] = q
            for joint, ratio in joints:
                p.resetJointState(self.body, self.joint_index[joint], q * ratio, 0.0, physicsClientId=self.client)
        for joint in UNACTUATED:
            p.resetJointState(self.body, self.joint_index[joint], 0.0, 0.0, physicsClientId=self.client)
        self._targets_dirty = True

    def reset_motor(self, motor: str, q_rad: float) -> None:
        """Teleport one motor's joints to a motor angle (rad) at rest, the others left as they are: what
        `reset` with that one angle changed does, in a fraction of the calls (the placement preview)."""
        lo, hi = self.motor_limits[motor]
        q = float(min(max(q_rad, lo), hi))
        self._command_list = [0.0] * len(VOLTAGE_MOTORS)
        if motor in self.position_targets:
            self.position_targets[motor] = q
        for joint, ratio in COUPLING[motor]:
            p.resetJointState(self.body, self.joint_index[joint], q * ratio, 0.0, physicsClientId=self.client)
        self._targets_dirty = True

    def apply(self) -> None:
        """Send the latched commands to PyBullet; called before every physics step.

        Plain Python on short lists: at 15 joints it is several times faster than numpy's per-call overhead.
        """
        c, cfg = self.client, self.config
        if self._targets_dirty:
            targets = {self.joint_index[j]: 0.0 for j in UNACTUATED}
            for motor, q in self.position_targets.items():
                if motor not in ELASTIC_MOTORS:
                    for joint, ratio in COUPLING[motor]:
                        targets[self.joint_index[joint]] = q * ratio
            n = len(self._position_joints)
            p.setJointMotorControlArray(
                self.body, self._position_joints, p.POSITION_CONTROL,
                targetPositions=[targets[j] for j in self._position_joints],
                forces=[cfg.position_max_torque_n_m] * n, positionGains=[cfg.position_gain] * n,
                velocityGains=[cfg.velocity_gain] * n, physicsClientId=c)
            self._spring_targets = [self.position_targets[m] * r for m, r in self._spring_coupling]
            self._targets_dirty = False
        self._states_2, self._states_1 = self._states_1, self._states
        states = self._states = p.getJointStates(self.body, self._torque_joints, physicsClientId=c)
        # Voltage motors: the DC motor's linear torque-speed curve (MotorModelConfig.torque, in plain Python; the
        # commands are clipped to [-1, 1] when set). Tendons: spring and damper towards the coupled command
        # (TendonConfig). This runs at every physics step: plain loops on floats.
        st, nl = self._stall_n_m, self._no_load_rad_s
        k, cd, tmax = self._tendon_k, self._tendon_c, self._tendon_max_n_m
        # min(max(x, lo), hi) written as comparisons (a third of the cost, the same floats)
        torques = []
        for u, s in zip(self._command_list, states):
            t = st * (u - s[1] / nl)
            torques.append(st if t > st else (-st if t < -st else t))
        springs = states[len(VOLTAGE_MOTORS):]
        targets = self._spring_targets
        if self._torque_limits:
            # a torque-limited motor: where its tendons' load sum_j r_j k (r_j q_m - q_j) equals the bound
            targets = list(targets)
            for motor, limit, joints, r2 in self._torque_limits:
                rq = sum(r * springs[i][0] for i, r in joints)
                q_m = min(max(self.position_targets[motor], (rq - limit / k) / r2), (rq + limit / k) / r2)
                for i, r in joints:
                    targets[i] = q_m * r
                self._stalled_at[motor] = q_m
        for t, s in zip(targets, springs):
            t = k * (t - s[0]) - cd * s[1]
            torques.append(tmax if t > tmax else (-tmax if t < -tmax else t))
        p.setJointMotorControlArray(self.body, self._torque_joints, p.TORQUE_CONTROL, forces=torques,
                                    physicsClientId=c)

    def step_oscillation(self) -> tuple[str, float]:
        """(joint suffix, speed rad/s) of the motor- or tendon-driven joint whose speed reversed at each of the last
        two physics steps, with the largest of its three speeds' smallest magnitude (("", 0.0) if none did).

        The explicit motor and tendon torques diverge as a period-two oscillation: the speed flips sign at every
        step and grows (at a 2.2 ms step: 0.1, -0.1, 0.2, ... 52, -66, 84 rad/s, then PyBullet's 100 rad/s clamp).
        A physical motion of the hand reverses over several steps (the tendons' 39 Hz resonance spans 13 steps of
        2 ms), so a flip at every step is the integrator's, not the hand's; at the default 2 ms step it decays
        (random gym policies: at most 24.6 rad/s), past the stable step it grows (`HandEnv.step`)."""
        best, speed = "", 0.0
        if self._states_2:
            for name, a, b, c in zip(self._torque_joint_names, self._states_2, self._states_1, self._states):
                va, vb, vc = a[1], b[1], c[1]
                if va * vb < 0 and vb * vc < 0:
                    smallest = min(abs(va), abs(vb), abs(vc))
                    if smallest > speed:
                        best, speed = name, smallest
        return best, speed

    # -- sensing ---------------------------------------------------------------------------------------------
    def joint_positions(self) -> dict[str, float]:
        """Every revolute joint's true angle (rad), keyed by suffix (`thumb_1`, ...): ground truth, not a sensor."""
        names = list(self.joint_index)
        states = p.getJointStates(self.body, [self.joint_index[n] for n in names], physicsClientId=self.client)
        return {n: s[0] for n, s in zip(names, states)}

    def motor_positions(self) -> dict[str, float]:
        """Each motor's angle (rad), as its own encoder reads it.

        Position-controlled motors: the servo's angle (its target; a torque-limited one's where its load stopped
        it, `limit_torque`). Voltage motors drive their proximal joint rigidly: that joint's angle.
        """
        out = dict(self.position_targets)
        out.update(self._stalled_at)  # a torque-limited servo stands where its load stopped it
        states = p.getJointStates(self.body, self._voltage_joints, physicsClientId=self.client)
        out.update({m: s[0] for m, s in zip(VOLTAGE_MOTORS, states)})
        return {m: out[m] for m in MOTORS}

    def encoders_deg(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """The 15 hall-effect encoder channels (`features.ENCODER_CHANNELS` order), degrees, shape (15,).

        Args:
            rng: the noise stream (`EncoderConfig.noise_deg`); None reads without noise (quantized still).
        """
        states = p.getJointStates(self.body, self._encoder_joints, physicsClientId=self.client)
        deg = [math.degrees(s[0]) for s in states]
        cfg = self.config.encoder
        if rng is not None and cfg.noise_deg > 0:
            deg = [d + n for d, n in zip(deg, rng.normal(0.0, cfg.noise_deg, len(deg)).tolist())]
        if cfg.levels:
            top = cfg.levels - 1
            deg = [lo + step * min(max(round((d - lo) / step), 0), top)
                   for d, lo, step in zip(deg, self._encoder_lower_deg, self._encoder_step_deg)]
        return np.array(deg)

    def sensed_angles_rad(self, enc_deg: np.ndarray) -> dict[str, float]:
        """What the robot knows of its joint angles (rad): the 15 encoder channels (deg, `ENCODER_CHANNELS`
        order), the position motors' own angles for the joints they drive stiffly, and 0 for the fixed middle_0."""
        q = {c: math.radians(v) for c, v in zip(ENCODER_CHANNELS, enc_deg)}
        for motor in MOTORS:
            if motor not in VOLTAGE_MOTORS and motor not in ELASTIC_MOTORS:
                for joint, ratio in COUPLING[motor]:
                    q[joint] = self.position_targets[motor] * ratio
        q.update({j: 0.0 for j in UNACTUATED})
        return q

    def finger_link_pose(self, finger: str, k: int, q_rad: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics from joint angles: world position (3,) m and rotation (3, 3) of link `<finger>_<k>`.

        With `sensed_angles_rad(...)` this is the hand's pose as the robot computes it from its encoders (iCub
        does the same with iKin); with `joint_positions()` it equals PyBullet's link pose.
        """
        return self.finger_link_poses(finger, q_rad, k)[k]

    def finger_link_poses(self, finger: str, q_rad: dict[str, float],
                          up_to: int = 3) -> list[tuple[np.ndarray, np.ndarray]]:
        """`finger_link_pose` of links `<finger>_0` .. `<finger>_<up_to>` in one pass down the chain: each link's
        pose is computed once (the same arithmetic, so the same bits, as one `finger_link_pose` call per link)."""
        pos, rot = self._base_pose
        out = []
        for j in range(up_to + 1):
            name = f"{finger}_{j}"
            xyz, r0 = self._origins[name]
            c, s = math.cos(q_rad[name]), math.sin(q_rad[name])
            pos = pos + rot @ xyz
            rot = rot @ r0 @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            out.append((pos, rot))
        return out

    def fingertip_reach_m(self, finger: str) -> float:
        """An upper bound (m) on the distance from a finger's proximal flexion axis to any point of its fingertip's
        collision shapes, whatever its distal joints' angles: the distances from the proximal joint to the next two
        joints (the kinematic table), plus each shape's extent about the fingertip link's origin (its offset, which
        PyBullet gives from the link's inertial frame, plus that frame's offset, plus half a capsule's length and
        its radius, or a sphere's radius, or a box's full diagonal). Turning the proximal joint by a moves every
        point of the fingertip by at most this times a (the presentation search, `HandEnv.clear_of_hand`)."""
        arm = sum(float(np.linalg.norm(self._origins[f"{finger}_{k}"][0])) for k in (2, 3))
        tip = self.fingertip_links[finger]
        inertial = float(np.linalg.norm(p.getDynamicsInfo(self.body, tip, physicsClientId=self.client)[3]))
        extent = 0.0
        for shape in p.getCollisionShapeData(self.body, tip, physicsClientId=self.client):
            kind, dims, pos = shape[2], shape[3], shape[5]
            if kind == p.GEOM_CAPSULE or kind == p.GEOM_CYLINDER:
                size = 0.5 * dims[0] + dims[1]
            elif kind == p.GEOM_SPHERE:
                size = dims[0]
            elif kind == p.GEOM_BOX:
                size = float(np.linalg.norm(dims))  # whether PyBullet gives half or full extents
            else:
                raise SimulationError(f"fingertip_reach_m: fingertip shape of type {kind} has no bound here")
            extent = max(extent, float(np.linalg.norm(pos)) + size)
        return arm + inertial + extent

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
