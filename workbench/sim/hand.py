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

The wiring (motors, couplings, encoder channels, kinematic table) is `workbench.sim.hand_joints`, the settings
`workbench.sim.hand_config`; both are re-exported here.

Frames: the hand's base link `r_hand` is the palm; fingers extend along -x, the palm faces -y, and the finger
joints flex about their local z (positive = closing). All angles in radians inside; encoders in degrees.
"""

from __future__ import annotations

import math

import numpy as np

from workbench.core import paths
from workbench.core.bullet import pybullet as p
from workbench.core.errors import ConfigError, SimulationError
from workbench.sim.hand_config import EncoderConfig, HandConfig, MotorModelConfig, TendonConfig
from workbench.sim.hand_joints import (COUPLING, ELASTIC_MOTORS, ENCODER_CHANNELS, FINGERS, FINGERTIP_LINK, MOTORS,
                                       PALM_CENTER_M, PHALANX_JOINTS, UNACTUATED, VOLTAGE_MOTORS, Finger, joint_origins)

__all__ = ["COUPLING", "ELASTIC_MOTORS", "ENCODER_CHANNELS", "FINGERS", "FINGERTIP_LINK", "MOTORS", "PALM_CENTER_M",
           "PHALANX_JOINTS", "UNACTUATED", "VOLTAGE_MOTORS", "EncoderConfig", "Finger", "Hand", "HandConfig",
           "MotorModelConfig", "TendonConfig"]


#: (joint, motor, ratio) of the joints a position motor drives stiffly (not through tendons), in `MOTORS` order
_STIFF_JOINTS = tuple((joint, motor, ratio) for motor in MOTORS if motor not in VOLTAGE_MOTORS
                      and motor not in ELASTIC_MOTORS for joint, ratio in COUPLING[motor])
_UNACTUATED_ZERO = {j: 0.0 for j in UNACTUATED}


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
        self._origins = joint_origins()
        # the palm's link frame, where loadURDF put it (getBasePositionAndOrientation gives its centre of mass)
        self._base_pose = (np.array(base_position_m, dtype=float),
                           np.array(p.getMatrixFromQuaternion(base_orientation_xyzw)).reshape(3, 3))
        # the first step down each finger's chain that does not depend on its angle, computed once with the same
        # expressions `finger_link_poses` applies (so the same bits): link 0's position and the base rotation
        # times its fixed rotation
        base_pos, base_rot = self._base_pose
        self._chain_start = {}
        for finger in FINGERTIP_LINK:
            xyz, r0 = self._origins[f"{finger}_0"]
            self._chain_start[finger] = (base_pos + base_rot @ xyz, base_rot @ r0)
        self._chain_stacks: dict = {}  # fingers -> their links' stacked fixed offsets and rotations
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
        # min/max: np.clip's float, without its dispatch (the controllers command at every tick)
        self._command_list[i] = min(max(float(command), -1.0), 1.0)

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
        self.position_targets[motor] = min(max(float(q_rad), lo), hi)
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
        """The 15 hall-effect encoder channels (`ENCODER_CHANNELS` order), degrees, shape (15,).

        Args:
            rng: the noise stream (`EncoderConfig.noise_deg`); None reads without noise (quantized still).
        """
        states = p.getJointStates(self.body, self._encoder_joints, physicsClientId=self.client)
        cfg = self.config.encoder
        if rng is not None and cfg.noise_deg > 0:
            deg = [math.degrees(s[0]) + n for s, n in zip(states, rng.normal(0.0, cfg.noise_deg, len(states)).tolist())]
        else:
            deg = [math.degrees(s[0]) for s in states]
        if cfg.levels:
            top = cfg.levels - 1
            deg = [lo + step * min(max(round((d - lo) / step), 0), top)
                   for d, lo, step in zip(deg, self._encoder_lower_deg, self._encoder_step_deg)]
        return np.array(deg)

    def sensed_angles_rad(self, enc_deg: np.ndarray) -> dict[str, float]:
        """What the robot knows of its joint angles (rad): the 15 encoder channels (deg, `ENCODER_CHANNELS`
        order), the position motors' own angles for the joints they drive stiffly, and 0 for the fixed middle_0."""
        q = {c: math.radians(v) for c, v in zip(ENCODER_CHANNELS, np.asarray(enc_deg, dtype=float).tolist())}
        targets = self.position_targets
        for joint, motor, ratio in _STIFF_JOINTS:
            q[joint] = targets[motor] * ratio
        q.update(_UNACTUATED_ZERO)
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
        pos, rot_r0 = self._chain_start[finger]  # pos + rot @ xyz and rot @ r0 of link 0, once
        out = []
        rz = np.eye(3)  # the joint's rotation about its z, filled in place (a nested-list array costs more)
        for j in range(up_to + 1):
            name = f"{finger}_{j}"
            c, s = math.cos(q_rad[name]), math.sin(q_rad[name])
            rz[0, 0], rz[0, 1], rz[1, 0], rz[1, 1] = c, -s, s, c
            if j:
                xyz, r0 = self._origins[name]
                pos = pos + rot @ xyz
                rot = rot @ r0 @ rz
            else:
                rot = rot_r0 @ rz
            out.append((pos, rot))
        return out

    def fingers_link_poses(self, fingers: tuple[str, ...],
                           q_rad: dict[str, float]) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
        """`finger_link_poses` of links 0..3 of several fingers at once: finger -> [(position (3,) m, rotation
        (3, 3))] per link. The fingers' chains go down together as stacked matrix products, which numpy computes
        one matrix at a time with the same routine as a single product: the same bits as one `finger_link_poses`
        per finger, in fewer calls (`HandEnv.observe` computes the thumb's and the middle finger's at every tick).
        """
        stacks = self._chain_stacks.get(fingers)
        if stacks is None:
            start_pos = np.stack([self._chain_start[f][0] for f in fingers])
            start_rot = np.stack([self._chain_start[f][1] for f in fingers])
            links = [(np.stack([self._origins[f"{f}_{j}"][0] for f in fingers])[:, :, None],
                      np.stack([self._origins[f"{f}_{j}"][1] for f in fingers])) for j in (1, 2, 3)]
            stacks = self._chain_stacks[fingers] = (start_pos, start_rot, links)
        pos, rot, links = stacks
        n = len(fingers)
        rz = np.zeros((n, 3, 3))
        rz[:, 2, 2] = 1.0
        out: dict[str, list] = {f: [] for f in fingers}
        for j in range(4):
            for i, f in enumerate(fingers):
                a = q_rad[f"{f}_{j}"]
                c, s = math.cos(a), math.sin(a)
                rz[i, 0, 0], rz[i, 0, 1], rz[i, 1, 0], rz[i, 1, 1] = c, -s, s, c
            if j:
                xyz, r0 = links[j - 1]
                pos = pos + (rot @ xyz)[:, :, 0]
                rot = rot @ r0 @ rz
            else:
                rot = rot @ rz
            for i, f in enumerate(fingers):
                out[f].append((pos[i], rot[i]))
        return out

    def fingertip_reach_m(self, finger: str) -> float:
        """An upper bound (m) on the distance from a finger's proximal flexion axis to any point of its fingertip's
        collision shapes, whatever its distal joints' angles: the distances from the proximal joint to the next two
        joints (the kinematic table), plus each shape's extent about the fingertip link's origin (its offset, which
        PyBullet gives from the link's inertial frame, plus that frame's offset, plus half a capsule's length and
        its radius, or a sphere's radius, or a box's full diagonal). Turning the proximal joint by a moves every
        point of the fingertip by at most this times a (the presentation search, `presentation.clear_of_hand`)."""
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
