"""The web UI's logic without a browser: input checks, the trial queue and its playback, the worker process,
the background jobs, and the geometry and figures the panels show.

`scripted_trial` (module level, so the spawned worker can import it) has `run_trial`'s signature and misbehaves
on purpose, chosen by its seed: it crashes the process, raises, or runs a real trial that ends early.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh

from workbench.web import figures, geometry, validation
from workbench.web.geometry import Frame
from workbench.web.background import BatchJob, BatchSpec, EvaluationJob
from workbench.web.stage import PlaybackClock, TrialStage
from workbench.web.trial_worker import TrialRecording, TrialRequest, TrialWorker
from workbench.sim import tactile
from workbench.protocol.controllers import object_position_rad
from workbench.core.errors import ConfigError, DatasetError, UnknownObjectError, WorkbenchError
from workbench.protocol.features import FEATURE_COLUMNS
from workbench.sim.hand import FINGERTIP_LINK
from workbench.objects.catalog import load_catalog
from workbench.protocol.trial import ProtocolConfig, TrialConfig, run_trial

CATALOG = load_catalog()
KNOWN = CATALOG.keys


# ============================================================================================ input checks


@pytest.mark.parametrize("text, message", [
    ("abc", "seed must be a whole number; got 'abc'"),
    ("", "seed must be a whole number; got an empty field"),
    ("3.5", "seed must be a whole number; got '3.5'"),
    ("-1", "seed must be between 0 and 4294967295; got -1"),
    ("4294967296", "seed must be between 0 and 4294967295; got 4294967296"),
])
def test_seed_refused_with_a_message(text, message):
    with pytest.raises(ConfigError) as info:
        validation.parse_seed(text)
    assert str(info.value) == message


def test_seed_and_trials_accepted():
    assert validation.parse_seed(" 42 ") == 42
    assert validation.parse_seed(7) == 7
    assert validation.parse_seed("4090374115") == 4090374115  # a dataset's trial seed
    assert validation.parse_trials("20") == 20


@pytest.mark.parametrize("text", ["0", "-3", "1001"])
def test_trials_out_of_range_refused(text):
    with pytest.raises(ConfigError, match=r"trials must be between 1 and 1000"):
        validation.parse_trials(text)


def test_zero_trials_message_says_what_arrived():
    with pytest.raises(ConfigError) as info:
        validation.parse_trials("0")
    assert str(info.value) == "trials must be between 1 and 1000; got 0"


def test_objects_selection():
    assert validation.parse_objects("all", CATALOG) == KNOWN
    assert validation.parse_objects("tennis_ball, apple", CATALOG) == ("tennis_ball", "apple")
    ycb = validation.parse_objects("ycb", CATALOG)
    assert ycb and all(CATALOG[k].is_ycb for k in ycb)
    with pytest.raises(UnknownObjectError, match=r"unknown object 'tenis_ball'; known: .*tennis_ball"):
        validation.parse_objects("tenis_ball", CATALOG)
    with pytest.raises(ConfigError, match="got nothing"):
        validation.parse_objects("  ", CATALOG)
    with pytest.raises(ConfigError, match="repeated"):
        validation.parse_objects("apple,apple", CATALOG)


def test_object_condition_speed_choices():
    assert validation.parse_object("apple", KNOWN) == "apple"
    with pytest.raises(UnknownObjectError):
        validation.parse_object("banana", KNOWN)
    with pytest.raises(ConfigError, match="unknown condition 'stabilised'; expected one of stabilized, benchmark"):
        validation.parse_condition("stabilised")
    assert validation.parse_speed("as fast as simulated") == math.inf
    assert validation.parse_speed("real time (1x)") == 1.0
    with pytest.raises(ConfigError, match="unknown speed"):
        validation.parse_speed("10x")
    assert validation.parse_batch_conditions("both") == ("stabilized", "benchmark")


def test_dataset_path_checks(tmp_path):
    with pytest.raises(DatasetError, match="type the path"):
        validation.parse_dataset_path("")
    with pytest.raises(DatasetError, match="does not exist"):
        validation.parse_dataset_path(tmp_path / "missing.parquet")
    text = tmp_path / "notes.txt"
    text.write_text("x")
    with pytest.raises(DatasetError, match="is not a .parquet or .csv file"):
        validation.parse_dataset_path(text)
    good = tmp_path / "d.parquet"
    good.write_bytes(b"")
    assert validation.parse_dataset_path("d.parquet", base=tmp_path) == good


def test_workers_limited_to_the_cpus():
    with pytest.raises(ConfigError, match="workers must be between 1 and"):
        validation.parse_workers(str((os.cpu_count() or 1) + 1))


# ============================================================================================ the playback


def test_clock_real_time_pause_resume_and_speed():
    c = PlaybackClock(1.0, now=100.0)
    assert c.sim_time(101.5) == pytest.approx(1.5)
    c.pause(102.0)
    assert c.sim_time(110.0) == pytest.approx(2.0)  # frozen while paused
    c.resume(110.0)
    assert c.sim_time(111.0) == pytest.approx(3.0)  # continues where it stopped
    c.set_speed(4.0, 111.0)
    assert c.sim_time(111.5) == pytest.approx(5.0)  # no jump, then 4x
    c.set_speed(math.inf, 111.5)
    assert c.sim_time(112.0) == math.inf
    c.set_speed(1.0, 112.0, shown_s=6.0)  # back from unpaced: continue from what is shown
    assert c.sim_time(113.0) == pytest.approx(7.0)
    with pytest.raises(ConfigError, match="speed"):
        PlaybackClock(0.0)


def test_a_pause_freezes_what_is_shown_when_the_clock_is_ahead_of_it():
    """Frames due while the simulation lagged, or unpaced playback: pausing must not show frames sent later."""
    c = PlaybackClock(1.0, now=100.0)
    c.pause(105.0, shown_s=2.0)  # 5 s due, 2 s shown: the simulation had sent frames up to 2 s only
    assert c.sim_time(120.0) == pytest.approx(2.0)
    c.resume(120.0)
    assert c.sim_time(121.0) == pytest.approx(3.0)  # continues from the frame it froze on
    c.pause(121.5, shown_s=4.0)  # the clock behind what is shown: it stops at its own time
    assert c.sim_time(130.0) == pytest.approx(3.5)
    unpaced = PlaybackClock(math.inf, now=100.0)
    unpaced.pause(101.0, shown_s=0.7)
    assert unpaced.sim_time(102.0) == pytest.approx(0.7)
    unpaced.resume(102.0)
    assert unpaced.sim_time(102.0) == math.inf


def _frame(i: int, t: float, phase: str = "squeeze") -> Frame:
    return Frame(index=i, row={"t_s": t, "phase": phase}, links=geometry.rest_frame().links)


def test_recording_index_at():
    rec = TrialRecording(TrialRequest("apple", "benchmark", 0, request_id=1))
    assert rec.index_at(0.0) == -1
    for i in range(5):
        rec._append(_frame(i, 0.5 + 0.02 * i))
    assert rec.index_at(0.0) == 0
    assert rec.index_at(0.039) == 1
    assert rec.index_at(0.04) == 2
    assert rec.index_at(99.0) == 4
    assert rec.duration_s == pytest.approx(0.08)


class FakeWorker:
    """Feeds `n` frames, one per `dt_s` simulated, `wall_s` apart, then ends with `status` (TrialWorker's API)."""

    def __init__(self, *, n: int = 20, dt_s: float = 0.02, wall_s: float = 0.001, status: str = "ok"):
        self.n, self.dt_s, self.wall_s, self.status = n, dt_s, wall_s, status
        self.runs: list[TrialRequest] = []

    def run(self, rec: TrialRecording) -> None:
        self.runs.append(rec.request)
        threading.Thread(target=self._feed, args=(rec,), daemon=True).start()

    def _feed(self, rec: TrialRecording) -> None:
        rec._started()
        for i in range(self.n):
            rec._append(_frame(i, 0.002 + self.dt_s * i))
            time.sleep(self.wall_s)
        rec._finish(self.status, "" if self.status == "ok" else f"scripted {self.status}", {"features": {}})

    def abandon(self, rec: TrialRecording, message: str) -> None:
        rec._finish("error", message)


class Log:
    """A StageListener that records what it is told, with wall times."""

    def __init__(self):
        self.events: list[tuple[str, int, float, int]] = []
        self.queues: list[list[int]] = []
        self.ended = threading.Semaphore(0)

    def on_queue_changed(self, waiting, current):
        self.queues.append([r.request_id for r in waiting])

    def on_trial_start(self, rec):
        self.events.append(("start", rec.request.request_id, time.monotonic(), -1))

    def on_trial_frame(self, rec, index):
        self.events.append(("frame", rec.request.request_id, time.monotonic(), index))

    def on_trial_end(self, rec):
        self.events.append(("end", rec.request.request_id, time.monotonic(), len(rec)))
        self.ended.release()

    def wait_ends(self, n: int, timeout: float = 20.0) -> None:
        for _ in range(n):
            assert self.ended.acquire(timeout=timeout), f"trial did not end: {self.events[-3:]}"


def test_stage_runs_requests_one_at_a_time_in_order():
    log = Log()
    worker = FakeWorker(n=15)
    stage = TrialStage(worker, log, display_hz=60)
    try:
        submitted = [stage.submit(object_key="apple", condition="benchmark", seed=s, client_id=s % 2,
                                  speed=math.inf) for s in range(3)]
        aheads = [a for _, a in submitted]
        assert aheads[1] >= 1 and aheads[2] == aheads[1] + 1  # the later ones wait behind the first
        log.wait_ends(3)
    finally:
        stage.close()
    ids = [r.request_id for r, _ in submitted]
    assert [r.request_id for r in worker.runs] == ids  # first come, first served
    # never interleaved: each trial's frames lie between its start and end, and a trial starts after the
    # previous one ended
    current = None
    for kind, rid, _, index in log.events:
        if kind == "start":
            assert current is None
            current = rid
        elif kind == "frame":
            assert rid == current
        else:
            assert rid == current and index == 15
            current = None
    # the last frame of each trial was shown
    for rid in ids:
        assert max(i for k, r, _, i in log.events if k == "frame" and r == rid) == 14
    assert [r.request.request_id for r in stage.finished] == ids[::-1]


def test_stage_paces_playback():
    """Playback at real time takes the trial's simulated duration; 4x a quarter of it (lower bounds only)."""
    log = Log()
    stage = TrialStage(FakeWorker(n=26, dt_s=0.02), log, display_hz=60)  # 0.5 s simulated, fed at once
    try:
        for speed in (1.0, 4.0):
            stage.submit(object_key="apple", condition="benchmark", seed=0, speed=speed)
        log.wait_ends(2)
    finally:
        stage.close()
    spans = []
    for rid in (1, 2):
        times = [t for k, r, t, _ in log.events if k == "frame" and r == rid]
        spans.append(times[-1] - times[0])
    assert spans[0] >= 0.45
    assert spans[1] >= 0.45 / 4
    assert spans[0] > 2 * spans[1]


def test_pause_is_the_owners_and_freezes_playback():
    log = Log()
    stage = TrialStage(FakeWorker(n=50, dt_s=0.02), log, display_hz=60)
    try:
        stage.submit(object_key="apple", condition="benchmark", seed=0, client_id=7, speed=1.0)
        deadline = time.monotonic() + 5
        while stage.shown_index < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not stage.pause(client_id=8)  # another tab cannot
        assert stage.pause(client_id=7)
        assert stage.paused
        time.sleep(0.1)
        frozen = stage.shown_index
        time.sleep(0.4)
        assert stage.shown_index == frozen
        assert stage.resume(client_id=7)
        log.wait_ends(1, timeout=10)
    finally:
        stage.close()


def test_forgotten_pause_resumes_when_others_wait():
    log = Log()
    stage = TrialStage(FakeWorker(n=20), log, display_hz=60, max_pause_with_waiters_s=0.3)
    try:
        stage.submit(object_key="apple", condition="benchmark", seed=0, client_id=1, speed=1.0)
        while stage.shown_index < 1:
            time.sleep(0.01)
        stage.pause(client_id=1)
        stage.submit(object_key="apple", condition="benchmark", seed=1, client_id=2, speed=math.inf)
        log.wait_ends(2, timeout=10)
    finally:
        stage.close()


def test_closed_tab_loses_its_waiting_requests():
    log = Log()
    stage = TrialStage(FakeWorker(n=30, dt_s=0.02), log, display_hz=60)
    try:
        stage.submit(object_key="apple", condition="benchmark", seed=0, client_id=1, speed=1.0)
        r2, _ = stage.submit(object_key="apple", condition="benchmark", seed=1, client_id=2, speed=1.0)
        r3, _ = stage.submit(object_key="apple", condition="benchmark", seed=2, client_id=3, speed=math.inf)
        assert stage.position(r3.request_id) == 2
        assert stage.cancel_waiting(2) == 1
        assert stage.position(r3.request_id) == 1
        log.wait_ends(2)
    finally:
        stage.close()
    assert r2.request_id not in {rid for _, rid, _, _ in log.events}


def test_failed_trial_is_reported_and_the_stage_goes_on():
    log = Log()
    stage = TrialStage(FakeWorker(n=5, status="dropped"), log, display_hz=60)
    try:
        stage.submit(object_key="apple", condition="benchmark", seed=0, speed=math.inf)
        stage.submit(object_key="apple", condition="benchmark", seed=1, speed=math.inf)
        log.wait_ends(2)
    finally:
        stage.close()
    assert [r.status for r in stage.finished] == ["dropped", "dropped"]
    assert stage.finished[0].message == "scripted dropped"


# ============================================================================================ the worker


def scripted_trial(object_key, condition, seed, *, config=None, on_tick=None):
    """run_trial's signature; seed 1 kills the process, 2 raises, 3 raises a WorkbenchError, else a real trial
    whose approach times out at once (status no_contact, a few frames)."""
    if seed == 1:
        os._exit(3)
    if seed == 2:
        raise RuntimeError("scripted physics failure")
    if seed == 3:
        raise WorkbenchError("scripted bad request")
    quick = TrialConfig(protocol=replace(ProtocolConfig(), approach_timeout_s=0.06))
    return run_trial(object_key, condition, seed, config=quick, on_tick=on_tick)


def _run(worker: TrialWorker, seed: int, rid: int, timeout: float = 60.0) -> TrialRecording:
    rec = TrialRecording(TrialRequest("tennis_ball", "benchmark", seed, request_id=rid))
    worker.run(rec)
    assert rec.wait_done(timeout), "the worker did not answer"
    return rec


@pytest.mark.slow
def test_worker_streams_frames_and_survives_errors_and_crashes():
    worker = TrialWorker(trial_fn=scripted_trial)  # a callable, pickled by reference into the spawned worker
    try:
        assert worker.wait_ready(60) and worker.fatal is None
        first_pid = worker.pid
        rec = _run(worker, 0, 1)
        assert rec.status == "no_contact" and "found no contact" in rec.message
        assert len(rec) >= 2
        frame = rec.frames[0]
        assert frame.links.shape == (len(geometry.hand_links()), 7)
        assert np.allclose(np.linalg.norm(frame.links[:, 3:], axis=1), 1.0)
        assert frame.has_object() and frame.phase == "approach"
        assert {"f_thumb_n", "taxel_middle_11", "enc_thumb_1_deg"} <= set(frame.row)

        rec = _run(worker, 2, 2)
        assert rec.status == "error" and "RuntimeError: scripted physics failure" in rec.message
        rec = _run(worker, 3, 3)
        assert rec.status == "error" and rec.message == "scripted bad request"

        rec = _run(worker, 1, 4)
        assert rec.status == "error" and "stopped unexpectedly (exit code 3)" in rec.message
        assert worker.wait_ready(60) and worker.restarts == 1 and worker.pid != first_pid
        rec = _run(worker, 0, 5)  # the restarted worker runs trials again
        assert rec.status == "no_contact"
    finally:
        worker.close()
    assert worker._process.exitcode is not None  # stopped


def test_worker_refuses_a_trial_function_it_cannot_send_or_call():
    with pytest.raises(ConfigError, match=r"must be a module-level function"):
        TrialWorker(trial_fn=lambda object_key, condition, seed, *, config=None, on_tick=None: None)

    def no_on_tick(object_key, condition, seed, *, config=None, record_series=False):
        return None

    with pytest.raises(ConfigError, match=r"cannot be called as fn\(object_key, condition, seed, \*, config=..., "
                                          r"on_tick=...\)"):
        TrialWorker(trial_fn=no_on_tick)


@pytest.mark.slow
def test_worker_that_cannot_start_is_reported_not_restarted():
    worker = TrialWorker(trial_fn="no_such_module:run")
    try:
        assert worker.wait_ready(60)
        assert "trial_fn='no_such_module:run': cannot import 'no_such_module'" in worker.fatal
        rec = TrialRecording(TrialRequest("apple", "benchmark", 0, request_id=1))
        worker.run(rec)
        assert rec.done and rec.status == "error" and "could not start" in rec.message
        assert worker.restarts == 0
    finally:
        worker.close()


# =============================================================================================== geometry


def test_hand_visuals_cover_every_link():
    visuals = geometry.load_hand_visuals()
    assert len(visuals) == 21 and visuals[0].link == geometry.BASE_LINK
    assert {v.kind for v in visuals} == {"mesh"}  # the iCub's own link meshes (urdf/meshes)
    assert all(v.mesh_path is not None and v.mesh_path.is_file() for v in visuals)
    links = geometry.hand_links()
    assert set(FINGERTIP_LINK.values()) <= set(links)
    assert geometry.LINK_A in links and geometry.LINK_B in links


def test_the_hand_meshes_are_thinned_for_the_browser_but_keep_their_extent():
    from workbench.web import scene

    total = 0
    for visual in geometry.load_hand_visuals():
        full = trimesh.load(str(visual.mesh_path), force="mesh", process=False)
        full.apply_transform(visual.local_transform())
        vertices, faces, _ = scene._link_mesh(visual.link)
        assert 0 < len(faces) <= len(full.faces) and faces.max() < len(vertices)
        np.testing.assert_allclose(vertices.min(0), full.bounds[0], atol=scene.HAND_MESH_CELL_M)
        np.testing.assert_allclose(vertices.max(0), full.bounds[1], atol=scene.HAND_MESH_CELL_M)
        total += len(faces)
    assert total < 0.6 * 62888  # the 21 CAD meshes' triangles


def _pinch_frame() -> Frame:
    """The open hand with taxel counts on the pad and made-up pinch contact points."""
    rest = geometry.rest_frame()
    row = {"t_s": 1.0, "phase": "squeeze", "alpha_ref_rad": 1.5}
    for f in ("thumb", "middle"):
        for i in range(12):
            row[f"taxel_{f}_{i:02d}"] = 120.0 if i in (1, 6) else 0.0
    tips = {f: rest.link_position(FINGERTIP_LINK[f]) for f in ("thumb", "middle")}
    for f, p in tips.items():
        row.update({f"contact_{f}_{k}_m": float(v) for k, v in zip("xyz", p)})
    return Frame(index=0, row=row, links=rest.links)


def test_fingertip_force_points_along_the_pad_normal_with_the_estimated_force():
    frame = _pinch_frame()
    forces = {c.finger: c for c in geometry.fingertip_forces(frame)}
    assert set(forces) == {"thumb", "middle"}  # the others feel nothing
    counts = frame.taxels("thumb")
    pos, quat = frame.link_pose(FINGERTIP_LINK["thumb"])
    rot = geometry.rotation_matrix(quat)
    pad_normal = rot @ tactile.TAXEL_NORMALS_LINK[1]  # taxels 1 and 6 both face +y of the link
    assert forces["thumb"].direction == pytest.approx(pad_normal, abs=1e-9)
    assert forces["thumb"].force_n == pytest.approx(float(tactile.force_estimate_n(counts, tactile.TactileConfig())))
    centroid = pos + rot @ ((tactile.TAXEL_POSITIONS_LINK_M[1] + tactile.TAXEL_POSITIONS_LINK_M[6]) / 2)
    assert forces["thumb"].point_m == pytest.approx(centroid, abs=1e-12)


def test_object_position_geometry_matches_the_controller():
    frame = _pinch_frame()
    g = geometry.object_position_geometry(frame)
    a, b = frame.link_position(geometry.LINK_A), frame.link_position(geometry.LINK_B)
    expected = object_position_rad(a, b, g.contact_thumb_m, g.contact_middle_m)
    assert g.alpha_rad == pytest.approx(expected, abs=1e-12)
    assert g.o_m == pytest.approx((a + b) / 2)
    arc = g.arc()
    # the arc runs from the OB direction to the OC_o direction
    ob = (b - g.o_m) / np.linalg.norm(b - g.o_m)
    oc = (g.c_m - g.o_m) / np.linalg.norm(g.c_m - g.o_m)
    assert (arc[0] - g.o_m) / np.linalg.norm(arc[0] - g.o_m) == pytest.approx(ob, abs=1e-9)
    assert (arc[-1] - g.o_m) / np.linalg.norm(arc[-1] - g.o_m) == pytest.approx(oc, abs=1e-9)
    assert g.segments().shape == (3 + len(arc) - 1, 2, 3)
    assert geometry.object_position_geometry(geometry.rest_frame()) is None  # no contact columns


def test_taxel_heatmap_colours_each_taxel_by_its_response():
    counts = np.zeros(12)
    counts[11] = 255.0
    img = geometry.taxel_heatmap({"thumb": counts, "middle": np.zeros(12)}, cell_px=20)
    assert img.dtype == np.uint8 and img.ndim == 3
    pad = 20 // 2 + 2
    c, r = geometry.HEATMAP_LAYOUT[11]
    assert tuple(img[int(pad + r * 20), int(pad + c * 20)]) == tuple(geometry.COLORMAP[255])
    width = img.shape[1] // 2
    c1, r1 = geometry.HEATMAP_LAYOUT[1]
    assert tuple(img[int(pad + r1 * 20), int(pad + c1 * 20) + width + 5]) != tuple(geometry.COLORMAP[255])
    assert tuple(geometry.taxel_colors(np.array([0.0]))[0]) == tuple(geometry.COLORMAP[0])


def test_camera_presets_look_at_the_hand():
    frame = geometry.rest_frame()
    pinch = geometry.camera_pose(frame, "pinch")
    hand = geometry.camera_pose(frame, "hand")
    tips = (frame.link_position(FINGERTIP_LINK["thumb"]) + frame.link_position(FINGERTIP_LINK["middle"])) / 2
    assert pinch.look_at == pytest.approx(tips)
    assert np.linalg.norm(pinch.position - pinch.look_at) < np.linalg.norm(hand.position - hand.look_at)
    with pytest.raises(ValueError, match="unknown camera preset"):
        geometry.camera_pose(frame, "top")  # type: ignore[arg-type]


# ================================================================================================ figures


def test_facts_and_features_markdown():
    facts = figures.facts_markdown(CATALOG["tennis_ball"])
    assert "58 g" in facts and "65 mm" in facts
    summary = {"features": {c: float(i) for i, c in enumerate(FEATURE_COLUMNS)}}
    table = figures.features_markdown(summary)
    assert "| thumb_1 | 0.0 | 6.0 |" in table  # init and fin of the first grasp channel
    assert table.count("\n| thumb |") == 1 and "44" in table
    assert "did not complete" in figures.features_markdown({"features": {}})


def _synthetic_dataset(path: Path, *, objects=("apple", "tennis_ball", "sponge"), trials: int = 8) -> Path:
    """Separable fake features (one cluster per object), both conditions, a few failed rows."""
    rng = np.random.default_rng(0)
    rows = []
    for k, key in enumerate(objects):
        centre = rng.normal(0.0, 10.0, size=len(FEATURE_COLUMNS))
        for condition in ("stabilized", "benchmark"):
            for t in range(trials):
                row = {"object": key, "source": "ycb" if CATALOG[key].is_ycb else "extra", "condition": condition,
                       "trial": t, "seed": 1000 * k + t, "status": "ok"}
                row.update(zip(FEATURE_COLUMNS, centre + rng.normal(0.0, 1.0, size=len(FEATURE_COLUMNS))))
                rows.append(row)
    df = pd.DataFrame(rows)
    df.to_parquet(path)
    return path


@pytest.mark.slow
def test_evaluation_job_reports_tables_and_plots(tmp_path):
    data = _synthetic_dataset(tmp_path / "d.parquet")
    job = EvaluationJob(data, out_dir=tmp_path / "eval", curve_repeats=2)
    assert job.wait(180) == "done", job.message
    report = job.report
    assert report["stabilized"]["all"]["mean"] > 0.9  # separable clusters
    text = figures.accuracy_markdown(report)
    assert "**Table I: all objects**" in text and "| All |" in text
    assert "99.0 ± 0.6" in text  # the paper's stabilized All, beside ours
    assert job.image("accuracy_bars.png") is not None
    img = figures.read_png(job.image("accuracy_bars.png"))
    assert img.ndim == 3 and img.shape[2] == 3


@pytest.mark.slow
def test_evaluation_job_failure_is_reported(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("object,condition\napple,stabilized\n")
    job = EvaluationJob(bad, out_dir=tmp_path / "eval", curve_repeats=0)
    assert job.wait(120) == "failed"
    assert "missing" in job.message and "required column" in job.message


def test_stable_grasp_figure(tmp_path):
    from workbench.protocol.stable_grasp import COLUMNS, StableGraspModel

    rng = np.random.default_rng(1)
    d = rng.uniform(0.03, 0.09, 60)
    demos = pd.DataFrame({"d_m": d, "alpha_ref_rad": 1.5 + 0.5 * (d - 0.06), "thumb_opposition_rad": 1.2 + 2 * d,
                          "thumb_distal_rad": 0.4 - d, "middle_distal_rad": 0.5 + d})
    demos["alpha_ref_rad"] += rng.normal(0, 0.01, 60)
    demos.to_csv(tmp_path / "demos.csv", index=False)
    StableGraspModel.fit(demos[list(COLUMNS)].to_numpy(), n_components=2).save(tmp_path / "gmm.json")
    image, message = figures.stable_grasp_figure(model_path=tmp_path / "gmm.json",
                                                 demonstrations_path=tmp_path / "demos.csv")
    assert image is not None and image.ndim == 3 and "2-component GMM" in message
    image, message = figures.stable_grasp_figure(model_path=tmp_path / "none.json")
    assert image is None and "workbench demonstrate" in message


# ============================================================================================ batch jobs


def _spec(tmp_path: Path, objects: tuple[str, ...], trials: int) -> BatchSpec:
    return BatchSpec(objects=objects, trials=trials, conditions=("benchmark",), seed=0, workers=1,
                     out=tmp_path / "runs" / "b.parquet")


def test_batch_job_reads_its_outcome_from_the_result_file_not_from_what_the_command_prints(tmp_path, fake_command):
    spec = _spec(tmp_path, ("tennis_ball",), 2)
    started = fake_command(files={spec.out: "a dataset"},
                           outcome={"exit_code": 0, "status": "ok", "summary": {"text": "2 trials (ok 2): done"}})
    job = BatchJob(spec)
    assert job.wait(60) == "done", job.message
    assert job.message == "2 trials (ok 2): done"
    argv = started[-1]
    assert argv[argv.index("collect") + 2:][:2] == ["--objects", "tennis_ball"]  # the real command's arguments


def test_batch_job_failure_is_the_commands_error_line_from_the_result_file(tmp_path, fake_command):
    line = "workbench collect: error: unknown object 'tenis_ball'; known: tennis_ball"
    fake_command(outcome={"exit_code": 2, "status": "error", "message": line}, exit_code=2)
    job = BatchJob(_spec(tmp_path, ("tennis_ball",), 1))
    assert job.wait(60) == "failed"
    assert job.message == line


@pytest.mark.parametrize("raw", [None, "{not json", json.dumps({"format": "something else", "message": "no"})])
def test_batch_job_without_a_readable_result_file_reports_its_exit_status(tmp_path, fake_command, raw):
    fake_command(raw=raw, exit_code=-9 if raw is None else 1)
    job = BatchJob(_spec(tmp_path, ("tennis_ball",), 1))
    assert job.wait(60) == "failed"
    assert job.message == f"workbench collect exited with status {-9 if raw is None else 1}"


def test_batch_job_that_exits_0_without_its_dataset_failed(tmp_path, fake_command):
    fake_command(outcome={"exit_code": 0, "status": "ok", "summary": {"text": "claims success"}})
    job = BatchJob(_spec(tmp_path, ("tennis_ball",), 1))
    assert job.wait(60) == "failed" and job.message == "workbench collect exited with status 0"


def test_evaluation_job_reads_the_report_and_the_text_from_files(tmp_path, fake_command):
    out = tmp_path / "eval"
    report = {"stabilized": {"all": {"mean": 0.5}}}
    fake_command(files={out / "report.json": json.dumps(report)},
                 outcome={"exit_code": 0, "status": "ok", "summary": {"text": "Table I ..."}})
    job = EvaluationJob(tmp_path / "d.parquet", out_dir=out, curve_repeats=0)
    assert job.wait(60) == "done", job.message
    assert job.report == report and job.text == "Table I ..."


def test_evaluation_job_failure_is_the_commands_error_line(tmp_path, fake_command):
    line = "workbench evaluate: error: dataset x.parquet: missing required column 'status'"
    fake_command(outcome={"exit_code": 2, "status": "error", "message": line}, exit_code=2)
    job = EvaluationJob(tmp_path / "x.parquet", out_dir=tmp_path / "eval", curve_repeats=0)
    assert job.wait(60) == "failed" and job.message == line and job.report is None


def test_evaluation_job_that_exits_0_without_its_report_failed(tmp_path, fake_command):
    fake_command(outcome={"exit_code": 0, "status": "ok", "summary": {"text": "claims success"}})
    job = EvaluationJob(tmp_path / "d.parquet", out_dir=tmp_path / "eval", curve_repeats=0)
    assert job.wait(60) == "failed" and job.message == "workbench evaluate exited with status 0"
    assert job.report is None and job.text == ""


def test_evaluation_job_with_an_unreadable_report_failed(tmp_path, fake_command):
    out = tmp_path / "eval"
    fake_command(files={out / "report.json": "{not json"}, outcome={"exit_code": 0, "status": "ok"})
    job = EvaluationJob(tmp_path / "d.parquet", out_dir=out, curve_repeats=0)
    assert job.wait(60) == "failed" and job.message.startswith(f"cannot read the report {out / 'report.json'}: ")
    assert job.report is None


def test_evaluation_job_polled_from_many_threads_ends_once(tmp_path, fake_command, monkeypatch):
    """The monitor thread and the tabs poll the same job: its outcome is read once and every poll agrees."""
    out = tmp_path / "eval"
    fake_command(files={out / "report.json": json.dumps({"stabilized": {}})},
                 outcome={"exit_code": 0, "status": "ok", "summary": {"text": "Table I ..."}})
    job = EvaluationJob(tmp_path / "d.parquet", out_dir=out, curve_repeats=0)
    job._proc.process.wait(60)
    finishes = []
    finish = job._finish

    def counted():
        finishes.append(1)
        time.sleep(0.05)  # a slow read: without the lock, other polls would finish the job again meanwhile
        return finish()

    monkeypatch.setattr(job, "_finish", counted)
    states: list[str] = []
    threads = [threading.Thread(target=lambda: states.append(job.poll())) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert states == ["done"] * 8 and len(finishes) == 1 and job.text == "Table I ..."


def test_cancelled_evaluation_job_stays_cancelled(tmp_path, fake_command):
    out = tmp_path / "eval"
    fake_command(files={out / "report.json": "{}"}, outcome={"exit_code": 0, "status": "ok"})
    job = EvaluationJob(tmp_path / "d.parquet", out_dir=out, curve_repeats=0)
    job.cancel()
    assert (job.state, job.message) == ("cancelled", "evaluation cancelled")
    job._proc.process.wait(60)
    assert job.poll() == "cancelled" and job.report is None


@pytest.mark.slow
def test_batch_job_collects_with_progress(tmp_path):
    job = BatchJob(_spec(tmp_path, ("tennis_ball",), 2))
    assert job.progress() == (0, 2)
    assert job.wait(300) == "done", job.message
    assert job.progress() == (2, 2)
    df = pd.read_parquet(job.spec.out)
    assert len(df) == 2 and set(df["object"]) == {"tennis_ball"}
    assert job.csv_path.exists()
    assert "2 trials" in job.message


@pytest.mark.slow
def test_batch_job_cancel_stops_the_process_group_and_keeps_parts(tmp_path):
    job = BatchJob(_spec(tmp_path, ("tennis_ball", "apple"), 5))
    deadline = time.monotonic() + 120
    while job.progress()[0] < 1 and time.monotonic() < deadline:
        assert job.poll() == "running", job.message
        time.sleep(0.2)
    pgid = job._proc.process.pid
    job.cancel()
    assert job.state == "cancelled" and "kept in" in job.message
    with pytest.raises(ProcessLookupError):
        os.killpg(pgid, 0)  # no process of the collection is left
    done, total = job.progress()
    assert 1 <= done < total == 10
    assert not job.spec.out.exists()


@pytest.mark.slow
def test_app_close_stops_its_worker_and_collection(tmp_path):
    from workbench.web.app import ServeConfig, WorkbenchApp

    app = WorkbenchApp(ServeConfig(port=0, runs_dir=tmp_path))
    try:
        assert app.worker.wait_ready(60)
        job = app.start_batch(objects=("tennis_ball",), trials=20, conditions=("benchmark",), seed=0, workers=1)
        with pytest.raises(WorkbenchError, match="a collection is already running"):
            app.start_batch(objects=("apple",), trials=1, conditions=("benchmark",), seed=0, workers=1)
        worker = app.worker._process
    finally:
        app.close()
    assert not worker.is_alive()
    assert job.state == "cancelled"
    with pytest.raises(ProcessLookupError):
        os.killpg(job._proc.process.pid, 0)


# ------------------------------------------------------------------ the wide view: from a confusion to its grasps
from workbench.core.errors import AccessError  # noqa: E402
from workbench.web import inspect  # noqa: E402


def _manifested(tmp_path, name="d.parquet", **kwargs):
    """A synthetic dataset carrying a collection manifest (as `workbench collect` writes one), some rows failed."""
    from conftest import write_dataset
    from workbench.data.schema import read_dataset

    df = read_dataset(write_dataset(tmp_path / "plain.parquet", **kwargs))
    for k, phase in enumerate(("open", "place", "approach", "stabilize", "squeeze", "wrap")):
        df[f"t_{phase}_end_s"] = float(k + 1)
    failed = (df["object"] == "apple") & (df["trial"] == 1) & (df["condition"] == "stabilized")
    df.loc[failed, ["status", "t_squeeze_end_s", "t_wrap_end_s"]] = ["dropped", math.nan, math.nan]
    df.attrs["workbench"] = {"seed": 0, "trial_fn": "workbench.protocol.trial:run_trial"}
    path = tmp_path / name
    df.to_parquet(path)
    return path


def test_a_trial_address_names_its_dataset_and_its_trial(tmp_path):
    assert inspect.TrialAddress.parse(" runs/a:b.parquet:apple/stabilized/3 ") == \
        inspect.TrialAddress("runs/a:b.parquet", "apple/stabilized/3")
    assert inspect.TrialAddress.parse("apple/benchmark/0") == inspect.TrialAddress("", "apple/benchmark/0")
    for bad in ("", "apple/3", "d.parquet:apple"):
        with pytest.raises(ConfigError, match="expected '<dataset>:<object>/<condition>/<trial>'"):
            inspect.TrialAddress.parse(bad)
    path = _manifested(tmp_path, n_trials=4)
    tid, frame, row = inspect.resolve_trial(f"{path.name}:orange/benchmark/2", current=None, root=tmp_path,
                                            within=[tmp_path])
    assert (tid.key, row["object"], row["trial"], row["seed"]) == ("orange/benchmark/2", "orange", 2, 102)
    assert inspect.resolve_trial("orange/benchmark/2", current=path, root=tmp_path, within=[tmp_path])[0] == tid


def test_a_trial_address_that_cannot_be_opened_says_why(tmp_path):
    from conftest import write_dataset

    path = _manifested(tmp_path, n_trials=4)
    with pytest.raises(DatasetError, match=r"trial 9 of 'apple' \(stabilized\) is not in dataset .*its trials are 0-3"):
        inspect.resolve_trial("apple/stabilized/9", current=path, root=tmp_path, within=[tmp_path])
    with pytest.raises(DatasetError, match="object 'pear' is not in dataset .*it holds: apple, orange, sponge"):
        inspect.resolve_trial("pear/stabilized/0", current=path, root=tmp_path, within=[tmp_path])
    bare = write_dataset(tmp_path / "bare.parquet", n_trials=4)
    with pytest.raises(DatasetError, match="carries no collection manifest"):
        inspect.resolve_trial(f"{bare}:apple/stabilized/0", current=None, root=tmp_path, within=[tmp_path])
    with pytest.raises(AccessError, match="outside the server's data directories"):
        inspect.resolve_trial("/etc/passwd:apple/stabilized/0", current=None, root=tmp_path, within=[tmp_path])
    with pytest.raises(ConfigError, match="names no dataset and this tab has none yet"):
        inspect.resolve_trial("apple/stabilized/0", current=None, root=tmp_path, within=[tmp_path])


def test_confusion_cells_hold_the_trials_the_matrix_counts(tmp_path):
    """The cells of the report's predictions add up to its confusion matrix, cell by cell."""
    from workbench.data.schema import read_dataset
    from workbench.learning.experiments import evaluate

    df = read_dataset(_manifested(tmp_path, n_trials=5))
    report = evaluate(df, feature_sets=("theta_grasp", "all"), curve_repeats=0).to_dict()
    report = json.loads(json.dumps(report))  # as the UI reads it: report.json
    predictions = inspect.predictions_of(report)
    assert predictions and all(p.top for p in predictions)
    for condition in ("stabilized", "benchmark"):
        confusion = report["confusions"][condition]["theta_grasp"]
        labels, counts = confusion["labels"], np.array(confusion["matrix"])
        cells = inspect.confusion_cells(predictions, condition=condition, feature_set="theta_grasp")
        for i, true in enumerate(labels):
            for j, predicted in enumerate(labels):
                trials = cells.get((true, predicted), [])
                assert len(trials) == counts[i, j]
                assert all(p.trial_id == f"{true}/{condition}/{p.trial}" for p in trials)
    assert "apple/stabilized/1" not in {p.trial_id for p in predictions}  # a failed trial is in no cell
    (true, predicted), trials = next(iter(inspect.confusion_cells(predictions, condition="stabilized",
                                                                  feature_set="all").items()))
    text = inspect.cell_markdown(true, predicted, trials)
    assert f"| `{trials[0].trial_id}` | {true} | {predicted} |" in text and f"| {trials[0].fold} |" in text
    assert f"{trials[0].top[0][0]} {trials[0].top[0][1]:+.3f}" in text
    assert inspect.predictions_of({"settings": {}}) == []
    with pytest.raises(ConfigError, match="a prediction of the report lacks"):
        inspect.predictions_of({"predictions": {"stabilized": {"all": [{"trial_id": "a/stabilized/0"}]}}})


def test_the_outcome_table_links_failed_trials_with_their_phase(tmp_path):
    from workbench.data.schema import read_dataset

    df = read_dataset(_manifested(tmp_path, n_trials=3))
    assert inspect.failed_trials(df, condition="stabilized") == [("apple/stabilized/1", "dropped", "squeeze")]
    text = inspect.outcome_markdown(df, condition="stabilized")
    assert "| object | ok | dropped |" in text and "| apple | 2 | 1 |" in text and "| orange | 3 | 0 |" in text
    assert "| `apple/stabilized/1` | dropped | squeeze |" in text
    assert "every trial of this condition is ok" in inspect.outcome_markdown(df, condition="benchmark")


def test_two_trials_compared_feature_by_feature_and_on_one_time_axis():
    a = {name: 1.0 for name in FEATURE_COLUMNS}
    b = dict(a, grasp_fin_thumb_1_deg=4.5, grasp_init_middle_2_deg=0.0)
    text = inspect.feature_difference_markdown(a, b, feature_set="theta_grasp", names=("A x", "B y"))
    lines = text.splitlines()
    assert lines[2] == "| feature | A x | B y | B y − A x |"
    assert lines[4] == "| grasp_fin_thumb_1_deg | 1.0 | 4.5 | +3.5 |"  # the largest difference first
    assert lines[5] == "| grasp_init_middle_2_deg | 1.0 | 0.0 | -1.0 |"
    assert len(lines) == 4 + 12
    with pytest.raises(ConfigError, match="unknown feature set 'x'"):
        inspect.feature_difference_markdown(a, b, feature_set="x")
    rows_a = [{"t_s": 10.0 + 0.1 * k, "f": float(k)} for k in range(3)]
    rows_b = [{"t_s": 0.05 * k, "f": 10.0 + k} for k in range(6)]
    t, fa, fb = inspect.aligned_series(rows_a, rows_b, ["f"])
    assert np.allclose(t, [0, 0.05, 0.1, 0.15, 0.2, 0.25])
    assert np.allclose(fa[:5], [0, 0, 1, 1, 2]) and np.isnan(fa[5])  # held between ticks, NaN after its end
    assert np.allclose(fb, [10, 11, 12, 13, 14, 15])
