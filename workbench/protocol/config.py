"""What determines a trial besides its object, condition and seed: the protocol's settings (`ProtocolConfig`) and
everything else a trial is configured by (`TrialConfig`), with units in every field name.

Kept apart from the protocol that runs them, so that the settings files (`workbench.protocol.settings`) and the
protocol read one definition without importing each other. The environment (`workbench.sim.env`) takes only what
it needs, an `EnvConfig`, which `TrialConfig.env` builds (and the gymnasium adapter its `TrialConfig.pinch_task`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Literal

from workbench.protocol.controllers import ForceControllerConfig, GripControllerConfig, PositionPinchConfig
from workbench.core.errors import ConfigError
from workbench.objects.catalog import catalog_file
from workbench.sim.env import EnvConfig
from workbench.sim.pinch_task import PinchTaskConfig
from workbench.sim.presentation import OperatorConfig
from workbench.sim.world import WorldConfig


@dataclass(frozen=True)
class ProtocolConfig:
    """Timings, grip strengths and thresholds of the exploratory protocol.

    The iCub code uses stabilize 4 s, squeeze 4 s, proximal closure 3 s and distal closure 4 s; the simulated
    hand settles faster (force loop: about 0.2 s, object position: about 1 s), so the phases are shorter (a
    trial is about 7 s simulated), except the paper's 3 s wait while squeezing and the code's 1 s tactile
    window after it.

    Attributes:
        control_period_s: controller period (s).
        contact_threshold_n: a fingertip is in contact when its force estimate exceeds this (N).
        approach_duty: proximal motors' duty cycle while closing on the object.
        approach_timeout_s: no contact on both fingers by then -> status "no_contact" (s).
        touch_force_n: force set-point of a finger that touched first, while the other still closes (N).
        grip_init_n: the stabilization grip strength (N), the minimum that holds every object of the set: the
            370 g potted meat can at friction 0.6 slips below m g / (2 mu) = 3.0 N per fingertip, and the force
            estimate reads a true force up to 11 % high (2.22 N for a 2 N push), so a 3.4 N set-point may be a
            true 3.06 N; 4 N (at least 3.6 N true) keeps a margin above slip, as human precision grips do
            (Johansson & Westling 1984, Exp Brain Res 56:550), and raises the pads' torsional friction, which
            keeps a long can from swinging about the pinch axis (docs/holding.md).
        grip_squeeze_n: the squeezing grip strength (N).
        operator_grip_n: the operator's hand holds the object with at most its weight plus this force (N).
        release_after_s: the operator lets go this long after both fingertips first touch, once the grip is
            closing on the object (s).
        grip_ramp_s: time to raise the grip from the touch force to the stabilization grip (s).
        stabilize_s: duration of the stabilization phase (s): the operator's hold (`release_after_s`), the
            references' move (`reference_move_s`), and 0.5 s for the object to settle before Theta_grasp_init
            is read (the iCub code stabilizes for 4 s, METHOD.md).
        reference_move_s: duration of the minimum-jerk moves of alpha_o^r and Theta_np (s), which begin once
            the operator has let go: moved while the operator still held the object, the fingertips slid over
            it instead of carrying it, to where the touch line left the friction cone (the rubber duck, the
            strawberry: dropped in the stabilized condition on placements the benchmark held, docs/holding.md).
        squeeze_ramp_s: time to raise the grip to the squeeze value (s).
        squeeze_wait_s: the paper's wait before reading the taxels (s).
        tau_window_s: tau is the mean of the thumb's and middle's taxel reads over this window, which follows
            the wait, at the squeeze grip (s; 0: the one read at the end of the wait). The iCub code does this:
            its object-recognition task averages the raw taxel data over `ml.tactileDataCollectionTime` = 1 s
            after the 3 s squeeze (robotology/tactile-control, ControlTask.cpp, state TACTILE_DATA_COLLECTION;
            METHOD.md's "squeeze 4 s"). 51 reads at the 20 ms period cut the 1-count white noise to 0.14
            counts; baseline offsets and drift stay.
        wrap_s: the longest the wrap lasts, both stages, before Theta_wrap is read (s). The wrap follows the
            iCub controller's two stages (`WrapStop`): proximal closure (at most wrap_s - wrap_distal_s = 0.6 s;
            the index touches within it in 100 % of the ok trials) then distal closure. Kept at 1 s: a 1.6 s wrap
            (to let a free little finger reach its range; before the lead cap of `wrap_press_n`) dropped 16 of
            60 trials against 4 (docs/method.md).
        wrap_distal_s: the longest the distal closure lasts (s). 0.4 s lets the index distal pair close up to 34 deg
            (3 rad/s through q/2) and leaves the stall rule 17 of its 20 ticks to judge a stall.
        wrap_press_n: the most a wrapping finger presses beyond what its encoders read, at the pad's centre (N).
            In the distal closure a closing motor's target leads the encoders by at most this press, and a
            stalled finger's motor is set back to what the encoders read plus it (`wrap_press_rad`), so that the
            tendon's spring stops pressing with k x (target lag). 1 N, a quarter of the 4 N grip: 0.30 deg of
            distal joint lag through k = 3 N m/rad and the 15.6 mm lever, with which a free joint still closes at
            up to 75 deg/s against its tendon damper (k x lag / c), far above the stall threshold. The
            encoders' noise and step make it good to about +-0.6 N. Without it 3 of 6 sponge trials were pushed
            out of the pinch in the wrap (docs/method.md).
        wrap_duty: index proximal duty cycle while the index closes, in both stages (a third of it once it has
            stopped).
        wrap_ring_little_duty: the voltage that bounds the ring+little motor's torque in the wrap, as a duty cycle
            (its stall torque, `MotorModelConfig.stall_torque_n_m`, times this; `Hand.limit_torque`). The iCub
            code drives that motor through the whole enclosure at a constant PWM of 300 where its force loop
            saturates at 2666 (robotology/tactile-control, `ml.handEnclosureRingLittleJointPwm`,
            `control.lowPidMaxSatLim`); at this workbench's 0.8 saturation duty that is 0.8 * 300 / 2666 = 0.09,
            0.059 N m at the motor. Unbounded, the servo went on loading the ring's tendons while the little
            finger was still closing, up to 3.6 N on the gelatin box, and pushed it out of the pinch
            (docs/holding.md). The same motor as the proximal ones is assumed (its stall torque).
        stall_speed_deg_s: a wrapping finger has stalled when none of its three encoders moved faster than this
            over the last `stall_ticks` control ticks (deg/s). 20 deg/s is about a third of the slowest free
            closing speed (ring and little joints: wrap_speed_rad_s / 3 = 57 deg/s), and over 3 ticks (60 ms) it
            is a 1.2 deg move, 3.4 quantization steps and 4 standard deviations of the difference of two noisy
            readings (sqrt(2) * sqrt(0.18^2 + 0.35^2/12) = 0.29 deg): a still finger reads as still, a closing one
            never does.
        stall_ticks: the window of the stall rule, in control ticks; the rule is not applied in the wrap's first
            `stall_ticks` ticks, while the fingers start moving.
        drop_distance_m: object further than this from where it was grasped -> "dropped" (m).
        unstable_speed_m_s: object faster than this when a feature is recorded -> "unstable" (m/s).
        record_series: keep the time series sampled at the control period.
        high_level: the object-position controller on (the paper). Off (an ablation, `workbench ablate`): fixed
            set-points, both fingertip forces at the grip strength, alpha_o uncontrolled.
        pinch: "force": the fingertip force loops (the paper); "position" (an ablation): the proximal motors
            position-controlled instead (`controllers.PositionPinchConfig`), no force feedback and no alpha_o
            control.
        benchmark_theta_np: where the benchmark holds Theta_np: "contact" (the paper: the configuration at first
            contact) or "model_mean" (an ablation: the stable-grasp model's mean, so that the benchmark differs
            from the stabilizer in alpha_o^r only).
        reference_move_start: when the references' move (`reference_move_s`) begins: "release" (protocol 8: once
            the operator has let go, `release_after_s` into the stabilization) or "contact" (an ablation,
            `workbench ablate --variants move_at_contact`: at the stabilization's start, while the operator
            still holds the object).
    """

    control_period_s: float = 0.02
    contact_threshold_n: float = 0.15
    approach_duty: float = 0.12
    approach_timeout_s: float = 2.0
    touch_force_n: float = 0.3
    grip_init_n: float = 4.0
    grip_squeeze_n: float = 6.0
    operator_grip_n: float = 3.0
    release_after_s: float = 0.4
    grip_ramp_s: float = 0.3
    stabilize_s: float = 1.9
    reference_move_s: float = 1.0
    squeeze_ramp_s: float = 0.3
    squeeze_wait_s: float = 3.0
    tau_window_s: float = 1.0
    wrap_s: float = 1.0
    wrap_distal_s: float = 0.4
    wrap_press_n: float = 1.0
    wrap_duty: float = 0.2
    wrap_ring_little_duty: float = 0.09
    wrap_speed_rad_s: float = 3.0
    stall_speed_deg_s: float = 20.0
    stall_ticks: int = 3
    drop_distance_m: float = 0.04
    unstable_speed_m_s: float = 0.05
    high_level: bool = True
    pinch: Literal["force", "position"] = "force"
    benchmark_theta_np: Literal["contact", "model_mean"] = "contact"
    reference_move_start: Literal["release", "contact"] = "release"

    def __post_init__(self) -> None:
        positive = ("control_period_s", "contact_threshold_n", "approach_timeout_s", "grip_init_n",
                    "grip_squeeze_n", "stabilize_s", "squeeze_wait_s", "wrap_s", "wrap_distal_s", "drop_distance_m",
                    "unstable_speed_m_s", "wrap_speed_rad_s", "stall_speed_deg_s")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError.out_of_range(name, v, "a finite value > 0")
        for name in ("approach_duty", "wrap_duty", "wrap_ring_little_duty"):
            if not 0 < getattr(self, name) <= 1:
                raise ConfigError.out_of_range(name, getattr(self, name), "in (0, 1]")
        if not isinstance(self.high_level, bool):
            raise ConfigError.out_of_range("high_level", self.high_level, "True or False")
        if self.pinch not in ("force", "position"):
            raise ConfigError.out_of_range("pinch", self.pinch, "'force' or 'position'")
        if self.benchmark_theta_np not in ("contact", "model_mean"):
            raise ConfigError.out_of_range("benchmark_theta_np", self.benchmark_theta_np,
                                           "'contact' or 'model_mean'")
        if self.reference_move_start not in ("release", "contact"):
            raise ConfigError.out_of_range("reference_move_start", self.reference_move_start,
                                           "'release' or 'contact'")
        if not (isinstance(self.stall_ticks, int) and self.stall_ticks >= 1):
            raise ConfigError.out_of_range("stall_ticks", self.stall_ticks, "an integer >= 1")
        if not (isinstance(self.tau_window_s, (int, float)) and math.isfinite(self.tau_window_s)
                and self.tau_window_s >= 0):
            raise ConfigError.out_of_range("tau_window_s", self.tau_window_s, "a finite value >= 0 (s)")
        if not (math.isfinite(self.wrap_press_n) and self.wrap_press_n >= 0):
            raise ConfigError.out_of_range("wrap_press_n", self.wrap_press_n, "a finite value >= 0")
        if self.wrap_distal_s >= self.wrap_s:
            raise ConfigError(f"wrap_distal_s={self.wrap_distal_s} must be < wrap_s={self.wrap_s}: the proximal "
                              "closure needs the rest")
        if self.grip_squeeze_n < self.grip_init_n:
            raise ConfigError(f"grip_squeeze_n={self.grip_squeeze_n} must be >= grip_init_n={self.grip_init_n}")

    @property
    def reference_move_delay_s(self) -> float:
        """When the references' move begins, from the stabilization's start (s): `reference_move_start`."""
        return self.release_after_s if self.reference_move_start == "release" else 0.0


@dataclass(frozen=True)
class TrialConfig:
    """Everything that determines a trial's outcome besides the object, condition and seed.

    `workbench config` prints every field as TOML; `--config FILE.toml` sets any of them (`workbench.protocol.settings`).

    Attributes:
        world: the scene: physics, foam softness, the hand, the tactile sensors.
        protocol: the exploratory protocol's timings, grips and thresholds.
        operator: how the operator places the object.
        force: the fingertip force loops.
        grip: the object-position loop.
        stable_grasp_model: path of the stable-grasp GMM (JSON); unset: data/stable_grasp/gmm.json.
        catalog: a user catalog folder or its catalog.json, extending the built-in objects (stored as the absolute
            path of the file); unset: the built-in objects only.
    """

    world: WorldConfig = field(default_factory=WorldConfig)
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    operator: OperatorConfig = field(default_factory=OperatorConfig)
    force: ForceControllerConfig = field(default_factory=ForceControllerConfig)
    grip: GripControllerConfig = field(default_factory=GripControllerConfig)
    position_pinch: PositionPinchConfig = field(default_factory=PositionPinchConfig)  # used by pinch="position"
    stable_grasp_model: str | None = None
    catalog: str | None = None

    def __post_init__(self) -> None:
        for name in ("stable_grasp_model", "catalog"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, str) and value.strip()):
                raise ConfigError.out_of_range(name, value, "a path (a non-empty string) or None")
        if self.catalog is not None:  # the absolute file, so that worker processes and Ray tasks find the same one
            object.__setattr__(self, "catalog", str(catalog_file(self.catalog)))

    @property
    def env(self) -> EnvConfig:
        """What the environment needs of these settings (`HandEnv(config.env)`): the scene, the operator, the
        control period, the operator's grip margin and the grips its presentation is judged at."""
        pc = self.protocol
        return EnvConfig(world=self.world, operator=self.operator, control_period_s=pc.control_period_s,
                         operator_grip_n=pc.operator_grip_n, grip_init_n=pc.grip_init_n,
                         grip_squeeze_n=pc.grip_squeeze_n, catalog=self.catalog)

    @property
    def pinch_task(self) -> PinchTaskConfig:
        """The gymnasium adapter's task at these settings' thresholds (`workbench.sim.gym.HandGymEnv`)."""
        pc = self.protocol
        return PinchTaskConfig(contact_threshold_n=pc.contact_threshold_n, release_after_s=pc.release_after_s,
                               drop_distance_m=pc.drop_distance_m)

    def to_dict(self) -> dict:
        return asdict(self)
