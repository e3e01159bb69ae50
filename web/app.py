"""The viser web UI of the tactile workbench: its settings (`ServeConfig`) and the running app (`WorkbenchApp`).

`workbench serve` (`workbench.commands.serve`) builds a `ServeConfig` from its arguments, runs a `WorkbenchApp`
until Ctrl-C or SIGTERM and prints where the page is. Architecture (docs/web.md):

- `WorkbenchApp` owns the viser server, one `workbench.web.session.Session` per connected tab, the `TrialStage`
  (queue and playback of trials, `workbench.web.stage`) with its `TrialWorker` process, the batch collection job
  and a monitor thread that reports the progress of background jobs to the tabs.
- The simulation runs in the worker process, never in the server's threads; frames stream back and the stage
  pushes them to the tabs at `display_hz`, so the UI stays responsive.
- On a shared machine (docs/web.md): a non-loopback `host` needs `allow_remote` and then a token
  (`workbench.web.access`); a tab without it gets a prompt and no controls (`workbench.web.gate`); paths typed in
  the browser stay inside the data directories; the limits of `workbench.web.limits` bound what the tabs queue
  and collect.
- Live recognition (`workbench.web.live`): a dataset given as `dataset` or evaluated in a tab's Results tab is
  fitted once, in a background thread; the Trial tab then shows the top 5 objects after stabilize, squeeze and
  wrap.
- `close()` stops the stage, the worker process, any collection or evaluation subprocess, and the server.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
import tempfile
import threading
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import viser

from workbench.web import access, geometry
from workbench.web.gate import TokenPrompt, presented_token
from workbench.web.background import BatchJob, BatchSpec, EvaluationJob
from workbench.web.stage import TrialStage
from workbench.web.trial_worker import DEFAULT_TRIAL_FN, TrialRecording, TrialRequest, TrialWorker
from workbench.web.limits import ServeLimits
from workbench.web.live import RecognizerCache
from workbench.web.session import Session
from workbench.web.uploads import UploadSettings, add_uploaded_object, upload_dir
from workbench.core import paths
from workbench.core.errors import ConfigError, WorkbenchError
from workbench.objects.catalog import open_catalog
from workbench.data.trial_function import StreamingTrialFunction


@dataclass(frozen=True)
class ServeConfig:
    """Settings of the web UI.

    Attributes:
        host: interface to listen on (127.0.0.1: this machine only).
        port: TCP port (0..65535; 0 picks a free one).
        dataset: a dataset to offer in the Results tab (None: the last one collected, if any).
        display_hz: the most scene updates pushed per second during a trial (Hz).
        plot_hz: live plot and heat map updates per second (Hz); the full series is sent each time.
        runs_dir: where batch collections are written (default `paths.default_runs_dir()`: `./runs` of the cwd).
        root: base of relative dataset paths typed in the UI (default: the current directory).
        batch_workers: default worker processes of a batch collection.
        trial_fn: the worker's trial function (`workbench.data.trial_function.StreamingTrialFunction`), or its
            "module:function" name.
        stable_grasp_model: the GMM shown in the Stable grasp tab (None: data/stable_grasp/gmm.json).
        demonstrations: its demonstrations CSV (None: data/stable_grasp/demonstrations.csv).
        trial_config: the `TrialConfig` of every trial and batch (None: the defaults); its `catalog` names a
            user catalog whose objects join the built-in ones.
        allow_remote: the operator allows a host other machines can reach (required for one).
        token: the access token every tab must present (None: none; required unless `host` is loopback).
        data_dirs: where paths typed in the browser may point (None: `workbench.web.access.default_data_dirs`).
        limits: queued trials per tab and in all, collection size.
        uploads: whether the browser may add objects from mesh files, and the largest file; they go to the
            user catalog `<runs_dir>/uploaded_objects` (so not together with a `trial_config.catalog`).
    """

    host: str = "127.0.0.1"
    port: int = 8080
    dataset: Path | None = None
    display_hz: float = 30.0
    plot_hz: float = 5.0
    runs_dir: Path = field(default_factory=paths.default_runs_dir)
    root: Path = field(default_factory=Path.cwd)
    batch_workers: int = field(default_factory=lambda: max(1, (os.cpu_count() or 1) - 1))
    trial_fn: StreamingTrialFunction | str = DEFAULT_TRIAL_FN
    stable_grasp_model: Path | None = None
    demonstrations: Path | None = None
    trial_config: Any = None
    allow_remote: bool = False
    token: str | None = None
    data_dirs: tuple[Path, ...] | None = None
    limits: ServeLimits = field(default_factory=ServeLimits)
    uploads: UploadSettings = field(default_factory=UploadSettings)

    def __post_init__(self) -> None:
        if self.uploads.allowed and getattr(self.trial_config, "catalog", None) is not None:
            raise ConfigError("uploads go to the server's own catalog (<runs dir>/uploaded_objects); expected "
                              "either --allow-upload or --catalog, not both (add objects to your catalog with "
                              "`workbench objects add KEY --mesh FILE --catalog DIR`)")
        access.check_bind(self.host, allow_remote=self.allow_remote)
        if self.token is None and not access.is_loopback(self.host):
            raise ConfigError(f"a server on {self.host!r} needs an access token; expected a token (the command "
                              "line generates one with --allow-remote)")
        if self.token is not None:
            access.check_token(self.token)
        if self.data_dirs is not None:
            if not self.data_dirs:
                raise ConfigError("data_dirs: expected at least one directory (None: the default ones)")
            for d in self.data_dirs:
                if not Path(d).is_dir():
                    raise ConfigError(f"data directory {str(d)!r} is not a directory; expected an existing one")
        if not 0 <= int(self.port) <= 65535:
            raise ConfigError.out_of_range("port", self.port, "in 0..65535")
        if not 1 <= self.display_hz <= 120:
            raise ConfigError.out_of_range("display_hz", self.display_hz, "in [1, 120] Hz")
        if not 0.5 <= self.plot_hz <= self.display_hz:
            raise ConfigError.out_of_range("plot_hz", self.plot_hz, f"in [0.5, display_hz={self.display_hz}] Hz")
        if self.batch_workers < 1:
            raise ConfigError.out_of_range("batch_workers", self.batch_workers, ">= 1")

    def allowed_dirs(self) -> tuple[Path, ...]:
        """The data directories: paths typed in the browser must lie inside one of them."""
        return tuple(self.data_dirs) if self.data_dirs is not None else access.default_data_dirs(self.runs_dir)


class WorkbenchApp:
    """The running web UI.

    Args:
        config: its settings.
        worker: a trial worker to use (None: start one).
    """

    def __init__(self, config: ServeConfig | None = None, *, worker: TrialWorker | None = None):
        self.config = config or ServeConfig()
        self.trial_config = self.config.trial_config  # with the upload catalog once it exists
        self.upload_dir = upload_dir(self.config.runs_dir)
        self._use_upload_catalog()
        self.catalog = open_catalog(getattr(self.trial_config, "catalog", None))
        self.rest = geometry.rest_frame()
        self.stabilized_ready = (self.config.stable_grasp_model or paths.STABLE_GRASP_MODEL).exists()
        self.sessions: dict[int, Session] = {}
        self._sessions_lock = threading.Lock()
        self.batch: BatchJob | None = None
        self._batch_lock = threading.Lock()
        self.last_dataset: Path | None = self.config.dataset
        self._evaluations: list[EvaluationJob] = []
        self._eval_root = Path(tempfile.mkdtemp(prefix="workbench-serve-eval-"))
        self._model_figure: tuple[np.ndarray | None, str] | None = None
        self._closed = False
        # live recognition: fitted in the background, once per dataset; the --dataset one from the start
        self.recognizers = RecognizerCache()
        if self.config.dataset is not None:
            self.recognizers.request(self.config.dataset)
        self.worker = worker or TrialWorker(trial_fn=self.config.trial_fn, config=self.trial_config)
        self.stage = TrialStage(self.worker, self, display_hz=self.config.display_hz, limits=self.config.limits)
        self.server = viser.ViserServer(host=self.config.host, port=self.config.port, label="tactile workbench",
                                        verbose=False)
        self.server.scene.world_axes.visible = False
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._monitor_stop = threading.Event()
        self._monitor = threading.Thread(target=self._monitor_loop, name="job-monitor", daemon=True)
        self._monitor.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        """The page's address on this machine, with the token when there is one."""
        return access.page_url(self.config.host, self.port, self.config.token)

    # -- tabs ------------------------------------------------------------------------------------------------
    def _connect(self, client: viser.ClientHandle) -> None:
        token = self.config.token
        if token is None:
            self._open_session(client)
            return
        presented = presented_token(client)
        if access.token_matches(presented, token):
            self._open_session(client)
            return
        try:
            TokenPrompt(client, token, on_unlock=self._open_session, remembered_wrong=presented is not None,
                        log=lambda line: print(f"workbench serve: {line}", flush=True))
        except Exception:  # noqa: BLE001 - a tab that closed while being built
            traceback.print_exc()

    def _open_session(self, client: viser.ClientHandle) -> None:
        """Build a tab's GUI and scene (it has presented the token, or the server has none)."""
        try:
            session = Session(self, client)
        except Exception:  # noqa: BLE001 - a tab that closed while being built
            traceback.print_exc()
            return
        with self._sessions_lock:
            self.sessions[client.client_id] = session
        rec = self.stage.current
        if rec is not None:  # join the running trial
            session.on_trial_start(rec)
        session.refresh_replay_list()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._sessions_lock:
            self.sessions.pop(client.client_id, None)
        self.stage.cancel_waiting(client.client_id)
        rec = self.stage.current
        if rec is not None and rec.request.client_id == client.client_id and self.stage.paused:
            self.stage.resume()  # nobody is left to resume it

    def _each(self, name: str, *args: Any, **kwargs: Any) -> None:
        with self._sessions_lock:
            sessions = list(self.sessions.values())
        for s in sessions:
            try:
                getattr(s, name)(*args, **kwargs)
            except Exception:  # noqa: BLE001 - one broken tab must not stop the others
                traceback.print_exc()

    # -- StageListener ---------------------------------------------------------------------------------------
    def on_queue_changed(self, waiting: Sequence[TrialRequest], current: TrialRecording | None) -> None:
        self._each("on_queue_changed", list(waiting), current)

    def on_trial_start(self, rec: TrialRecording) -> None:
        self._each("on_trial_start", rec)

    def on_trial_frame(self, rec: TrialRecording, index: int) -> None:
        self._each("on_trial_frame", rec, index)

    def on_trial_end(self, rec: TrialRecording) -> None:
        self._each("on_trial_end", rec)
        stats = self.stage.stats
        detail = ""
        if stats.shown:
            detail = (f", {stats.shown} scene updates at {stats.rate_hz():.1f} Hz, the first "
                      f"{1000 * stats.submit_to_first_push_s[-1]:.0f} ms after it left the queue")
        message = f" ({rec.message})" if rec.message else ""
        print(f"workbench serve: trial {rec.request.label()} (tab {rec.request.client_id}): {rec.status}{message}; "
              f"{len(rec)} frames{detail}", flush=True)

    # -- batch collection ------------------------------------------------------------------------------------
    def start_batch(self, *, objects: Sequence[str], trials: int, conditions: Sequence[str], seed: int,
                    workers: int, out: Path | None = None) -> BatchJob:
        """Start a collection in the background; one runs at a time for the whole server.

        Args:
            objects: object keys.
            trials: trials per object and condition (>= 1).
            conditions: conditions to collect.
            seed: the collection seed (>= 0).
            workers: worker processes (>= 1).
            out: the dataset path (None: `runs_dir/web-<date>-<time>.parquet`).

        Returns:
            The running job; every tab is told about it.

        Raises:
            WorkbenchError: a collection is already running.
            LimitError: more trials than the server's `max_collection_trials`.
        """
        self.config.limits.check_collection(objects=len(objects), conditions=len(conditions), trials=int(trials))
        with self._batch_lock:
            if self.batch is not None and self.batch.poll() == "running":
                raise WorkbenchError("a collection is already running (see its progress above); cancel it or "
                                     "wait for it to finish")
            stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
            path = out or self.config.runs_dir / f"web-{stamp}.parquet"
            spec = BatchSpec(tuple(objects), int(trials), tuple(conditions), int(seed), int(workers), Path(path),
                             collect_args=self._collect_args())
            self.batch = BatchJob(spec)
        self._each("on_batch", self.batch)
        return self.batch

    def _collect_args(self) -> tuple[str, ...]:
        """`workbench collect` options that give a batch the server's trial settings (catalog included)."""
        if self.trial_config is None:
            return ()
        from workbench.protocol.settings import to_toml

        file = self._eval_root / "trial_config.toml"
        file.write_text(to_toml(self.trial_config), encoding="utf-8")
        return ("--config", str(file))

    # -- objects added from the browser ----------------------------------------------------------------------
    def _use_upload_catalog(self) -> None:
        """Trials and batches resolve objects through the upload catalog once it exists (also from a past run)."""
        from workbench.objects.catalog import CATALOG_FILE

        file = self.upload_dir / CATALOG_FILE
        if not self.config.uploads.allowed or not file.is_file():
            return
        from workbench.protocol.trial import TrialConfig

        self.trial_config = dataclasses.replace(self.trial_config or TrialConfig(), catalog=str(file))

    def add_object(self, *, filename: str, content: bytes, key: str, mass_kg: float, softness: str,
                   scale: float) -> tuple[Any, Any]:
        """Add an uploaded mesh as an object (see `workbench.web.uploads.add_uploaded_object`); every tab then lists it.

        Returns:
            (the new ObjectSpec, its MeshGeometry).

        Raises:
            AccessError, LimitError, CatalogError: as `add_uploaded_object`.
        """
        started = time.perf_counter()
        spec, geometry, _ = add_uploaded_object(self.upload_dir, self.config.uploads, filename=filename,
                                                content=content, key=key, mass_kg=mass_kg, softness=softness,
                                                scale=scale)
        self._use_upload_catalog()
        self.catalog = open_catalog(self.trial_config.catalog)
        self.worker.set_config(self.trial_config)  # sent with each trial: the worker process keeps running
        print(f"workbench serve: object {spec.key!r} added from an upload ({filename}, {len(content)} bytes) to "
              f"{self.upload_dir} in {time.perf_counter() - started:.2f} s", flush=True)
        self._each("on_catalog_changed")
        return spec, geometry

    def cancel_batch(self) -> None:
        """Cancel the running collection (any tab may)."""
        job = self.batch
        if job is not None:
            job.cancel()
            self._each("on_batch", job)

    # -- evaluation ------------------------------------------------------------------------------------------
    def start_evaluation(self, dataset: Path, *, curve_repeats: int = 10) -> EvaluationJob:
        """Evaluate a dataset in a subprocess; its report and plots go to a directory removed on close."""
        out = Path(tempfile.mkdtemp(prefix="eval-", dir=self._eval_root))
        job = EvaluationJob(dataset, out_dir=out, curve_repeats=curve_repeats)
        self._evaluations.append(job)
        return job

    @property
    def eval_root(self) -> Path:
        """A directory of this server's own files (evaluations, plots), removed on close."""
        return self._eval_root

    def dataset_default(self) -> Path | None:
        return self.last_dataset

    def model_figure(self, *, refresh: bool = False) -> tuple[np.ndarray | None, str]:
        """The stable-grasp model's figure (cached; `refresh` re-reads the files)."""
        if self._model_figure is None or refresh:
            from workbench.web.figures import stable_grasp_figure

            self._model_figure = stable_grasp_figure(model_path=self.config.stable_grasp_model,
                                                     demonstrations_path=self.config.demonstrations)
        return self._model_figure

    # -- background monitor ----------------------------------------------------------------------------------
    def _monitor_loop(self) -> None:
        announced: set[int] = set()
        while not self._monitor_stop.wait(0.5):
            try:
                self._monitor_once(announced)
            except Exception:  # noqa: BLE001 - the monitor must outlive a bug in one report
                traceback.print_exc()

    def _monitor_once(self, announced: set[int]) -> None:
        """Report the batch job's progress and end to every tab, and poll the tabs' evaluations."""
        job = self.batch
        if job is not None and id(job) not in announced:
            state = job.poll()
            self._each("on_batch", job)
            if state != "running":
                announced.add(id(job))
                if state == "done":
                    self.last_dataset = job.spec.out
                    self._each("set_dataset", job.spec.out)
                title = {"done": "Collection done", "failed": "Collection failed",
                         "cancelled": "Collection cancelled"}[state]
                self._each("notify", title, job.message or str(job.spec.out),
                           color={"done": "green", "failed": "red", "cancelled": "yellow"}[state])
        self._each("poll_evaluation")
        self._each("poll_recognition")

    # -- shutdown --------------------------------------------------------------------------------------------
    def close(self) -> None:
        """Stop everything this app started: stage, worker process, jobs, the server."""
        if self._closed:
            return
        self._closed = True
        self._monitor_stop.set()
        self.stage.close()
        self.worker.close()
        if self.batch is not None:
            self.batch.cancel()
        for job in self._evaluations:
            job.cancel()
        try:
            self.server.stop()
        except Exception:  # noqa: BLE001 - already stopping
            pass
        import shutil

        shutil.rmtree(self._eval_root, ignore_errors=True)

    def __enter__(self) -> "WorkbenchApp":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
