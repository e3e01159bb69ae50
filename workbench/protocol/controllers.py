"""The grasp stabilizer's low and high-level controllers (paper, Section II-A; Regoli et al. 2016).

- `PID`: a discrete PID with output saturation and anti-windup (the integrator freezes while the output is
  saturated in the direction of the error), derivative on the measurement (no kick on set-point steps).
- `ForceController`: low level, one per finger (thumb, middle): fingertip force estimate (N) -> the proximal
  motor's voltage-like command (PWM duty, -1..1).
- `GripController`: high level: a PID on the object position alpha_o whose output u (N) splits the force
  set-points so that the grip strength g = (f_th + f_mid)/2 is kept: f_th* = g - u/2, f_mid* = g + u/2
  (docs/method.md#grip-split, from the iCub controller code). Set-points are kept above `min_force_n` so neither finger lets go;
  when that clamp bites, the other set-point moves by the same amount so that their mean stays g.

Both run at the control period (20 ms on the real robot) while the physics steps at 1 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from workbench.core.errors import ConfigError
from workbench.sim.object_position import object_position_rad  # alpha_o: the scene's geometry, sensed


@dataclass(frozen=True)
class PIDConfig:
    """Gains and limits of a PID controller; units depend on the loop (see the users of this class).

    Attributes:
        kp: proportional gain (output per unit error).
        ki: integral gain (output per unit error per second).
        kd: derivative gain (output per unit error rate, seconds).
        output_min: lower output saturation.
        output_max: upper output saturation.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    output_min: float = -math.inf
    output_max: float = math.inf

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError.out_of_range(name, v, "a finite gain >= 0")
        if not self.output_min < self.output_max:
            raise ConfigError(f"invalid PID limits: output_min={self.output_min} must be < "
                              f"output_max={self.output_max}")


class PID:
    """Discrete PID: u = kp e + ki integral(e) - kd d(measurement)/dt, saturated, with anti-windup."""

    def __init__(self, config: PIDConfig):
        self.config = config
        self.reset()

    def reset(self, integral: float = 0.0) -> None:
        self.integral = float(integral)
        self._last_measurement: float | None = None
        self.output = 0.0

    def step(self, reference: float, measurement: float, dt: float) -> float:
        """One control update; returns the saturated output."""
        if not dt > 0:
            raise ConfigError.out_of_range("dt", dt, "> 0 s")
        c = self.config
        error = reference - measurement
        deriv = 0.0 if self._last_measurement is None else (measurement - self._last_measurement) / dt
        self._last_measurement = measurement
        candidate = self.integral + error * dt
        unsat = c.kp * error + c.ki * candidate - c.kd * deriv
        out = min(max(unsat, c.output_min), c.output_max)
        # Anti-windup: integrate only when not pushing further into saturation.
        if out == unsat or (unsat > c.output_max and error < 0) or (unsat < c.output_min and error > 0):
            self.integral = candidate
        self.output = out
        return out


@dataclass(frozen=True)
class ForceControllerConfig:
    """Low-level fingertip force loop (per finger).

    The iCub code's gains (Kp 4.8, Ki 10.6, Kd 0) are in PWM units per compensated taxel count; here the error
    is in newtons and the output a duty cycle, so the gains are re-tuned for this hand's motor model:
    a 1 N step settles in about 0.2 s without overshoot above 15 % (tests/test_controllers.py).

    Attributes:
        kp_per_n: duty cycle per newton of force error.
        ki_per_n_s: duty cycle per newton-second of integrated error.
        kd_s_per_n: duty cycle per newton/second of force rate.
        max_duty: output saturation (|u| <= max_duty, fraction of the full PWM range).
    """

    kp_per_n: float = 0.08
    ki_per_n_s: float = 2.0
    kd_s_per_n: float = 0.0
    max_duty: float = 0.8

    def pid(self) -> PIDConfig:
        return PIDConfig(kp=self.kp_per_n, ki=self.ki_per_n_s, kd=self.kd_s_per_n,
                         output_min=-self.max_duty, output_max=self.max_duty)


class ForceController:
    """One finger's force loop: force set-point and estimate (N) -> proximal motor duty cycle."""

    def __init__(self, config: ForceControllerConfig = ForceControllerConfig()):
        if not 0 < config.max_duty <= 1:
            raise ConfigError.out_of_range("max_duty", config.max_duty, "in (0, 1]")
        self.config = config
        self.pid = PID(config.pid())

    def reset(self, duty: float = 0.0) -> None:
        """Start from a given duty cycle (bumpless transfer from an open-loop command)."""
        ki = self.config.ki_per_n_s
        self.pid.reset(integral=duty / ki if ki > 0 else 0.0)

    def step(self, force_ref_n: float, force_n: float, dt_s: float) -> float:
        return self.pid.step(force_ref_n, force_n, dt_s)


