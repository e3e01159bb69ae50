"""The hand's settings: the proximal DC motor model, the elastic tendons, the hall-effect encoders, and the
actuation and contact settings that hold them (`HandConfig`), with units in every field name.

`workbench.sim.hand` re-exports every name here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from workbench.core.errors import ConfigError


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

