"""One trial end to end, per condition; determinism; failures are never silently valid rows."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from workbench.commands.cli import main
from workbench.core.errors import ConfigError, UnknownObjectError
from workbench.protocol.features import ENCODER_CHANNELS, FEATURE_COLUMNS, THETA_WRAP
from workbench.protocol.trial import ProtocolConfig, ScriptedProtocol, TrialConfig, WrapStop, run_trial
from workbench.protocol.results import PHASES
from workbench.sim.env import HandEnv
from workbench.sim.world import World, WorldConfig


@pytest.fixture(scope="module")
def stab_trial():
    return run_trial("tennis_ball", "stabilized", 3, record_series=True)


@pytest.fixture(scope="module")
def bench_trial():
    return run_trial("tennis_ball", "benchmark", 3, record_series=True)


@pytest.mark.parametrize("name", ["stab_trial", "bench_trial"])
@pytest.mark.slow
def test_full_trial_gives_45_finite_features_in_phase_order(name, request):
    r = request.getfixturevalue(name)
    assert r.status == "ok", r.message
    v = r.feature_vector()
    assert v.shape == (45,) and np.all(np.isfinite(v))
    assert list(r.phase_end_s) == list(PHASES)
    ends = [r.phase_end_s[p] for p in PHASES]
    assert ends == sorted(ends) and ends[-1] == pytest.approx(r.sim_time_s)
    assert r.phase_end_s["squeeze"] - r.phase_end_s["stabilize"] >= 3.0  # the paper's 3 s wait
    # taxels are counts, encoders degrees within the joints' range
    assert all(0 <= r.features[c] <= 255 for c in FEATURE_COLUMNS if c.startswith("tau_"))
    assert all(-25 <= r.features[c] <= 95 for c in FEATURE_COLUMNS if c.endswith("_deg"))
    assert max(r.features[c] for c in FEATURE_COLUMNS if c.startswith("tau_thumb")) > 0
    assert max(r.features[c] for c in FEATURE_COLUMNS if c.startswith("tau_middle")) > 0


@pytest.mark.slow
def test_series_is_sampled_at_the_control_period_and_tracks_the_grip(stab_trial):
    s = stab_trial.series
    dt = np.diff(s["t_s"].to_numpy())
    np.testing.assert_allclose(dt, 0.02, atol=1e-9)
    squeeze = s[s["phase"] == "squeeze"].tail(50)
    # the grip strength holds its set-point through the squeeze (force loop settled)
    assert squeeze["grip_n"].mean() == pytest.approx(squeeze["grip_ref_n"].mean(), rel=0.1)
    assert set(s["phase"]) >= {"approach", "stabilize", "squeeze", "wrap"}


@pytest.mark.slow
def test_tau_is_the_mean_of_the_reads_of_the_squeezes_tactile_window(monkeypatch):
    from workbench.protocol.features import TAU
    from workbench.protocol.trial import ScriptedProtocol

    reads = []
    sense = ScriptedProtocol.sense

    def recording_sense(self):
        s = sense(self)
        if self.phase == "squeeze":
            reads.append((self.env.time_s, np.concatenate([s["taxels"]["thumb"], s["taxels"]["middle"]])))
        return s

    monkeypatch.setattr(ScriptedProtocol, "sense", recording_sense)
    r = run_trial("tennis_ball", "stabilized", 5)
    assert r.status == "ok", r.message
    pc = ProtocolConfig()
    start = r.phase_end_s["stabilize"] + pc.squeeze_ramp_s + pc.squeeze_wait_s
    window = np.array([v for t, v in reads if t >= start - 1e-9])
    assert len(window) == round(pc.tau_window_s / 0.02) + 1  # 51 reads at the 20 ms period, both ends included
    assert r.phase_end_s["squeeze"] == pytest.approx(start + pc.tau_window_s)
    tau = np.array([r.features[c] for c in TAU])
    np.testing.assert_allclose(tau, window.mean(axis=0), rtol=0, atol=1e-9)
    assert np.abs(window - window.mean(axis=0)).max() > 0.5  # the reads differ (noise): tau is not one read


@pytest.mark.slow
def test_conditions_differ_only_in_the_stable_grasp_model(stab_trial, bench_trial):
    # the same seed gives the same placement in both conditions
    assert stab_trial.placement == bench_trial.placement
    # benchmark: the reference is the contact-time object position
    assert bench_trial.extras["alpha_target_rad"] == pytest.approx(bench_trial.extras["alpha_contact_rad"])
    # stabilized: the GMM sets another target
    assert stab_trial.extras["alpha_target_rad"] != pytest.approx(stab_trial.extras["alpha_contact_rad"], abs=1e-3)


@pytest.mark.slow
def test_same_seed_is_bit_identical_and_another_seed_differs(stab_trial):
    again = run_trial("tennis_ball", "stabilized", 3, record_series=True)
    np.testing.assert_array_equal(again.feature_vector(), stab_trial.feature_vector())
    assert again.series.equals(stab_trial.series)
    other = run_trial("tennis_ball", "stabilized", 4)
    assert other.placement != stab_trial.placement


@pytest.mark.slow
def test_failed_trial_is_never_a_valid_row():
    cfg = TrialConfig(protocol=ProtocolConfig(approach_timeout_s=0.05))
    r = run_trial("golf_ball", "benchmark", 0, config=cfg)
    assert r.status == "no_contact" and "no contact" in r.message
    assert r.features == {}
    row = r.to_row()
    assert all(math.isnan(row[c]) for c in FEATURE_COLUMNS)


def test_the_stable_grasp_models_hash_is_one_digest_in_the_manifest_and_in_every_report(tmp_path):
    import hashlib

    from workbench.learning.provenance import stable_grasp_digest
    from workbench.protocol.stable_grasp import DEFAULT_MODEL, model_sha256
    from workbench.protocol.trial import provenance

    for model in (None, tmp_path / "gmm.json"):
        if model is not None:
            model.write_text('{"columns": []}\n')
        cfg = TrialConfig(stable_grasp_model=None if model is None else str(model))
        expected = hashlib.sha256(open(model or DEFAULT_MODEL, "rb").read()).hexdigest()
        assert model_sha256(model) == expected
        assert stable_grasp_digest(cfg)["sha256"] == expected  # the reports: all 64 hex digits
        assert provenance(cfg)["stable_grasp_model_sha256"] == expected[:16]  # the manifests: the first 16
    gone = TrialConfig(stable_grasp_model=str(tmp_path / "absent.json"))
    assert model_sha256(tmp_path / "absent.json") is None and stable_grasp_digest(gone)["sha256"] is None
    assert provenance(gone)["stable_grasp_model_sha256"] == "missing"


@pytest.mark.slow
def test_the_sensing_counters_count_fallback_patches_and_pad_centre_reads_and_mark_what_steered(monkeypatch):
    import workbench.sim.tactile as tactile_module
    from workbench.sim.tactile import Fingertip

    plain = run_trial("golf_ball", "benchmark", 0)
    assert plain.ok
    assert {k: plain.extras[k] for k in ("tactile_fallbacks", "no_contact_reads", "made_up_geometry")} == \
        {"tactile_fallbacks": 0.0, "no_contact_reads": 0.0, "made_up_geometry": 0.0}
    row = plain.to_row()
    assert row["x_tactile_fallbacks"] == 0.0 and row["x_made_up_geometry"] == 0.0

    # an object the fingertips have no geometry of: every touch goes on the fallback patch; an unrecorded trial
    # reads only the fingertips it decides on, so the counter equals the patch's calls
    calls = []
    original_patch = tactile_module.fallback_loads
    monkeypatch.setattr(tactile_module, "fallback_loads", lambda *a, **k: calls.append(1) or original_patch(*a, **k))
    original_add = World.add_object

    def add_without_geometry(self, spec, **kwargs):
        body = original_add(self, spec, **kwargs)
        del self.object_geometry[body]
        return body

    monkeypatch.setattr(World, "add_object", add_without_geometry)
    blind = run_trial("golf_ball", "benchmark", 0)
    assert len(calls) > 0 and blind.extras["tactile_fallbacks"] == len(calls)
    monkeypatch.setattr(World, "add_object", original_add)

    # the thumb reads nothing for 0.1 s after the stabilization: five pad-centre reads, and with the object-position
    # controller on, their alpha_o steered the grip; with it off, the same reads are counted but steer nothing
    t0 = plain.phase_end_s["stabilize"] + 0.1
    original_read = Fingertip.read

    for high_level, steered in ((True, 1.0), (False, 0.0)):
        config = TrialConfig(protocol=ProtocolConfig(high_level=high_level))
        env = HandEnv(config.env)  # a first episode keeps the env's fingertips: the thumb's is this one
        thumb, blanked = env.world.fingertips["thumb"], []

        def read(self, other_body=None, rng=None):
            counts = original_read(self, other_body, rng)
            if self is thumb and t0 <= self.clock() < t0 + 0.1 - 1e-9:
                blanked.append(self.clock())
                return np.zeros_like(counts)
            return counts

        monkeypatch.setattr(Fingertip, "read", read)
        result = run_trial("golf_ball", "benchmark", 0, config=config, env=env)
        env.close()
        monkeypatch.setattr(Fingertip, "read", original_read)
        assert len(blanked) == 5, blanked
        assert result.extras["no_contact_reads"] == 5.0
        assert result.extras["made_up_geometry"] == steered
        assert result.extras["tactile_fallbacks"] == 0.0


def test_bad_arguments_raise_clear_errors():
    with pytest.raises(UnknownObjectError, match="unknown object 'tenis_ball'; known: apple"):
        run_trial("tenis_ball", "stabilized", 0)
    with pytest.raises(ConfigError, match="unknown condition 'stabilised'"):
        run_trial("tennis_ball", "stabilised", 0)
    with pytest.raises(ConfigError, match="grip_init_n"):
        ProtocolConfig(grip_init_n=-1.0)


@pytest.mark.slow
def test_trial_command_prints_json_and_fails_cleanly(capsys, tmp_path):
    assert main(["trial", "--object", "plum", "--condition", "benchmark", "--seed", "1", "--json",
                 "--save", str(tmp_path / "s.parquet")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok" and len(out["features"]) == 45
    assert (tmp_path / "s.parquet").exists()
    assert main(["trial", "--object", "nope"]) == 2
    assert "unknown object 'nope'" in capsys.readouterr().err
    for bad in ("-1", "4294967296"):
        assert main(["trial", "--object", "plum", "--seed", bad]) == 2
        assert f"invalid setting seed={bad}; expected a whole number in [0, 4294967295]" in capsys.readouterr().err
    assert main(["trial", "--object", "plum", "--save", str(tmp_path / "x.txt")]) == 2


# --------------------------------------------------------------------------------------------- ablation switches


@pytest.mark.slow
def test_high_level_off_holds_both_fingertips_at_the_grip_strength():
    r = run_trial("tennis_ball", "stabilized", seed=3, record_series=True,
                  config=TrialConfig(protocol=ProtocolConfig(high_level=False)))
    assert r.ok
    squeeze = r.series[r.series["phase"] == "squeeze"]
    assert np.array_equal(squeeze["f_thumb_ref_n"], squeeze["f_middle_ref_n"])
    assert squeeze["f_thumb_ref_n"].iloc[-1] == pytest.approx(ProtocolConfig().grip_squeeze_n)


@pytest.mark.slow
def test_without_the_force_loops_the_squeeze_force_follows_the_objects_stiffness():
    """The position pinch closes the fingers by the angle that presses with the grip through the cover and the
    tendons (`closure_rad`): the rigid wood cube is pressed harder than that, the soft sponge, into which the
    fingertips sink, less; the force loops press both with the grip. Means of the thumb's force estimate at the
    end of the squeeze over seeds 0-2 (measured on protocol 8: 8.0 against 5.3 N without the loops, 6.2 and 6.1 N
    with them). One trial each, as before, was not enough: over seeds 0-5 the sponge's difference between the
    two pinches ranged from -1.2 to +1.7 N."""
    position = TrialConfig(protocol=ProtocolConfig(pinch="position"))

    def squeezed(key: str, config: TrialConfig | None = None) -> float:
        trials = [run_trial(key, "stabilized", seed=s, config=config) for s in range(3)]
        assert all(t.ok for t in trials), [t.message for t in trials]
        return float(np.mean([t.extras["f_thumb_squeezed_n"] for t in trials]))

    assert squeezed("wood_cube", position) > squeezed("sponge", position) + 1.5
    for key in ("wood_cube", "sponge"):
        assert squeezed(key) == pytest.approx(6.0, abs=0.8)


@pytest.mark.slow
def test_benchmark_with_the_model_mean_theta_np():
    from workbench.protocol.stable_grasp import StableGraspModel

    r = run_trial("apple", "benchmark", seed=2,
                  config=TrialConfig(protocol=ProtocolConfig(benchmark_theta_np="model_mean")))
    mean = StableGraspModel.load().output_mean()
    for motor, value in mean.theta_np_rad.items():
        assert r.extras[f"{motor}_target_rad"] == value
    assert r.extras["alpha_target_rad"] == r.extras["alpha_contact_rad"]  # alpha_o^r stays the benchmark's


def test_ablation_switches_are_validated():
    with pytest.raises(ConfigError, match=r"pinch='torque'.*'force' or 'position'"):
        ProtocolConfig(pinch="torque")
    with pytest.raises(ConfigError, match=r"benchmark_theta_np='mean'"):
        ProtocolConfig(benchmark_theta_np="mean")
    with pytest.raises(ConfigError, match=r"high_level=1"):
        ProtocolConfig(high_level=1)


@pytest.mark.slow
def test_features_do_not_depend_on_recording_or_on_any_ground_truth_the_trial_reads(stab_trial, monkeypatch):
    # stab_trial was recorded (every fingertip read for the series); an unrecorded run must draw the same noise.
    # The trial reads ground truth only to label its status and for recordings (docs/method.md, "What the robot
    # reads"): the object's position for the drop and stillness checks, its recent positions, `info()` (the wrap
    # fingers' true contact), and through the steps the object's pose and speed (PhysicsDiverged). Every one of
    # them returns garbage here from the end of the operator's presentation on (the operator sees the object), the
    # same at every call so that no check fires: no feature may change. The calls are counted, so the patches are
    # known to sit on the path the trial takes.
    from workbench.sim.env import HandEnv

    far = np.array([1e3, -1e3, 1e3])
    calls = {}

    def fake(name, value):
        def read(self, *args, **kwargs):
            calls[name] = calls.get(name, 0) + 1
            return value
        return read

    garbage = {(HandEnv, "object_position_m"): far, (HandEnv, "recent_object_positions_m"): [far] * 20,
               (HandEnv, "info"): {"object_position_m": far, "contact_force_n": {f: 1e9 for f in
                                   ("thumb", "index", "middle", "ring", "little")}},
               (HandEnv, "gap_m"): 1e3,
               (World, "object_pose"): (far, (0.5, 0.5, 0.5, 0.5)), (World, "object_velocity"): (far * 0, far * 0),
               (World, "contact_force_n"): 1e9}
    present = ScriptedProtocol.present

    def present_then_garbage(self, object_key, seed):  # the operator's presentation sees the object (it may)
        present(self, object_key, seed)
        for (owner, name), value in garbage.items():
            monkeypatch.setattr(owner, name, fake(name, value))

    monkeypatch.setattr(ScriptedProtocol, "present", present_then_garbage)
    plain = run_trial("tennis_ball", "stabilized", 3)
    assert plain.ok, plain.message
    np.testing.assert_array_equal(plain.feature_vector(), stab_trial.feature_vector())
    # the hold checks read the position at every tick, the stillness check the recent ones, the wrap info(),
    # every step the object's pose and speed
    assert min(calls.get(n, 0) for n in ("object_position_m", "recent_object_positions_m", "object_pose",
                                          "object_velocity", "info")) >= 1, calls
    assert calls["object_position_m"] > 100 and calls["object_pose"] > 100, calls
    # the recording-only extra does see the garbage: the patch is in force where ground truth is read
    assert plain.extras["wrap_contact_index"] == 1.0


@pytest.mark.slow
def test_encoder_noise_is_drawn_from_the_trial_seed_and_off_with_ideal_sensors(stab_trial):
    ideal = run_trial("tennis_ball", "stabilized", 3, config=TrialConfig(world=WorldConfig(ideal_sensors=True)))
    assert ideal.status == "ok", ideal.message
    v, w = stab_trial.feature_vector(), ideal.feature_vector()
    enc = [i for i, c in enumerate(FEATURE_COLUMNS) if c.endswith("_deg")]
    assert not np.array_equal(v[enc], w[enc])
    step = math.degrees(1.5708) / 255  # noisy encoders read whole steps of the 0..1.5708 rad finger joints
    np.testing.assert_allclose(v[enc] / step, np.round(v[enc] / step), atol=1e-6)
    assert not np.allclose(w[enc] / step, np.round(w[enc] / step), atol=1e-6)


def _enc(**deg):
    e = np.zeros(len(ENCODER_CHANNELS))
    for name, value in deg.items():
        e[ENCODER_CHANNELS.index(name)] = value
    return e


def test_wrap_stops_a_finger_on_its_taxels_or_when_its_encoders_stall():
    pc = ProtocolConfig()
    stop = WrapStop(pc, 0.02)
    rng = np.random.default_rng(0)
    force = {"index": 0.0, "ring": 0.0, "little": 0.0}
    for tick in range(12):
        # index closes at 57 deg/s (the ring+little joints' free speed), ring is blocked (noise only),
        # little touches with its fingertip at tick 5
        noise = rng.normal(0.0, 0.18, 3)
        enc = _enc(index_1=1.15 * tick, index_2=1.15 * tick, ring_1=10 + noise[0], ring_2=12 + noise[1],
                   ring_3=12 + noise[2], little_1=1.15 * tick)
        force["little"] = 0.5 if tick >= 5 else 0.0
        stop.update(enc, force)
        if tick < pc.stall_ticks:
            assert stop.closing["ring"]  # not judged while the fingers start
    assert stop.closing["index"] and stop.reason["index"] == ""
    assert not stop.closing["ring"] and stop.reason["ring"] == "stall"
    assert not stop.closing["little"] and stop.reason["little"] == "taxels"


def test_the_distal_closure_restarts_touched_fingers_and_stops_them_on_a_stall_only():
    pc = ProtocolConfig()
    stop = WrapStop(pc, 0.02)
    force = {"index": 0.5, "ring": 0.5, "little": 0.0}
    stop.update(_enc(little_1=20.0), force)  # stage 1: index and ring touch with their fingertips
    assert stop.reason == {"index": "taxels", "ring": "taxels", "little": ""}
    for tick in range(1, pc.stall_ticks + 1):  # the little finger is blocked: stalls in stage 1
        stop.update(_enc(little_1=20.0), force)
    assert stop.reason["little"] == "stall"
    stop.start_distal()
    assert stop.stage == "distal" and stop.closing == {"index": True, "ring": True, "little": False}
    assert stop.touched == {"index": True, "ring": True, "little": False}
    stalled_at = {}
    for tick in range(12):
        # the taxels go on reading a touch: in stage 2 they stop nobody. The index proximal stands still (it is
        # not judged now: the distal pair is), its distal pair closes at its free speed (86 deg/s: 3 rad/s
        # through q/2) until tick 5; the ring at its own (57 deg/s) until tick 7
        d = 1.72 * min(tick, 5)
        r = 1.15 * min(tick, 7)
        stalled = stop.update(_enc(index_1=30.0, index_2=10 + d, index_3=10 + d, ring_1=r, ring_2=r, ring_3=r,
                                   little_1=20.0), force)
        stalled_at.update({f: tick for f in stalled})
        if tick < 5 + pc.stall_ticks:
            assert stop.closing["index"]
    assert stop.reason == {"index": "stall", "ring": "stall", "little": "stall"}
    # a stall once the window's mean speed is below 20 deg/s: the index's 3-tick window holds no move at tick 8;
    # the ring's one 1.15 deg move in 60 ms is 19 deg/s by tick 9
    assert stalled_at == {"index": 5 + pc.stall_ticks, "ring": 7 + pc.stall_ticks - 1}


def test_a_stalled_fingers_press_is_sized_at_the_pad_through_the_tendon():
    from workbench.sim.hand import TendonConfig
    from workbench.protocol.trial import WRAP_PRESS_LEVER_M, wrap_press_rad

    pc, tendon = ProtocolConfig(), TendonConfig()
    for ratio in (0.5, 1 / 3):
        lag_joint_rad = wrap_press_rad(pc, tendon, ratio) * ratio
        # the joint torque of that lag, over the lever, is the press at the pad
        assert tendon.stiffness_n_m_per_rad * lag_joint_rad / WRAP_PRESS_LEVER_M == pytest.approx(pc.wrap_press_n)
    with pytest.raises(ConfigError, match="wrap_distal_s"):
        ProtocolConfig(wrap_distal_s=1.0)
    with pytest.raises(ConfigError, match="wrap_press_n"):
        ProtocolConfig(wrap_press_n=-1.0)


@pytest.mark.slow
def test_wrap_reads_ring_and_little_apart_and_reports_why_each_finger_stopped(stab_trial):
    x = stab_trial.extras
    for f in ("index", "ring", "little"):
        assert x[f"wrap_touch_{f}"] in (0.0, 1.0) and x[f"wrap_stall_{f}"] in (0.0, 1.0)
        assert f"wrap_contact_{f}" in x  # ground truth, recorded only
    assert 0 < x["wrap_time_s"] <= ProtocolConfig().wrap_s + 1e-9
    assert len({round(stab_trial.features[c], 6) for c in THETA_WRAP}) > 3


@pytest.mark.slow
def test_the_distal_closure_restarts_the_touched_fingers_and_each_ends_on_a_stall(stab_trial):
    # tennis ball, seed 3: the index and the ring touch with their fingertips in the proximal closure; the
    # distal closure restarts them, every finger ends on a stall, and ring and little end apart
    x = stab_trial.extras
    assert x["wrap_touch_index"] == 1.0 and x["wrap_touch_ring"] == 1.0
    assert all(x[f"wrap_stall_{f}"] == 1.0 for f in ("index", "ring", "little"))
    f = stab_trial.features
    ring = [f[f"wrap_ring_{k}_deg"] for k in (1, 2, 3)]
    little = [f[f"wrap_little_{k}_deg"] for k in (1, 2, 3)]
    assert max(abs(a - b) for a, b in zip(ring, little)) >= 0.7


@pytest.mark.slow
def test_the_ring_little_motor_presses_with_at_most_the_enclosure_voltages_torque():
    # ground truth at every wrap tick: the shared motor's six tendons never load it beyond the bound
    # (wrap_ring_little_duty x stall torque), however far its target leads; it does reach the bound once a
    # finger is blocked
    from workbench.sim.env import HandEnv
    from workbench.sim.hand import COUPLING
    from workbench.protocol.trial import ScriptedProtocol

    env = HandEnv()
    hand = env.hand
    bound = ProtocolConfig().wrap_ring_little_duty * hand.config.motor.stall_torque_n_m
    k = hand.config.tendon.stiffness_n_m_per_rad
    loads = []

    def on_tick(tick):
        if tick.phase == "wrap":
            q, q_m = env.hand.joint_positions(), env.hand.motor_positions()["ring_little"]
            loads.append(sum(r * k * (r * q_m - q[j]) for j, r in COUPLING["ring_little"]))

    ScriptedProtocol(env, "stabilized", on_tick=on_tick).run("tennis_ball", 3)
    env.close()
    loads = np.array(loads[1:])  # from the first physics step under the bound on
    assert np.abs(loads).max() <= bound * 1.05
    assert loads.max() >= bound * 0.9

@pytest.mark.slow
def test_a_watched_trial_gives_each_tick_its_row_and_records_the_same_series():
    # a live viewer's on_tick sees every recorded row, in order, and watching changes nothing that is recorded
    import dataclasses

    ticks = []
    recorded = run_trial("tennis_ball", "stabilized", 0, record_series=True)
    watched = run_trial("tennis_ball", "stabilized", 0, record_series=True, on_tick=ticks.append)
    assert recorded.series.equals(watched.series) and recorded.features == watched.features
    assert pd.DataFrame([dict(t.row) for t in ticks]).equals(watched.series)
    assert [t.time_s for t in ticks] == list(watched.series["t_s"])
    assert [t.phase for t in ticks] == list(watched.series["phase"])
    ended = [tuple(t.phase_end_s) for t in ticks]
    assert ended[0] == ("open", "place") and all(a == b[: len(a)] for a, b in zip(ended, ended[1:]))
    assert set(ticks[-1].features) < set(watched.features)  # the wrap's angles come after its last tick
    assert ticks[-1].frame.links.keys() >= {"r_hand"} and ticks[-1].frame.object_pose.shape == (7,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ticks[0].phase = "wrap"
