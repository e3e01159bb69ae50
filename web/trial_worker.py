"""The web trial worker: one long-lived process that runs the UI's trials, away from the server's threads.

- `TrialRequest`: one trial asked for by one browser tab.
- `TrialRecording`: the frames of one trial as they stream in, and its outcome (thread-safe).
- `TrialWorker`: the worker process (spawned, so it shares nothing with the server's threads) that runs trials
  one at a time and streams a `Frame` per control tick back; restarted if it dies.

Nothing here imports viser: the logic is tested without a browser (tests/test_web_logic.py).
"""

from __future__ import annotations

import bisect
import itertools
import multiprocessing as mp
import os
import queue
import signal
import threading
import time
import traceback
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.web.geometry import Frame
from workbench.core.errors import ConfigError, WorkbenchError
from workbench.learning.recognition import PHASE_FEATURE_SETS
from workbench.data.trial_function import StreamingTrialFunction, check_trial_fn, load_trial_fn, trial_fn_name

if TYPE_CHECKING:
    from workbench.protocol.series import Tick

#: The worker's trial function, named: the server process need not import the simulation to start the worker.
DEFAULT_TRIAL_FN = "workbench.protocol.trial:run_trial"


@dataclass(frozen=True)
class TrialRequest:
    """One trial asked for by one browser tab.

    Attributes:
        object_key: catalog key.
        condition: "stabilized" or "benchmark".
        seed: the trial's seed (>= 0).
        client_id: the asking tab (viser client id), or -1.
        speed: playback speed, simulated seconds per wall second; `math.inf` = as fast as simulated.
        request_id: unique, increasing.
        reopen: a dataset's trial to re-simulate instead, (dataset path, "object/condition/trial"): the worker runs
            `workbench.data.reopen.rerun`, with the dataset's own settings and seed, and the recording's summary
            then says whether it matches the dataset's row (`matches_dataset`, `largest_difference`, `notices`).
    """

    object_key: str
    condition: str
    seed: int
    client_id: int = -1
    speed: float = 1.0
    request_id: int = 0
    reopen: tuple[str, str] | None = None

    def label(self) -> str:
        if self.reopen is not None:
            return f"#{self.request_id} {self.reopen[1]} of {os.path.basename(self.reopen[0])}"
        return f"#{self.request_id} {self.object_key}, {self.condition}, seed {self.seed}"


