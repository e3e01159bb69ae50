"""Replay: a tab leaves the live trial to scrub through a finished one with the time slider, and comes back."""

from __future__ import annotations

import viser

from workbench.web import figures
from workbench.web.panels.host import SessionHost
from workbench.web.panels.plots import summary_markdown
from workbench.web.trial_worker import TrialRecording

NO_TRIAL = "(no finished trial yet)"


class ReplayPanel:
    """The Trial tab's "replay a finished trial" folder of a `workbench.web.session.Session`."""

    app: SessionHost
    client: viser.ClientHandle

    def _finished(self) -> dict[str, TrialRecording]:
        return {replay_label(r): r for r in self.app.stage.finished if len(r)}

    def refresh_replay_list(self) -> None:
        options = list(self._finished()) or [NO_TRIAL]
        current = self.replay_dd.value
        self.replay_dd.options = options
        if current in options:
            self.replay_dd.value = current

    def _start_replay(self, label: str, *, at_s: float | None = None) -> None:
        rec = self._finished().get(label)
        if rec is None:
            return
        with self._lock:
            self.mode, self.replaying = "replay", rec
        self.scene.set_object(self.app.catalog[rec.request.object_key])
        self.replay_slider.max = max(rec.duration_s, 0.02)
        self.replay_slider.disabled = False
        self.live_button.disabled = False
        t = rec.duration_s if at_s is None else at_s
        self.replay_slider.value = round(t / 0.02) * 0.02
        self._replay_at(t)
        self.features_md.content = summary_markdown(rec)

    def _replay_at(self, t_s: float) -> None:
        with self._lock:
            rec = self.replaying
            if rec is None:
                label = self.replay_dd.value
                if label == NO_TRIAL:
                    return
                self._start_replay(label, at_s=t_s)
                return
            self.mode = "replay"
        i = rec.index_at(t_s)
        if i >= 0:
            self._show(rec, i, plots=True, status=f"replaying {rec.request.label()} ({rec.status})")

    def _back_to_live(self) -> None:
        with self._lock:
            self.mode, self.replaying = "live", None
        self.live_button.disabled = True
        rec = self.app.stage.current
        if rec is not None and len(rec):
            self.scene.set_object(self.app.catalog[rec.request.object_key])
            self._show(rec, max(0, self.app.stage.shown_index), plots=True)
        else:
            self.scene.set_object(None)
            self._shown = self.app.rest
            self.scene.show(self.app.rest)
            self.phase_md.content = figures.phase_markdown("open", 0.0, None, status="waiting for a trial")
            self._show_recognition(None, -1)

    def _suppress_select(self, label: str) -> None:
        """Select the trial in the replay list without leaving live mode (programmatic updates are ignored)."""
        if label in self.replay_dd.options:
            self.replay_dd.value = label
            self.replay_slider.disabled = False
            rec = self._finished()[label]
            self.replay_slider.max = max(rec.duration_s, 0.02)
            self.replay_slider.value = self.replay_slider.max



def replay_label(rec: TrialRecording) -> str:
    return f"{rec.request.label()}: {rec.status}"

