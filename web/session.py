"""One browser tab: its own scene, controls and plots, fed by the shared trial stage.

Each tab sees the live trial (whoever asked for it) unless it is replaying a finished one with the time slider.
Its controls send requests to the app through `SessionHost` (`workbench.web.app.WorkbenchApp` is one); the app calls
`on_*` methods back from the stage thread and the job monitor. GUI callbacks run in viser's thread pool, so
shared state is locked. The tab's panels are `workbench.web.panels.*`, one module each (the Trial, Batch, Results and Stable
grasp tabs, replay, live recognition, the plots); this class puts them together and shows the stage's frames.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Literal

import viser

from workbench.web import figures, geometry
from workbench.web.background import EvaluationJob
from workbench.web.geometry import Frame
from workbench.web.live import FittedDataset
from workbench.web.panels.batch import BatchPanel
from workbench.web.panels.host import ServeSettings, SessionHost
from workbench.web.panels.inspect import InspectPanel
from workbench.web.panels.model import ModelPanel
from workbench.web.panels.plots import PlotsPanel, plot_series, summary_markdown
from workbench.web.panels.recognition import RecognitionPanel
from workbench.web.panels.replay import ReplayPanel, replay_label
from workbench.web.panels.results import ResultsPanel
from workbench.web.panels.trial import TrialPanel
from workbench.web.scene import TrialScene
from workbench.web.trial_worker import TrialRecording, TrialRequest
from workbench.core.errors import AccessError, LimitError

#: Kept importable from here: what a tab needs from its server.
__all__ = ["ServeSettings", "Session", "SessionHost"]


class Session(TrialPanel, ReplayPanel, RecognitionPanel, BatchPanel, ResultsPanel, ModelPanel, PlotsPanel,
              InspectPanel):
    """The GUI and scene of one connected tab.

    Args:
        app: the server application.
        client: this tab's viser client.
    """

    def __init__(self, app: SessionHost, client: viser.ClientHandle):
        self.app = app
        self.client = client
        self.id = client.client_id
        self.mode: Literal["live", "replay"] = "live"
        self.replaying: TrialRecording | None = None
        self.evaluation: EvaluationJob | None = None
        self.report: dict[str, Any] | None = None
        self._lock = threading.RLock()
        self._last_plot_wall = 0.0
        self._shown_phase = ""
        self._shown: Frame = app.rest
        self._live_rec: TrialRecording | None = None
        # live recognition: the dataset this tab recognizes with (the last it evaluated, else --dataset), and
        # the trial and frame its panel shows
        dataset = app.config.dataset
        self.recognition: FittedDataset | None = app.recognizers.request(dataset) if dataset else None
        self._recognition_at: tuple[TrialRecording | None, int] = (None, -1)
        self._recognition_key: tuple | None = None
        client.scene.configure_environment_map(None)
        client.scene.configure_default_lights(True, cast_shadow=False)  # shadows halve software-GL frame rates
        self.scene = TrialScene(client.scene, app.rest)
        self._build_gui()
        self._set_camera("hand")
        # the server's log names every tab that got the controls (a tab behind the token prompt has none yet)
        print(f"workbench serve: tab {self.id} opened the workbench", flush=True)

    def _build_gui(self) -> None:
        gui = self.client.gui
        gui.configure_theme(control_width="large", show_share_button=False, brand_color=(40, 90, 160))
        gui.main_panel.dock_left()
        gui.add_markdown("**Tactile workbench**: Regoli et al., ICAR 2017, in simulation. Run a trial to watch "
                         "the iCub hand pinch, stabilize, squeeze and wrap an object.")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Trial", viser.Icon.HAND_GRAB):
            self._build_trial_tab(gui)
        with tabs.add_tab("Batch", viser.Icon.DATABASE):
            self._build_batch_tab(gui)
        with tabs.add_tab("Results", viser.Icon.CHART_BAR):
            self._build_results_tab(gui)
        with tabs.add_tab("Stable grasp", viser.Icon.CHART_DOTS):
            self._build_model_tab(gui)
        self.plots_panel = gui.add_panel()
        with self.plots_panel.add_tab("Live plots", viser.Icon.CHART_LINE):
            self._build_plots(gui)
        with self.plots_panel.add_tab("Features", viser.Icon.TABLE):
            self.features_md = gui.add_markdown("_the 45 features appear here when a trial is done_")
        with self.plots_panel.add_tab("Settings", viser.Icon.SETTINGS):
            gui.add_markdown(figures.settings_markdown(self.app.config.trial_config))
        self.plots_panel.dock_right()
        self.plots_panel.set_width(430)
        self._build_inspect_panel(gui)

    def notify(self, title: str, body: str, *, color: str | None = None, seconds: float | None = 6.0) -> None:
        try:
            self.client.add_notification(title, body, color=color, auto_close_seconds=seconds)
        except Exception:  # noqa: BLE001 - a tab that just closed
            pass

    def refuse(self, where: viser.GuiMarkdownHandle, error: Exception) -> None:
        """Show why an input was refused, in the panel and as a notification."""
        # the message as text: markdown would take a "<trial>" in it for an HTML tag and drop it
        text = str(error).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
        where.content = f"⚠ **Refused:** {text}"
        print(f"workbench serve: tab {self.id} refused: {error}", flush=True)  # the server's log says it too
        title = {LimitError: "Over a limit of this server", AccessError: "Not allowed on this server"}.get(
            type(error), "Invalid input")
        self.notify(title, str(error), color="red")

    def _show(self, rec: TrialRecording, index: int, *, plots: bool, status: str | None = None) -> None:
        frame = rec.frames[index]
        self._shown = frame
        with self.client.atomic():
            self.scene.show(frame)
        now = time.monotonic()
        # the GUI (markdown, charts, image) costs the browser more than the scene: it follows at plot_hz,
        # and at once when the phase changes
        if plots or frame.phase != self._shown_phase or now - self._last_plot_wall >= 1.0 / self.app.config.plot_hz:
            self._last_plot_wall, self._shown_phase = now, frame.phase
            t0 = rec.frames[0].t_s
            self.phase_md.content = figures.phase_markdown(frame.phase, frame.t_s - t0,
                                                           rec.duration_s if rec.done else None, status=status)
            rows = rec.rows(index)
            for key, handle in self.plots.items():
                handle.data = plot_series(rows, key)
            self.heatmap.image = geometry.taxel_heatmap({"thumb": frame.taxels("thumb"),
                                                         "middle": frame.taxels("middle")})
        self._show_recognition(rec, index)  # after the phase line: the top 5 of a phase follow its end

    def on_queue_changed(self, waiting: list[TrialRequest], current: TrialRecording | None) -> None:
        mine = [r for r in waiting if r.client_id == self.id]
        if mine:
            ahead = [k + (1 if current is not None else 0) for k, r in enumerate(waiting) if r.client_id == self.id]
            who = f" (now: {current.request.label()}, tab {current.request.client_id})" if current else ""
            self.status_md.content = (f"Your trial {mine[0].label()} **waits**: {ahead[0]} ahead of it{who}."
                                      + (f" {len(mine) - 1} more of yours queued." if len(mine) > 1 else ""))

    def on_trial_start(self, rec: TrialRecording) -> None:
        with self._lock:
            self._on_trial_start(rec)

    def _on_trial_start(self, rec: TrialRecording) -> None:
        r = rec.request
        mine = r.client_id == self.id
        if mine:
            self.status_md.content = f"▶ Your trial {r.label()} is **running**."
            self.pause_button.disabled = False
            self.pause_button.label, self.pause_button.icon = "Pause", viser.Icon.PLAYER_PAUSE
        elif self.mode == "live":
            self.status_md.content = f"▶ Watching trial {r.label()} from tab {r.client_id}."
        if self.mode == "live":
            self.scene.set_object(self.app.catalog[r.object_key])
            self._last_plot_wall = 0.0
            for key, handle in self.plots.items():
                handle.data = plot_series([], key)
            self.features_md.content = "_the 45 features appear here when the trial is done_"
            self._show_recognition(rec, -1)

    def on_trial_frame(self, rec: TrialRecording, index: int) -> None:
        if self.mode != "live":
            return
        last = rec.done and index == len(rec) - 1
        paused = " (paused)" if self.app.stage.paused else ""
        self._show(rec, index, plots=last, status=f"{rec.request.label()}{paused}")

    def on_trial_end(self, rec: TrialRecording) -> None:
        r = rec.request
        mine = r.client_id == self.id
        ok = rec.status == "ok"
        outcome = "**completed**: all 45 features recorded" if ok else f"**failed ({rec.status})**: {rec.message}"
        text = f"Trial {r.label()} {outcome}"
        if mine:
            self.pause_button.disabled = True
            self.status_md.content = text + "."
            self.notify("Trial done" if ok else f"Trial failed: {rec.status}", text.replace("**", ""),
                        color="green" if ok else "red", seconds=8.0 if ok else None)
        elif self.mode == "live":
            self.status_md.content = text + f" (tab {r.client_id})."
        self.refresh_replay_list()
        self.on_reopened_end(rec)
        if self.mode == "live":
            self.features_md.content = summary_markdown(rec)
            if len(rec):
                self._show(rec, len(rec) - 1, plots=True, status=rec.status)
                self._suppress_select(replay_label(rec))
