"""The wide view's Reopen tab (`workbench.web.panels.inspect`): a dataset's trial by its id,
"<dataset>:<object>/<condition>/<trial>" (the page's address `/?trial=...` opens the same): it is re-simulated by
the trial worker with the dataset's own settings (`workbench.data.reopen.rerun`), played in the scene with its live
plots, features and phases, and the page says whether its 45 features equal the dataset's row. Every tab of the
wide view opens its trials here (`open_trial`).
"""

from __future__ import annotations

import traceback
from typing import Any

import viser

from workbench.core.errors import WorkbenchError
from workbench.web import inspect, validation
from workbench.web.gate import run_javascript
from workbench.web.panels.host import SessionHost
from workbench.web.trial_worker import TrialRecording

#: The localStorage entry the page's `?trial=` is moved to (as the access token is, `workbench.web.gate`).
TRIAL_KEY = "workbench-trial"
ADOPT_URL_TRIAL_JS = """
try {
  const params = new URLSearchParams(window.location.search);
  const trial = params.get(%(param)s);
  if (trial !== null) {
    window.localStorage.setItem(%(key)s, trial);
    params.delete(%(param)s);
    const rest = params.toString();
    window.history.replaceState(null, document.title,
      window.location.pathname + (rest ? "?" + rest : "") + window.location.hash);
  }
} catch (e) { console.error("workbench: could not read the trial of the address", e); }
"""


class ReopenTab:
    """The Reopen tab of `workbench.web.panels.inspect.InspectPanel`."""

    app: SessionHost
    client: viser.ClientHandle

    def _build_reopen_tab(self, gui: viser.GuiApi) -> None:
        gui.add_markdown("Open a dataset's trial: it is simulated again with the dataset's own settings and "
                         "seed, in the scene, with its live plots, features and phases; the page then says "
                         "whether its features equal the dataset's. The page's address opens one too: "
                         "`/?trial=<dataset>:<object>/<condition>/<trial>`.")
        self.open_text = gui.add_text("trial id", "", hint="<dataset>:<object>/<condition>/<trial>, e.g. "
                                      "runs/web.parquet:apple/stabilized/3 (without the dataset: the one "
                                      "evaluated)")
        self.open_button = gui.add_button("Open trial", icon=viser.Icon.PLAYER_PLAY, color="green")
        self.open_md = gui.add_markdown("")

        self.open_button.on_click(lambda e: self.open_trial(self.open_text.value, where=self.open_md))

    def _resolve(self, text: str) -> tuple[Any, Any, dict[str, Any]]:
        config = self.app.config
        return inspect.resolve_trial(text, current=self._inspect_path or self.app.dataset_default(),
                                     root=config.root, within=config.allowed_dirs(),
                                     also=tuple(p for p in (config.dataset, self.app.last_dataset) if p is not None))

    def open_trial(self, text: str, *, where: viser.GuiMarkdownHandle | None = None, mark: bool = True) -> Any:
        """Re-simulate a dataset's trial through the trial worker; returns its request (None: refused).

        `mark`: ring it in the feature space as the trial opened (a comparison marks its two as A and B).
        """
        where = where or self.open_md
        try:
            tid, _, row = self._resolve(text)
            speed = validation.parse_speed(self.speed_dd.value)
            request, ahead = self.app.stage.submit(object_key=tid.object, condition=tid.condition,
                                                   seed=int(row["seed"]), client_id=self.id, speed=speed,
                                                   reopen=(str(tid.dataset), tid.key))
        except WorkbenchError as exc:
            self.refuse(where, exc)
            return None
        self._reopened[request.request_id] = (tid, row, where)
        self.open_text.value = f"{tid.dataset}:{tid.key}"
        if mark:
            self._space_marks["opened"] = tid
            self._show_space_marks()
        wait = f" ({ahead} ahead of it)" if ahead else ""
        where.content = f"Opening **{tid.key}** of `{tid.dataset.name}` as trial #{request.request_id}{wait} …"
        if where is not self.open_md:
            self.open_md.content = where.content
        print(f"workbench serve: tab {self.id} opens {tid.key} of {tid.dataset} (trial #{request.request_id})",
              flush=True)
        return request

    def _open_from_address(self) -> None:
        """The page's address names a trial (`?trial=...`): open it."""
        try:
            run_javascript(self.client, ADOPT_URL_TRIAL_JS % {"param": repr(inspect.TRIAL_PARAM),
                                                              "key": repr("viser-user:" + TRIAL_KEY)})
            value = self.client.local_storage.get_item(TRIAL_KEY, timeout=10.0)
            if not value:
                return
            self.client.local_storage.set_item(TRIAL_KEY, "")
        except (RuntimeError, TimeoutError):
            return
        except Exception:  # noqa: BLE001 - a tab that closed
            traceback.print_exc()
            return
        self.open_text.value = value
        self.show_wide()
        self.open_trial(value, where=self.open_md)

    def on_reopened_end(self, rec: TrialRecording) -> None:
        """A trial this tab reopened ended: say whether it reproduced the dataset's row."""
        entry = self._reopened.get(rec.request.request_id)
        if entry is None:
            return
        tid, row, where = entry
        s = rec.summary
        if "matches_dataset" not in s:
            text = f"⚠ **{tid.key}** could not be simulated again: {rec.message or rec.status}"
        else:
            if s["matches_dataset"]:
                verdict = (f"**matches the dataset's row**: status {s.get('status', rec.status)} and all 45 features "
                           "equal")
            else:
                d = s.get("largest_difference") or {}
                what = (f"{d.get('feature')} differs by {d.get('value')}" if d.get("value") is not None else
                        f"{d.get('feature')} is NaN on one side") if d else "the status differs"
                verdict = f"**differs from the dataset's row**: {what} (dataset: {s.get('dataset_status')})"
            notices = "".join(f"\n\n- {n}" for n in s.get("notices", []))
            text = f"Trial **{tid.key}** of `{tid.dataset.name}` ({rec.status}): {verdict}.{notices}"
        for handle in {id(h): h for h in (where, self.open_md, self.status_md)}.values():
            handle.content = text
        print(f"workbench serve: tab {self.id} reopened {tid.key} of {tid.dataset}: "
              f"matches_dataset={s.get('matches_dataset')}", flush=True)
        self._maybe_show_compare(rec.request.request_id)
