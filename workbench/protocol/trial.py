"""One exploratory trial, end to end (paper, Section IV-B): open, place, approach, stabilize, squeeze, wrap.

    result = run_trial("tennis_ball", "stabilized", seed=3)

Conditions: "stabilized" runs the full stabilizer (the stable-grasp model sets alpha_o^r and Theta_np from d);
"benchmark" is the paper's: the model is off, alpha_o^r is the object position when both fingers first touch and
Theta_np stays at the configuration of that moment. Low- and high-level controllers run in both.

The controllers run at `control_period_s` (20 ms, as on the robot); the physics steps at 2 ms in between.
Every random draw (the operator's placement, sensor noise) comes from streams spawned from `seed`.

The robot decides only on its sensors: fingertip force estimates and taxel centroids, encoders, its motors' own
angles. Ground truth (object pose and speed, solver contact forces) sets only status labels and recordings;
docs/method.md lists each place.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import numpy as np
import pandas as pd

from workbench.core.errors import ConfigError
from workbench.protocol.config import ProtocolConfig, TrialConfig
from workbench.protocol.controllers import ForceController, GripController, min_jerk
from workbench.protocol.features import (
    ENCODER_CHANNELS,
    GRASP_CHANNELS,
    TAU,
    THETA_GRASP_FIN,
    THETA_GRASP_INIT,
    THETA_WRAP,
    WRAP_CHANNELS,
)
from workbench.protocol.holding import LOST_FORCE_N, HoldCheck, TrialFailed
from workbench.protocol.results import CONDITIONS, TrialResult
from workbench.protocol.series import Tick, series_row
from workbench.protocol.stable_grasp import OUTPUT_MOTORS, StableGraspModel, model_sha256
from workbench.protocol.wrap import RATIO, WRAP_FINGERS, WRAP_PRESS_LEVER_M, WrapStop, wrap_press_rad
from workbench.sim.env import PINCH_FINGERS, HandEnv, PhysicsDiverged
from workbench.sim.hand import MOTORS

#: Bumped whenever the protocol's behaviour changes, so that a resumed collection never mixes versions.
PROTOCOL_VERSION = 8

#: The public names, with those of the wrap (`workbench.protocol.wrap`), the hold checks
#: (`workbench.protocol.holding`) and the tick (`workbench.protocol.series`) that callers import from here.
__all__ = [
    "LOST_FORCE_N", "PROTOCOL_VERSION", "RATIO", "WRAP_FINGERS", "WRAP_PRESS_LEVER_M", "ProtocolConfig",
    "ScriptedProtocol", "Tick", "TrialConfig", "TrialFailed", "WrapStop", "provenance", "run_trial", "wrap_press_rad",
]


def provenance(config: TrialConfig) -> dict:
    """What determines a trial's result beyond its config: the protocol version and the stable-grasp model.

    The model's entry is the first 16 hex digits of `model_sha256` (the form collection manifests have always
    recorded, which a resume compares), or "missing" if its file cannot be read."""
    digest = model_sha256(config.stable_grasp_model)
    return {"protocol_version": PROTOCOL_VERSION,
            "stable_grasp_model_sha256": digest[:16] if digest is not None else "missing"}


class ScriptedProtocol:
    """The paper's exploratory protocol as a scripted policy over a `HandEnv`: one method per phase.

        env = HandEnv(config.env)
        protocol = ScriptedProtocol(env, "stabilized", config=config)
        protocol.run("tennis_ball", seed=3)     # raises TrialFailed with a status when the trial ends early
        protocol.features                        # the 45 features of an ok trial

    `run_trial` is the usual entry point; this class is for callers that go on with the held object (the
    demonstrations, the bench) or watch it (`on_tick`).

    Args:
        env: the environment (reused across trials: each `run` resets it).
        condition: "stabilized" or "benchmark".
        config: the trial's settings (default: those the env was built from, else `TrialConfig()`); its `env`
            must be the env's config.
        record_series: keep one row per control tick in `rows`.
        on_tick: called as on_tick(tick) at every control tick (live viewers), with a `Tick`: its time, phase and
            series row, the phases ended and the features read so far, the hand's and the object's poses.
        targets: (alpha_ref_rad, {motor: rad}) overriding both conditions' targets (demonstrations).
        stop_after: end the protocol after this phase (e.g. "stabilize").

    Attributes (after `run`): phase, phase_end (phase -> end time, s), features, extras, rows, placement,
    alpha_target (rad), f_ref (finger -> N), grasp_centre (m), hold (the trial's `HoldCheck`), counts (the
    sensing counters, `counters()`).
    """

    def __init__(self, env: HandEnv, condition: str, *, config: TrialConfig | None = None,
                 record_series: bool = False, on_tick: Callable[[Tick], None] | None = None, targets=None,
                 stop_after: str | None = None):
        if condition not in CONDITIONS:
            raise ConfigError(f"unknown condition {condition!r}; expected one of {', '.join(CONDITIONS)}")
        config = config or (env.source_config if isinstance(env.source_config, TrialConfig) else TrialConfig())
        if config.env != env.config:
            raise ConfigError("ScriptedProtocol: the env was built with another EnvConfig than the trial's config.env")
        self.env = env
        self.condition = condition
        self.cfg = config
        self.pc = config.protocol
        self.record = record_series
        self.on_tick = on_tick
        self.targets = targets
        self.stop_after = stop_after
        self.dt_ctrl = env.dt_ctrl_s
        self.model = (StableGraspModel.load(config.stable_grasp_model)
                      if condition == "stabilized" and targets is None else None)
        self._start()

    def _start(self) -> None:
        config = self.cfg
        self.rows: list[dict] = []
        self.force_ctl = {f: ForceController(config.force) for f in PINCH_FINGERS}
        self.grip_ctl = GripController(config.grip)
        self.phase = "open"
        self.phase_end: dict[str, float] = {}
        self.features: dict[str, float] = {}
        self.extras: dict[str, float] = {}
        self.placement = None
        # controller state shown in the series
        self.f_ref = {f: 0.0 for f in PINCH_FINGERS}
        self.alpha_ref = math.nan
        self.grip_ref = 0.0
        self.hold = HoldCheck(self.env, self.pc, self.dt_ctrl)
        # the sensing counters (`counters`): fallback patches and pad-centre stand-ins among the reads decided on
        self.counts = {"tactile_fallbacks": 0, "no_contact_reads": 0}
        self.made_up_geometry = False
        self._pinched = False  # both fingertips have touched: from here on alpha_o and d come from their reads

    def counters(self) -> dict[str, float]:
        """How much of what the trial decided on the sensors did not measure (the dataset's `x_tactile_fallbacks`,
        `x_no_contact_reads`, `x_made_up_geometry`; docs/dataset.md).

        Returns:
            {"tactile_fallbacks": reads of a fingertip the controller used whose force went on the fallback patch
            (the solver reported force where the geometry found no intrusion; `workbench.sim.tactile`, step 3),
            "no_contact_reads": reads of the thumb or the middle fingertip after both first touched that summed to
            0 counts, so that the pad centre stood in for the contact point (`HandEnv._contact_point`),
            "made_up_geometry": 1.0 if such a pad-centre alpha_o or d steered the hand (the object-position
            controller, or the targets set at contact), else 0.0}.
        """
        return {"tactile_fallbacks": float(self.counts["tactile_fallbacks"]),
                "no_contact_reads": float(self.counts["no_contact_reads"]),
                "made_up_geometry": float(self.made_up_geometry)}

    @property
    def hand(self):
        return self.env.hand

    # -- sensing ---------------------------------------------------------------------------------------------
    def sense(self) -> dict:
        """Read the sensors (`HandEnv.observe`): taxels and force estimates, encoders (deg, `ENCODER_CHANNELS`
        order), contact points, alpha_o and d, as a dict for the phases."""
        # the controllers need thumb and middle, the wrap also index, ring and little; the others only for a
        # recorded or watched trial, from their own noise streams
        control = PINCH_FINGERS + (WRAP_FINGERS if self.phase == "wrap" else ())
        fingertips = self.env.world.fingertips
        # the control reads come first in `observe`; the watched ones only read the other fingertips
        before = [fingertips[f].fallbacks for f in control]
        obs = self.env.observe(control, watched=self.record or self.on_tick is not None)
        self.counts["tactile_fallbacks"] += sum(fingertips[f].fallbacks - n for f, n in zip(control, before))
        # a fingertip read with no counts: its contact point is the pad centre (`HandEnv._contact_point`)
        pad_centre = tuple(f for f in PINCH_FINGERS if not obs.taxels_counts[f].sum() > 0)
        if self._pinched:
            self.counts["no_contact_reads"] += len(pad_centre)
        return {"taxels": obs.taxels_counts, "force": obs.force_n, "enc": obs.encoders_deg,
                "contact": dict(zip(PINCH_FINGERS, obs.contact_m)), "alpha": obs.object_position_rad,
                "d": obs.pinch_width_m, "motors": dict(zip(MOTORS, obs.motor_positions_rad.tolist())),
                "pad_centre": pad_centre}

    def command(self, motor: str, value: float) -> None:
        """Latch one motor's command (duty cycle or angle, `HandEnv.command`)."""
        self.env.command({motor: value})

    # -- stepping --------------------------------------------------------------------------------------------
    def tick(self, s: dict) -> None:
        """Record the series row for this control tick (and call `on_tick`), then advance one control period."""
        if self.record or self.on_tick is not None:
            row = series_row(self.env, s, phase=self.phase, f_ref=self.f_ref, alpha_ref=self.alpha_ref,
                             grip_ref=self.grip_ref)
            if self.record:
                self.rows.append(row)
            if self.on_tick is not None:
                self.on_tick(Tick(time_s=self.env.time_s, phase=self.phase, row=row, phase_end_s=dict(self.phase_end),
                                  features=dict(self.features), frame=self.env.frame()))
        try:
            self.env.step()
        except PhysicsDiverged as exc:
            raise TrialFailed("physics_error", str(exc)) from None

    def end_phase(self) -> None:
        self.phase_end[self.phase] = self.env.time_s

    @property
    def grasp_centre(self) -> np.ndarray | None:
        """The object's position (m) when both fingertips first touched it (`HoldCheck.grasp_centre`)."""
        return self.hold.grasp_centre

    def check_held(self, s: dict) -> None:
        """The object left the hand: raises TrialFailed("dropped") (`HoldCheck.check_held`)."""
        self.hold.check_held(s["force"], self.phase)

    def object_speed_m_s(self) -> float:
        """Ground truth: the object's mean speed over the last 0.1 s (0 before enough ticks)."""
        return self.hold.object_speed_m_s()

    def check_still(self, what: str) -> None:
        """The object must not drift when `what` is read: raises TrialFailed("unstable") (`HoldCheck.check_still`)."""
        self.hold.check_still(what, self.phase)

    # -- control ---------------------------------------------------------------------------------------------
    def pinch_control(self, s: dict, alpha_ref: float, grip: float) -> None:
        if self.pc.pinch == "position":  # ablation: a position-controlled pinch, no force or alpha_o feedback
            self._position_pinch(grip)
            self.alpha_ref, self.grip_ref = alpha_ref, grip
            return
        if self.pc.high_level:
            self.made_up_geometry |= bool(s["pad_centre"])  # alpha_o of a pad centre steers the grip
            f_th, f_mid = self.grip_ctl.step(alpha_ref, s["alpha"], grip, self.dt_ctrl)
        else:  # ablation: fixed set-points
            f_th = f_mid = grip
        self.f_ref = {"thumb": f_th, "middle": f_mid}
        self.alpha_ref, self.grip_ref = alpha_ref, grip
        for f in PINCH_FINGERS:
            self.command(f"{f}_proximal", self.force_ctl[f].step(self.f_ref[f], s["force"][f], self.dt_ctrl))

    def _position_pinch(self, grip: float) -> None:
        """Each proximal motor servoed to its angle at the first pinch command plus the closure that would press
        a rigid object with the grip strength (`PositionPinchConfig`)."""
        q = self.env.motor_positions()
        if not hasattr(self, "_pinch_q0"):
            cfg = self.cfg.position_pinch
            self._pinch_q0 = {f: q[f"{f}_proximal"] for f in PINCH_FINGERS}
            self._pinch_pid = {f: cfg.controller() for f in PINCH_FINGERS}
        closure = self.cfg.position_pinch.closure_rad(grip, self.cfg.world.hand.motor)
        self.f_ref = {f: grip for f in PINCH_FINGERS}
        for f in PINCH_FINGERS:
            duty = self._pinch_pid[f].step(self._pinch_q0[f] + closure, q[f"{f}_proximal"], self.dt_ctrl)
            self.command(f"{f}_proximal", duty)

    @staticmethod
    def encoders(s: dict, channels) -> np.ndarray:
        """The named channels of the encoder reading of `s` (from `sense()`), degrees."""
        enc = dict(zip(ENCODER_CHANNELS, s["enc"]))
        return np.array([enc[c] for c in channels])

    # -- phases ----------------------------------------------------------------------------------------------
    def run(self, object_key: str, seed: int) -> None:
        """Reset the env with this object and seed, then run the phases (`stop_after` ends early).

        Raises:
            TrialFailed: the trial ended early; its status says why (the phase's state is kept).
        """
        self._start()
        self.present(object_key, seed)
        self.approach()
        self.stabilize()
        if self.stop_after == "stabilize":
            return
        self.squeeze()
        self.wrap()

    def present(self, object_key: str, seed: int) -> None:
        """Phases 1 and 2, open and place: the env's reset (the hand opens, the operator presents the object)."""
        _, info = self.env.reset(object_key=object_key, seed=seed, observe=False)
        self.extras["presentation_move_m"] = info["presentation_move_m"]
        self.extras["presentation_antipodal"] = float(info["presentation_antipodal"])
        self.placement = info["placement"]
        self.phase_end["open"] = info["opened_s"]
        self.phase = "place"
        self.end_phase()

    def approach(self) -> None:
        """Phase 3: close thumb and middle until both touch; a finger that touched holds a light force. Then the
        targets of the stabilization are set (condition, stable-grasp model)."""
        pc, hand, w = self.pc, self.hand, self.env
        self.phase = "approach"
        touched = {f: False for f in PINCH_FINGERS}
        t0 = w.time_s
        while True:
            s = self.sense()
            for f in PINCH_FINGERS:
                if not touched[f] and s["force"][f] > pc.contact_threshold_n:
                    touched[f] = True
                    self.force_ctl[f].reset(pc.approach_duty)
                if touched[f]:
                    self.f_ref[f] = pc.touch_force_n
                    self.command(f"{f}_proximal", self.force_ctl[f].step(pc.touch_force_n, s["force"][f],
                                                                              self.dt_ctrl))
                else:
                    self.f_ref[f] = 0.0
                    self.command(f"{f}_proximal", pc.approach_duty)
            if all(touched.values()):
                break
            if w.time_s - t0 > pc.approach_timeout_s:
                missing = [f for f in PINCH_FINGERS if not touched[f]]
                gaps = ", ".join(f"{f} {1000 * self.env.gap_m(f):.0f} mm from it" for f in missing)
                raise TrialFailed("no_contact", f"{' and '.join(missing)} found no contact in "
                                                f"{pc.approach_timeout_s:.1f} s of approach ({gaps})")
            self.tick(s)
        self.end_phase()
        # contact: the operator lets go once the grip closes (release_after_s into stabilize)
        self.hold.grasp_centre = w.object_position_m()
        alpha_contact, d_contact = s["alpha"], s["d"]
        self._pinched = True
        self.made_up_geometry |= bool(s["pad_centre"])  # the targets are set from this read's alpha_o and d
        motors = self.env.motor_positions()
        theta_np_contact = {m: motors[m] for m in OUTPUT_MOTORS}
        self.extras.update({"alpha_contact_rad": alpha_contact, "d_contact_m": d_contact})
        if self.targets is not None:
            alpha_target, theta_target = self.targets
        elif self.model is not None:
            pred = self.model.predict(d_contact)
            alpha_target, theta_target = pred.alpha_ref_rad, pred.theta_np_rad
        elif self.pc.benchmark_theta_np == "model_mean":  # ablation: the benchmark with the model's mean Theta_np
            alpha_target = alpha_contact
            theta_target = StableGraspModel.load(self.cfg.stable_grasp_model).output_mean().theta_np_rad
        else:
            alpha_target, theta_target = alpha_contact, theta_np_contact
        for f in PINCH_FINGERS:
            self.force_ctl[f].reset(hand.commands[0 if f == "thumb" else 2])
        self.grip_ctl.reset()
        self._contact = (alpha_contact, theta_np_contact)
        self.alpha_target, self.theta_target = alpha_target, theta_target

    def stabilize(self) -> None:
        """Phase 4: the grip rises to the stabilization grip; the operator lets go; then the references move from
        their contact values to the targets (minimum jerk). Reads Theta_grasp_init."""
        pc, w = self.pc, self.env
        alpha_contact, theta_np_contact = self._contact
        alpha_target, theta_target = self.alpha_target, self.theta_target
        self.phase = "stabilize"
        t0 = w.time_s
        while w.time_s - t0 < pc.stabilize_s - 1e-9:
            # the references move once the operator has let go: moved against the operator's hold, the
            # fingertips slide over the held object instead of carrying it
            a = min_jerk(w.time_s - t0 - pc.reference_move_delay_s, pc.reference_move_s)
            for m in OUTPUT_MOTORS:
                self.command(m, theta_np_contact[m] + a * (theta_target[m] - theta_np_contact[m]))
            s = self.sense()
            self.check_held(s)
            alpha_ref = alpha_contact + a * (alpha_target - alpha_contact)
            grip = pc.touch_force_n + min_jerk(w.time_s - t0, pc.grip_ramp_s) * (pc.grip_init_n - pc.touch_force_n)
            self.pinch_control(s, alpha_ref, grip)
            if w.time_s - t0 >= pc.release_after_s:
                w.release()
            self.tick(s)
        s = self.sense()
        self.check_held(s)
        w.release()
        self.check_still("Theta_grasp_init")
        self.features.update(zip(THETA_GRASP_INIT, self.encoders(s, GRASP_CHANNELS)))
        self.extras.update({"alpha_stabilized_rad": s["alpha"], "d_stabilized_m": s["d"],
                            "alpha_target_rad": alpha_target})
        self.extras.update({f"{m}_target_rad": float(v) for m, v in theta_target.items()})
        self.end_phase()

    def squeeze(self) -> None:
        """Phase 5: the grip rises to the squeeze value and is held for the paper's wait, then for the iCub
        code's tactile collection window, over which tau is averaged (`ProtocolConfig.tau_window_s`). Reads tau
        and Theta_grasp_fin."""
        pc, w, alpha_target = self.pc, self.env, self.alpha_target
        self.phase = "squeeze"
        t0 = w.time_s
        window_start = pc.squeeze_ramp_s + pc.squeeze_wait_s
        tau_sum, tau_reads = np.zeros(len(TAU)), 0
        while True:
            s = self.sense()
            self.check_held(s)
            if w.time_s - t0 >= window_start - 1e-9:  # the reads of the window, the last one included
                tau_sum += np.concatenate([s["taxels"]["thumb"], s["taxels"]["middle"]])
                tau_reads += 1
            if w.time_s - t0 >= window_start + pc.tau_window_s - 1e-9:
                break
            grip = pc.grip_init_n + min_jerk(w.time_s - t0, pc.squeeze_ramp_s) * (pc.grip_squeeze_n - pc.grip_init_n)
            self.pinch_control(s, alpha_target, grip)
            self.tick(s)
        self.check_still("tau")
        self.features.update(zip(TAU, tau_sum / tau_reads))
        self.features.update(zip(THETA_GRASP_FIN, self.encoders(s, GRASP_CHANNELS)))
        self.extras.update({"alpha_squeezed_rad": s["alpha"], "d_squeezed_m": s["d"],
                            "f_thumb_squeezed_n": s["force"]["thumb"], "f_middle_squeezed_n": s["force"]["middle"]})
        self.end_phase()

    def wrap(self) -> None:
        """Phase 6: the wrap, in the iCub controller's two stages (WrapStop): proximal closure, then distal
        closure. Reads Theta_wrap."""
        pc, hand, w, alpha_target = self.pc, self.hand, self.env, self.alpha_target
        self.phase = "wrap"
        t0 = w.time_s
        stop = WrapStop(pc, self.dt_ctrl)
        motors = self.env.motor_positions()
        ring_little, index_distal = motors["ring_little"], motors["index_distal"]
        ch = {c: i for i, c in enumerate(ENCODER_CHANNELS)}
        tendon = hand.config.tendon
        step = pc.wrap_speed_rad_s * self.dt_ctrl

        def reading(enc, joints):  # the motor angle the most closed of these joints reads, through its ratio
            return max(math.radians(enc[ch[j]]) / RATIO[j] for j in joints)

        def advance(target, joints, enc):  # one step closed, leading what the encoders read by at most the press
            cap = reading(enc, joints) + wrap_press_rad(pc, tendon, RATIO[joints[0]])
            return max(target, min(target + step, cap))

        index_pair, fingers = ("index_2", "index_3"), {f: tuple(f"{f}_{k}" for k in (1, 2, 3)) for f in WRAP_FINGERS}
        # the ring+little motor presses with at most the torque of the iCub code's enclosure voltage
        w.limit_torque("ring_little", pc.wrap_ring_little_duty * hand.config.motor.stall_torque_n_m)
        for stage, t_end in (("proximal", pc.wrap_s - pc.wrap_distal_s), ("distal", pc.wrap_s)):
            if stage == "distal":
                stop.start_distal()
            while w.time_s - t0 < t_end - 1e-9 and any(stop.closing.values()):
                s = self.sense()
                self.check_held(s)
                self.pinch_control(s, alpha_target, pc.grip_squeeze_n)
                enc = s["enc"]
                stalled = stop.update(enc, s["force"])
                # index: the proximal motor pushes while the finger closes (in stage 2 too: a light duty alone
                # lets the curling distal pair's reaction roll the finger open), a light touch once it stopped
                closing = stop.closing["index"]
                self.command("index_proximal", pc.wrap_duty if closing else pc.wrap_duty / 3.0)
                if closing and stage == "proximal":
                    index_distal += step  # the distal pair follows the proximal closure, as before the stages
                elif closing:
                    index_distal = advance(index_distal, index_pair, enc)
                elif "index" in stalled:
                    # set back to where the encoders say the distal pair stands, plus the bounded press
                    index_distal = reading(enc, index_pair) + wrap_press_rad(pc, tendon, 0.5)
                self.command("index_distal", index_distal)
                # ring+little: one motor through elastic tendons; it goes on while either finger closes (stage 2:
                # leading each closing finger's most closed joint by at most the press)
                open_fingers = [f for f in ("ring", "little") if stop.closing[f]]
                if open_fingers and stage == "proximal":
                    ring_little += step
                elif open_fingers:
                    ring_little = min(advance(ring_little, fingers[f], enc) for f in open_fingers)
                elif stalled & {"ring", "little"} and stage == "distal":
                    ring_little = reading(enc, fingers["ring"] + fingers["little"]) + wrap_press_rad(pc, tendon, 1 / 3)
                self.command("ring_little", ring_little)
                self.tick(s)
        s = self.sense()
        self.check_held(s)
        self.features.update(zip(THETA_WRAP, self.encoders(s, WRAP_CHANNELS)))
        self.extras.update({f"wrap_touch_{f}": float(stop.touched[f]) for f in WRAP_FINGERS})
        self.extras.update({f"wrap_stall_{f}": float(stop.reason[f] == "stall") for f in WRAP_FINGERS})
        self.extras["wrap_time_s"] = float(w.time_s - t0)
        # ground truth, for the recording only: did the finger's links end up touching the object?
        contact_force = w.info()["contact_force_n"]
        self.extras.update({f"wrap_contact_{f}": float(contact_force[f] > 0.0) for f in WRAP_FINGERS})
        self.end_phase()


