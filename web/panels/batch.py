"""The Batch tab: a collection in background processes (`workbench collect`), its progress and downloads."""

from __future__ import annotations

from typing import Any, Literal

import viser

from workbench.web import validation
from workbench.web.background import BatchJob
from workbench.web.panels.host import SessionHost
from workbench.core.errors import WorkbenchError


class BatchPanel:
    """The Batch tab of a `workbench.web.session.Session`."""

    app: SessionHost
    client: viser.ClientHandle

    def _build_batch_tab(self, gui: viser.GuiApi) -> None:
        gui.add_markdown("Collect a dataset in background processes (`workbench collect`). Objects: `all`, "
                         "`ycb`, `extra`, or keys separated by commas.")
        self.batch_objects = gui.add_text("objects", "all")
        self.batch_trials = gui.add_text("trials per object", "20", hint="per object and condition (the paper: 20)")
        self.batch_conditions = gui.add_dropdown("conditions", list(validation.BATCH_CONDITIONS),
                                                 initial_value="both")
        self.batch_seed = gui.add_text("collection seed", "0")
        self.batch_workers = gui.add_text("worker processes", str(self.app.config.batch_workers))
        self.batch_start = gui.add_button("Start collection", icon=viser.Icon.PLAYER_PLAY, color="green")
        self.batch_progress = gui.add_progress_bar(0.0, animated=False)
        self.batch_cancel = gui.add_button("Cancel", icon=viser.Icon.PLAYER_STOP, color="red", disabled=True)
        self.batch_md = gui.add_markdown("No collection running.")
        self.batch_limits_md = gui.add_markdown(self.app.config.limits.describe("collection"))
        self.download_parquet = gui.add_button("Download Parquet", icon=viser.Icon.DOWNLOAD, disabled=True)
        self.download_csv = gui.add_button("Download CSV", icon=viser.Icon.DOWNLOAD, disabled=True)
        self.batch_start.on_click(lambda event: self._start_batch())
        self.batch_cancel.on_click(lambda event: self.app.cancel_batch())
        self.download_parquet.on_click(lambda event: self._download("parquet"))
        self.download_csv.on_click(lambda event: self._download("csv"))
        self.on_batch(self.app.batch)

    def _start_batch(self) -> None:
        try:
            objects = validation.parse_objects(self.batch_objects.value, self.app.catalog)
            trials = validation.parse_trials(self.batch_trials.value)
            conditions = validation.parse_batch_conditions(self.batch_conditions.value)
            seed = validation.parse_seed(self.batch_seed.value)
            workers = validation.parse_workers(self.batch_workers.value)
        except WorkbenchError as exc:
            self.refuse(self.batch_md, exc)
            return
        try:
            self.app.start_batch(objects=objects, trials=trials, conditions=conditions, seed=seed, workers=workers)
        except WorkbenchError as exc:
            self.refuse(self.batch_md, exc)

    def on_batch(self, job: BatchJob | None) -> None:
        """Show the batch job's state (called by the app's monitor)."""
        if job is None:
            return
        done, total = job.progress()
        state = job.state
        self.batch_progress.value = 100.0 * done / max(total, 1)
        self.batch_progress.animated = state == "running"
        self.batch_cancel.disabled = state != "running"
        self.batch_start.disabled = state == "running"
        out = job.spec.out
        spec = job.spec
        what = f"{len(spec.objects)} objects × {', '.join(spec.conditions)} × {spec.trials} trials"
        if state == "running":
            rate = f", {job.elapsed_s / done:.1f} s per trial" if done else ""
            self.batch_md.content = f"Collecting {what}: **{done} / {total}** trials ({job.elapsed_s:.0f} s{rate})" \
                                    f" into `{out}`."
        elif state == "done":
            self.batch_md.content = f"**Done.** Collected {what} into `{out}` in {job.elapsed_s:.0f} s. {job.message}"
        else:
            self.batch_md.content = f"**Collection {state}:** {job.message}"
        self.download_parquet.disabled = not (state == "done" and out.exists())
        self.download_csv.disabled = not (state == "done" and job.csv_path.exists())

    def _download(self, kind: Literal["parquet", "csv"]) -> None:
        job = self.app.batch
        if job is None or job.state != "done":
            self.notify("Download", "no finished collection to download", color="yellow")
            return
        path = job.spec.out if kind == "parquet" else job.csv_path
        try:
            content = path.read_bytes()
        except OSError as exc:
            self.notify("Download failed", str(exc), color="red")
            return
        self.client.send_file_download(path.name, content, save_immediately=True)

    def set_dataset(self, path: Any) -> None:
        self.dataset_text.value = str(path)