class TrialRecording:
    """The frames of one trial as they arrive, and its outcome.

    Thread-safe: the worker's reader thread appends, the stage and the tabs read. `wait(timeout)` blocks until
    something new arrives.

    Attributes:
        request: what was asked.
        frames: one per control tick, in order.
        done: the trial ended (with a result or an error).
        status: "ok", a failed trial's status ("dropped", "no_contact", ...), or "error" (it could not run).
        message: why it failed ("" when ok).
        summary: `TrialResult.summary()` (features, phase end times, timings) once done.
        started_wall: wall time (time.monotonic) at which the worker started it; None before.
        first_frame_wall: wall time of the first frame's arrival; None before.
        phase_features: phase -> (index of the first frame at which it has ended, the features available then),
            for the phases that complete a feature set (`workbench.learning.recognition.PHASE_FEATURE_SETS`).
    """

    def __init__(self, request: TrialRequest):
        self.request = request
        self.frames: list[Frame] = []
        self._times: list[float] = []
        self.done = False
        self.status = "queued"
        self.message = ""
        self.summary: dict[str, Any] = {}
        self.submitted_wall = time.monotonic()
        self.started_wall: float | None = None
        self.first_frame_wall: float | None = None
        self.phase_features: dict[str, tuple[int, dict[str, float]]] = {}
        self._cond = threading.Condition()

    # -- writing (reader thread) -----------------------------------------------------------------------------
    def _started(self) -> None:
        with self._cond:
            self.status = "running"
            self.started_wall = time.monotonic()
            self._cond.notify_all()

    def _append(self, frame: Frame) -> None:
        with self._cond:
            if self.first_frame_wall is None:
                self.first_frame_wall = time.monotonic()
            self.frames.append(frame)
            self._times.append(frame.t_s)
            self._cond.notify_all()

    def _phase_ended(self, phase: str, features: dict[str, float]) -> None:
        """A phase ended before the frame that arrives next (the last frame, if the trial has ended)."""
        with self._cond:
            if phase not in self.phase_features:
                index = len(self.frames) - 1 if self.done else len(self.frames)
                self.phase_features[phase] = (max(index, 0), dict(features))
            self._cond.notify_all()

    def _finish(self, status: str, message: str, summary: dict[str, Any] | None = None) -> None:
        with self._cond:
            self.status, self.message = status, message
            self.summary = dict(summary or {})
            if status == "ok" and "wrap" not in self.phase_features and self.summary.get("features"):
                # the wrap is the last phase: no frame follows it, its features come with the result
                self.phase_features["wrap"] = (max(len(self.frames) - 1, 0), dict(self.summary["features"]))
            self.done = True
            self._cond.notify_all()

    # -- reading ---------------------------------------------------------------------------------------------
    def wait(self, timeout: float) -> None:
        """Block until a frame or the end arrives, or `timeout` seconds pass."""
        with self._cond:
            self._cond.wait(timeout)

    def wait_done(self, timeout: float) -> bool:
        """Block until the trial ended; returns whether it did within `timeout` seconds."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while not self.done:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def duration_s(self) -> float:
        """Simulated time from the first to the last frame so far (s)."""
        return self._times[-1] - self._times[0] if self._times else 0.0

    def index_at(self, t_s: float) -> int:
        """The last frame at or before simulated time `t_s` since the first frame (-1 if none yet)."""
        if not self._times:
            return -1
        return max(0, bisect.bisect_right(self._times, self._times[0] + t_s + 1e-9) - 1)

    def rows(self, upto: int) -> list[dict[str, Any]]:
        """Series rows of frames 0..upto (inclusive)."""
        return [f.row for f in self.frames[: upto + 1]]

    @property
    def ok(self) -> bool:
        return self.done and self.status == "ok"

    def features_by(self, index: int) -> dict[str, dict[str, float]]:
        """phase -> features, for the phases that had ended by frame `index` (all of them once done, if
        `index` is the last frame)."""
        with self._cond:
            return {p: f for p, (i, f) in self.phase_features.items() if index >= i}


def _frame_of(tick: Tick, index: int) -> Frame:
    """A frame from the running trial's tick: the series row, link poses, and the object's own frame (the tick's
    `HandEnv.frame()`)."""
    from workbench.web.geometry import hand_links

    frame = tick.frame
    links = np.array([frame.links[name] for name in hand_links()])
    return Frame(index=index, row=dict(tick.row), links=links, object_pose=np.array(frame.object_pose))


def _worker_main(requests: Any, events: Any, trial_fn: StreamingTrialFunction | str) -> None:
    """The worker process: run the requested trials, streaming frames; exit when asked or orphaned.

    `trial_fn` arrives pickled by reference (a module-level function) or as "module:function"."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server shuts the worker down itself
    parent = os.getppid()
    try:
        if isinstance(trial_fn, str):
            trial_fn = load_trial_fn(trial_fn, contract="stream")
        from workbench.web.geometry import rest_frame

        rest_frame()  # import and warm up PyBullet, the catalog and the taxel calibration before the first click
        from workbench.sim import tactile

        tactile.calibration_counts_per_n(tactile.TactileConfig())
    except BaseException as exc:  # noqa: BLE001 - reported, then the worker exits
        events.put(("fatal", f"{type(exc).__name__}: {exc}"))
        return
    events.put(("ready", os.getpid()))
    while True:
        try:
            msg = requests.get(timeout=1.0)
        except queue.Empty:
            if os.getppid() != parent:
                return  # the server died without telling us
            continue
        if msg is None:
            return
        # each request carries the server's config of that trial (it changes when the browser adds an object)
        _, rid, object_key, condition, seed, config, reopen = msg
        events.put(("started", rid))
        counter = itertools.count()
        reported: set[str] = set()

        def on_tick(tick: Tick) -> None:
            # a phase that completes a feature set has ended since the last tick: its features, before the
            # frame of the next phase (live recognition, workbench.web.live)
            for phase in tick.phase_end_s:
                if phase in PHASE_FEATURE_SETS and phase not in reported:
                    reported.add(phase)
                    events.put(("features", rid, phase, {k: float(v) for k, v in tick.features.items()}))
            events.put(("frame", rid, _frame_of(tick, next(counter))))

        try:
            if reopen is not None:  # a dataset's trial: its own settings, trial function and seed
                from workbench.data.reopen import rerun
                from workbench.data.trial_id import TrialId

                again = rerun(TrialId.parse_key(reopen[0], reopen[1]), record_series=False, on_tick=on_tick)
                events.put(("done", rid, again.result.status, again.result.message, again.summary()))
                continue
            kwargs = {"on_tick": on_tick}
            if config is not None:
                kwargs["config"] = config
            result = trial_fn(object_key, condition, seed, **kwargs)
            events.put(("done", rid, result.status, result.message, result.summary()))
        except WorkbenchError as exc:
            events.put(("done", rid, "error", str(exc), {}))
        except Exception as exc:  # noqa: BLE001 - a physics or programming error: the user sees it, we go on
            tail = traceback.format_exc(limit=3).strip().splitlines()[-1]
            events.put(("done", rid, "error", f"the trial raised {type(exc).__name__}: {exc} ({tail})", {}))