_THREAD = threading.local()


def _thread_env(config: TrialConfig) -> HandEnv:
    """This thread's reusable headless HandEnv for `config` (the previous one is closed when the config
    changes)."""
    env = getattr(_THREAD, "env", None)
    if env is not None and env.config != config.env:
        env.close()
        env = None
    if env is None or env.world.client < 0:
        env = _THREAD.env = HandEnv(config.env)
    return env


def run_trial(object_key: str, condition: str, seed: int, *, config: TrialConfig | None = None,
              record_series: bool = False, gui: bool = False, on_tick: Callable[[Tick], None] | None = None,
              env: HandEnv | None = None) -> TrialResult:
    """Run one trial and return its result.

    A physics failure or a lost object never raises: the result's status says what happened. Bad arguments
    (unknown object or condition, invalid settings) raise `WorkbenchError`s.

    Args:
        object_key: catalog key of the object.
        condition: "stabilized" or "benchmark".
        seed: seeds every random draw of the trial.
        config: the trial's settings (defaults: `TrialConfig()`, or the env's).
        record_series: keep the time series (one row per control tick) in `result.series`.
        gui: open PyBullet's own GUI window (needs a display).
        on_tick: called as on_tick(tick) at every control tick (for live viewers), with a `Tick` (its time, phase
            and series row, the phases ended and the features read so far, the hand's and the object's poses).
        env: run in this environment (reset for the trial, left open: one client reused across trials gives
            bit-identical results, tests/test_env.py); None: a new one, closed at the end. Its config must be
            `config.env`.
    """
    wall0 = time.perf_counter()
    own = env is None and gui
    if env is None:
        # one client and hand per thread, reused across trials (a reset rebuilds the scene as a fresh client has
        # it: the same results, bit for bit, tests/test_env.py), so a worker process does not start a client and
        # load the hand for every trial
        env = HandEnv((config or TrialConfig()).env, gui=True) if gui else _thread_env(config or TrialConfig())
    elif config is not None and config.env != env.config:
        raise ConfigError("run_trial: the env was built with another config than the trial's; build a HandEnv "
                          "with this config")
    try:
        trial = ScriptedProtocol(env, condition, config=config, record_series=record_series, on_tick=on_tick)
        status, message = "ok", ""
        try:
            trial.run(object_key, seed)
        except TrialFailed as exc:
            status, message = exc.status, str(exc)
            trial.end_phase()
        sim_time, step_time = env.time_s, env.world.step_wall_s
    finally:
        if own:
            env.close()
    placement = trial.placement
    return TrialResult(
        object_key=object_key, condition=condition, seed=int(seed), status=status, message=message,
        features=dict(trial.features) if status == "ok" else {},
        placement=placement.as_dict() if placement is not None else {},
        phase_end_s=dict(trial.phase_end), wall_time_s=time.perf_counter() - wall0, sim_time_s=sim_time,
        step_time_s=step_time, extras={**trial.extras, **trial.counters()},
        series=pd.DataFrame(trial.rows) if record_series else None,
    )
