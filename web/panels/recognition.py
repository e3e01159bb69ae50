"""Live recognition: the top 5 objects after each phase of the trial shown, from the tab's fitted recognizer."""

from __future__ import annotations

from workbench.web.live import recognition_markdown
from workbench.web.trial_worker import TrialRecording


class RecognitionPanel:
    """The Trial tab's "live recognition (top 5)" folder of a `workbench.web.session.Session`."""

    def _recognition_text(self, rec: TrialRecording | None, index: int) -> str:
        if rec is None:
            return recognition_markdown(self.recognition, object_key=None, condition="", phase_features={})
        return recognition_markdown(self.recognition, object_key=rec.request.object_key,
                                    condition=rec.request.condition, phase_features=rec.features_by(index))

    def _show_recognition(self, rec: TrialRecording | None, index: int) -> None:
        """The top 5 of the trial shown at frame `index`, sent only when it changed (a phase ended, the fit
        finished)."""
        with self._lock:
            entry = self.recognition
            phases = tuple(rec.features_by(index)) if rec is not None else ()
            key = (id(rec), phases, id(entry), entry.state if entry is not None else None)
            self._recognition_at = (rec, index)
            if key == self._recognition_key:
                return
            self._recognition_key = key
            self.recognition_md.content = self._recognition_text(rec, index)

    def poll_recognition(self) -> None:
        """Refresh the panel when the recognizer's fit has ended (called by the app's monitor)."""
        rec, index = self._recognition_at
        self._show_recognition(rec, index)