class TrialWorker:
    """The process that runs trials, and the thread that reads what it streams.

    Args:
        trial_fn: a `StreamingTrialFunction` (a module-level function: it is pickled by reference into the
            spawned worker), or its "module:function" name, imported in the worker (tests pass their own).
        config: a `TrialConfig` for every trial (None: the protocol's default).
        start_timeout_s: how long to wait for the worker to import and warm up.
        max_restarts: restarts after crashes before giving up (a worker that dies while starting is not
            restarted at all).
    """

    def __init__(self, *, trial_fn: StreamingTrialFunction | str = DEFAULT_TRIAL_FN, config: Any = None,
                 start_timeout_s: float = 60.0, max_restarts: int = 20):
        if not isinstance(trial_fn, str):
            check_trial_fn(trial_fn, contract="stream")
            if "<" in trial_fn_name(trial_fn):
                raise ConfigError(f"invalid setting trial_fn={trial_fn_name(trial_fn)!r}: the worker process imports "
                                  "the trial function by name, so it must be a module-level function")
        self.trial_fn = trial_fn
        self.config = config
        self.start_timeout_s = start_timeout_s
        self._ctx = mp.get_context("spawn")
        self._lock = threading.Lock()
        self._current: TrialRecording | None = None
        self._process: Any = None
        self._requests: Any = None
        self._events: Any = None
        self._reader: threading.Thread | None = None
        self._ready = threading.Event()
        self._closing = False
        self.restarts = 0
        self.max_restarts = max_restarts
        self.fatal: str | None = None
        self._start()

    # -- process management ----------------------------------------------------------------------------------
    def _start(self) -> None:
        self._ready.clear()
        self._requests, self._events = self._ctx.Queue(), self._ctx.Queue()
        self._process = self._ctx.Process(target=_worker_main, name="workbench-trial-worker",
                                          args=(self._requests, self._events, self.trial_fn),
                                          daemon=True)
        self._process.start()
        self._reader = threading.Thread(target=self._read, args=(self._process, self._events),
                                        name="trial-worker-reader", daemon=True)
        self._reader.start()

    @property
    def pid(self) -> int | None:
        return self._process.pid if self._process is not None else None

    def wait_ready(self, timeout: float | None = None) -> bool:
        return self._ready.wait(self.start_timeout_s if timeout is None else timeout)

    def _read(self, process: Any, events: Any) -> None:
        while True:
            try:
                msg = events.get(timeout=0.5)
            except queue.Empty:
                if not process.is_alive():
                    self._died(process)
                    return
                continue
            except (EOFError, OSError):
                self._died(process)
                return
            kind = msg[0]
            if kind == "ready":
                self._ready.set()
                continue
            if kind == "fatal":
                self.fatal = msg[1]
                self._ready.set()
                continue
            rec = self._current
            if rec is None or msg[1] != rec.request.request_id:
                continue  # a trial that was abandoned
            if kind == "started":
                rec._started()
            elif kind == "frame":
                rec._append(msg[2])
            elif kind == "features":
                rec._phase_ended(msg[2], msg[3])
            elif kind == "done":
                _, _, status, message, summary = msg
                with self._lock:
                    self._current = None
                rec._finish(status, message, summary)

    def _died(self, process: Any) -> None:
        process.join(timeout=1.0)
        with self._lock:
            rec, self._current = self._current, None
        if self._closing:
            return
        code = process.exitcode
        if rec is not None:
            rec._finish("error", f"the simulation worker stopped unexpectedly (exit code {code}) during this "
                                 "trial; it has been restarted")
        if not self._ready.is_set() or self.fatal is not None:
            # it never came up: restarting would only repeat that (and a broken start could loop forever)
            self.fatal = self.fatal or f"the simulation worker exited with code {code} while starting"
            self._ready.set()
        elif self.restarts >= self.max_restarts:
            self.fatal = f"the simulation worker died {self.restarts + 1} times; not restarting it again"
        else:
            self.restarts += 1
            self._start()

    # -- running trials --------------------------------------------------------------------------------------
    def run(self, rec: TrialRecording) -> None:
        """Start a trial; its frames and end arrive in `rec`. One trial at a time."""
        if self.fatal is not None:
            rec._finish("error", f"the simulation worker could not start: {self.fatal}")
            return
        with self._lock:
            if self._current is not None:
                raise WorkbenchError(f"trial {self._current.request.label()} is still running")
            self._current = rec
        r = rec.request
        self._requests.put(("run", r.request_id, r.object_key, r.condition, int(r.seed), self.config, r.reopen))

    def set_config(self, config: Any) -> None:
        """The `TrialConfig` of the trials run from now on (sent with each; the process keeps running)."""
        self.config = config

    def abandon(self, rec: TrialRecording, message: str) -> None:
        """Give up on a trial that does not end (kill and restart the worker)."""
        with self._lock:
            if self._current is rec:
                self._current = None
        rec._finish("error", message)
        process = self._process
        if process is not None and process.is_alive():
            process.kill()  # the reader notices and restarts it

    def close(self, timeout_s: float = 3.0) -> None:
        """Stop the worker process (asks, then terminates, then kills)."""
        self._closing = True
        process = self._process
        if process is None:
            return
        try:
            self._requests.put(None)
        except (OSError, ValueError):
            pass
        process.join(timeout_s)
        if process.is_alive():
            process.terminate()
            process.join(timeout_s)
        if process.is_alive():
            process.kill()
            process.join(timeout_s)
        for q in (self._requests, self._events):
            try:
                q.cancel_join_thread()
                q.close()
            except (OSError, ValueError, AttributeError):
                pass