@dataclass(frozen=True)
class GripControllerConfig:
    """High-level loop on the object position alpha_o (rad) -> force split u (N).

    The iCub code's gains (Kp 30, Ki 0.5, Kd 0.8) act on its own units, so the gains are designed here from a
    measured response of this hand, by relay feedback (Astrom and Hagglund, "Automatic tuning of simple
    regulators with specifications on phase and amplitude margins", Automatica 20(5), 1984):
    docs/scripts/relay_autotune.py (removed from the tree after commit dbd7cb9; `git checkout dbd7cb9 --
    docs/scripts/relay_autotune.py` restores it) replaces this loop by a relay u = +-1.5 N on the sign of the alpha_o error in
    one stabilized trial per object and reads the limit cycle of the squeeze. Over the 30 objects the ultimate
    gain Ku = 4h / (pi a) is 36-135 N/rad (median 88; 10th percentile 66.2) and the ultimate period Tu 0.08-0.46 s
    (median 0.12 s: a few 20 ms ticks, the force loops' lag and the control period). The gains follow the
    Tyreus-Luyben rule (Luyben, "Simple method for tuning SISO controllers in multivariable systems", I&EC
    Process Des. Dev. 25(3), 1986; a gain margin near 2.2, less overshoot than Ziegler-Nichols) on the 10th
    percentile Ku and the median Tu: Kp = Ku / 2.2, Ti = 2.2 Tu, Td = Tu / 6.3. The loop also has a lower bound:
    below about Kp 20 N/rad the object drifts between the force-controlled fingers faster than the loop corrects
    it (each fingertip's force estimate is within +-15 % of its true force, depending on where the contact sits
    on the pad, so equal set-points need not balance the true forces) and alpha_o swings slowly by 10-25 deg (docs/method.md, "The object-position
    loop's gains").

    Attributes:
        kp_n_per_rad: force split per radian of position error (66.2 / 2.2).
        ki_n_per_rad_s: force split per radian-second (Kp / Ti, Ti = 0.264 s).
        kd_n_s_per_rad: force split per radian/second (Kp Td, Td = 0.019 s).
        max_split_n: |u| limit (N).
        min_force_n: lowest fingertip force set-point (N), so that neither finger loses the object.
    """

    kp_n_per_rad: float = 30.1
    ki_n_per_rad_s: float = 114.0
    kd_n_s_per_rad: float = 0.57
    max_split_n: float = 3.0
    min_force_n: float = 0.3

    def pid(self) -> PIDConfig:
        return PIDConfig(kp=self.kp_n_per_rad, ki=self.ki_n_per_rad_s, kd=self.kd_n_s_per_rad,
                         output_min=-self.max_split_n, output_max=self.max_split_n)


def split_setpoints(grip_n: float, u_n: float, min_force_n: float = 0.0) -> tuple[float, float]:
    """Force set-points (thumb, middle) in N with mean `grip_n` and difference `u_n` (middle - thumb).

    When a set-point would drop below `min_force_n`, u is reduced so that both stay above it; the mean stays g.
    """
    if grip_n < min_force_n:
        raise ConfigError.out_of_range("grip_n", grip_n, f">= min_force_n = {min_force_n} N")
    half = min(abs(u_n) / 2.0, grip_n - min_force_n)
    half = math.copysign(half, u_n)
    return grip_n - half, grip_n + half


class GripController:
    """alpha_o feedback -> thumb and middle force set-points that keep the grip strength."""

    def __init__(self, config: GripControllerConfig = GripControllerConfig()):
        self.config = config
        self.pid = PID(config.pid())

    def reset(self) -> None:
        self.pid.reset()

    def step(self, alpha_ref_rad: float, alpha_rad: float, grip_n: float, dt_s: float) -> tuple[float, float]:
        u = self.pid.step(alpha_ref_rad, alpha_rad, dt_s)
        return split_setpoints(grip_n, u, self.config.min_force_n)


@dataclass(frozen=True)
class PositionPinchConfig:
    """The position-controlled pinch of the ablation `pinch="position"` (`workbench ablate`): no force feedback.

    Each proximal motor is servoed by a proportional loop on its angle to its angle at the first pinch command
    plus a closure. The closure is what would press a rigid object with the grip strength g that the force
    loops would ask for: a stalled motor at duty u presses the fingertip with u * stall_torque / lever, and the
    loop's duty is kp * error, so closure = g * lever / (kp * stall_torque). On a rigid object the pinch force
    is then the force loops' set-point; on a compliant one the finger sinks in and presses less, which is what a
    pinch without force feedback does. No integral term: it would wind the duty up against a rigid object.

    Attributes:
        kp_duty_per_rad: duty cycle per radian of position error (8: full duty at 7 deg, a stiff servo).
        kd_duty_s_per_rad: duty cycle per radian/second of motor speed (the back-EMF already damps).
        max_duty: output saturation.
        lever_m: fingertip distance from the proximal joint (m), the MotorModelConfig's 65 mm.
    """

    kp_duty_per_rad: float = 8.0
    kd_duty_s_per_rad: float = 0.0
    max_duty: float = 0.8
    lever_m: float = 0.065

    def __post_init__(self) -> None:
        if not self.kp_duty_per_rad > 0:
            raise ConfigError.out_of_range("kp_duty_per_rad", self.kp_duty_per_rad, "> 0")
        if not self.kd_duty_s_per_rad >= 0:
            raise ConfigError.out_of_range("kd_duty_s_per_rad", self.kd_duty_s_per_rad, ">= 0")
        if not 0 < self.max_duty <= 1:
            raise ConfigError.out_of_range("max_duty", self.max_duty, "in (0, 1]")
        if not 0 < self.lever_m < 0.2:
            raise ConfigError.out_of_range("lever_m", self.lever_m, "in (0, 0.2) m")

    def closure_rad(self, grip_n: float, motor) -> float:
        """The set-point's closure beyond the first pinch angle (rad) for a grip strength (N) and a
        `hand.MotorModelConfig`."""
        return float(grip_n * self.lever_m / (self.kp_duty_per_rad * motor.stall_torque_n_m))

    def controller(self) -> PID:
        return PID(PIDConfig(kp=self.kp_duty_per_rad, ki=0.0, kd=self.kd_duty_s_per_rad,
                             output_min=-self.max_duty, output_max=self.max_duty))


def min_jerk(t: float, duration: float) -> float:
    """Minimum-jerk interpolation factor in [0, 1] at time t of a move of the given duration."""
    if duration <= 0 or t >= duration:
        return 1.0
    if t <= 0:
        return 0.0
    s = t / duration
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
