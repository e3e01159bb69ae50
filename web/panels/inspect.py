"""The wide view: from a confusion to its grasps (issue 29). A panel of its own, floated over the scene at the
width its tables need, with four tabs:

- **Confusions**: Tables I and II with the paper's figures, the comparison, the accuracy bars, the confusion matrix of
  the chosen condition and feature set, and under it the matrix as a grid of buttons (one row per true object,
  one button per non-empty cell): a cell lists its trials (true, predicted, top scores, fold), one click on a
  trial opens it. The outcome table (ok, dropped, unstable, ... per object) links the failed trials the same way.
- **Reopen**: a dataset's trial by its id, "<dataset>:<object>/<condition>/<trial>" (the page's address
  `/?trial=...` opens the same): it is re-simulated by the trial worker with the dataset's own settings
  (`workbench.data.reopen.rerun`), played in the scene with its live plots, features and phases, and the page
  says whether its 45 features equal the dataset's row.
- **Compare**: two trials, e.g. a misclassified apple and the baseball it was taken for: the second hand beside
  the first in the scene, their taxel maps, forces and joint angles overlaid on one time axis, and the
  differences of their features.
- **Feature space**: the chosen feature set of the dataset in 2-D (`workbench.learning.feature_space`: PCA, or
  t-SNE), drawn in the scene away from the hand, one colour per object, the wide view minimized to show it. The
  trials in view are ringed and named there (the one last opened, and a comparison's A and B); a click on a point
  opens its trial (the nearest point of the click, within `PICK_RADIUS_M`).

viser shows its notifications at the scene's top left, where the wide view's tab bar is; `NOTICES_AT_BOTTOM_JS`
moves them to the bottom left, under the wide view (its persistent "Software WebGL rendering detected" notice, on
a machine without a GPU, would otherwise hide the tabs until closed).

The logic is `workbench.web.inspect`'s (no viser there); this mixin only draws.
"""

from __future__ import annotations

import threading
import traceback
from pathlib import Path
from typing import Any

import numpy as np
import viser

from workbench.core.errors import WorkbenchError
from workbench.protocol.features import FEATURE_SETS
from workbench.protocol.results import CONDITIONS
from workbench.web import figures, geometry, inspect, validation
from workbench.web.gate import run_javascript
from workbench.web.panels.host import SessionHost
from workbench.web.panels.plots import PLOTS, plot_series
from workbench.web.scene import TrialScene
from workbench.web.trial_worker import TrialRecording

#: Where the compare view's second hand stands: beside the first, along the world's y axis (m).
COMPARE_OFFSET_M = (0.0, 0.22, 0.0)
#: The feature-space plot in the scene: its centre (m, world) and the side of its square (m). Far from the hand,
#: so that the camera looking at it sees nothing else.
SPACE_CENTRE_M = np.array([0.0, 1.5, 0.0])
SPACE_SIDE_M = 0.5
#: A click on the feature space opens the trial of the nearest point if it is this close to the click (m, in the
#: plot's plane; the points' spacing is at least a point's size, 0.012 m, where they do not overlap).
PICK_RADIUS_M = 0.05
#: The feature space's legend: columns, and the height of a row (m).
LEGEND_COLUMNS, LEGEND_ROW_M = 3, 0.035
#: The camera looks at the plot's centre plus this (m): the plot sits in the upper part of the view, clear of the
#: notifications at the bottom left.
SPACE_LOOK_OFFSET_M = np.array([0.0, -0.14, 0.0])
#: One colour per object of the feature-space view (tab20's first ten, then its light shades).
PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207), (174, 199, 232), (255, 187, 120),
           (152, 223, 138), (255, 152, 150), (197, 176, 213), (196, 156, 148), (247, 182, 210), (199, 199, 199),
           (219, 219, 141), (158, 218, 229))
#: The wide panel's size (CSS pixels): readable at 1280 x 800, and its bottom clear of a notification of up to
#: 180 px at the bottom left (`NOTICES_AT_BOTTOM_JS`; viser's WebGL notice is 171 px high there).
WIDE_WIDTH_PX, WIDE_HEIGHT_PX = 860, 600
#: viser (client/src/App.tsx, NotificationsPanel) pins its notifications at the top left of the scene, where the
#: wide view's tabs are, and offers no setting; its "Software WebGL rendering detected" notice never closes by
#: itself. A style sheet moves them to the bottom left (Mantine's `mantine-Notifications-root` static class; the
#: inline `top` is overridden with !important). Idempotent: a tab built again adds no second sheet.
NOTICES_AT_BOTTOM_JS = """
if (!document.getElementById("workbench-notices")) {
  const style = document.createElement("style");
  style.id = "workbench-notices";
  style.textContent = ".mantine-Notifications-root { top: auto !important; bottom: 1em !important; }";
  document.head.appendChild(style);
}
"""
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
#: Compare plots: key -> (title, [(column, label)], scale), both trials overlaid (A solid, B dashed).
COMPARE_PLOTS: dict[str, tuple[str, list[tuple[str, str]], float]] = {
    "forces": ("Fingertip forces, A solid, B dashed (N)", [("f_thumb_n", "thumb"), ("f_middle_n", "middle")], 1.0),
    "pinch_joints": ("Thumb and middle joints, A solid, B dashed (deg)",
                     [(f"enc_{c}_deg", c) for c in geometry.PINCH_CHANNELS], 1.0),
    "wrap_joints": ("Index, ring and little joints, A solid, B dashed (deg)",
                    [(f"enc_{c}_deg", c) for c in geometry.WRAP_CHANNELS], 1.0),
}
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#bcbd22", "#e377c2")
NO_TRIALS = "(no trials)"


class InspectPanel:
    """The wide view of a `workbench.web.session.Session` (see the module's docstring)."""

    app: SessionHost
    client: viser.ClientHandle

    # -- building --------------------------------------------------------------------------------------------
    def _build_inspect_panel(self, gui: viser.GuiApi) -> None:
        self.predictions: list[inspect.Prediction] = []
        self._predictions_for: Any = None
        self._inspect_frame: Any = None  # the dataset the wide view shows
        self._inspect_path: Path | None = None
        # request id -> (TrialId, its dataset row, the markdown that shows how it went)
        self._reopened: dict[int, tuple[Any, dict[str, Any], viser.GuiMarkdownHandle]] = {}
        self._compare: dict[str, Any] = {}
        self._space: Any = None
        self._space_nodes: list[Any] = []
        self._space_rings: list[Any] = []
        self._cell_rows: list[Any] = []
        self._cell_trials: dict[str, inspect.Prediction] = {}
        self.wide = gui.add_panel()
        with self.wide.add_tab("Confusions", viser.Icon.TABLE):
            self.wide_md = gui.add_markdown("_Evaluate a dataset in the Results tab: its tables, confusions and "
                                            "outcomes appear here._")
            self.wide_bars = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="accuracy, stabilized vs "
                                           "benchmark", format="png", visible=False)
            self.cell_condition = gui.add_dropdown("confusion of", list(CONDITIONS), initial_value="stabilized")
            self.cell_set = gui.add_dropdown("from features", list(FEATURE_SETS), initial_value="all")
            self.wide_confusion = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="confusion matrix",
                                                format="png", visible=False)
            self.cells_md = gui.add_markdown("")
            self.cells_folder = gui.add_folder("confusion cells (row: true object; a button: a predicted object "
                                               "and its trials)")
            self.cell_md = gui.add_markdown("")
            self.cell_trials = gui.add_button_group("open trial", [NO_TRIALS], visible=False)
            self.cell_open_md = gui.add_markdown("")
            self.outcome_md = gui.add_markdown("")
            self.failed_trials = gui.add_button_group("open failed trial", [NO_TRIALS], visible=False)
            self.failed_open_md = gui.add_markdown("")
        with self.wide.add_tab("Reopen", viser.Icon.HAND_GRAB):
            gui.add_markdown("Open a dataset's trial: it is simulated again with the dataset's own settings and "
                             "seed, in the scene, with its live plots, features and phases; the page then says "
                             "whether its features equal the dataset's. The page's address opens one too: "
                             "`/?trial=<dataset>:<object>/<condition>/<trial>`.")
            self.open_text = gui.add_text("trial id", "", hint="<dataset>:<object>/<condition>/<trial>, e.g. "
                                          "runs/web.parquet:apple/stabilized/3 (without the dataset: the one "
                                          "evaluated)")
            self.open_button = gui.add_button("Open trial", icon=viser.Icon.PLAYER_PLAY, color="green")
            self.open_md = gui.add_markdown("")
        with self.wide.add_tab("Compare", viser.Icon.ARROWS_DIFF):
            gui.add_markdown("Two trials side by side: B's hand stands beside A's in the scene; their forces and "
                             "joints on one time axis, their taxels, and their features' differences.")
            self.compare_a = gui.add_text("trial A", "", hint="<dataset>:<object>/<condition>/<trial>")
            self.compare_b = gui.add_text("trial B", "", hint="<dataset>:<object>/<condition>/<trial>")
            self.compare_set = gui.add_dropdown("features compared", list(FEATURE_SETS), initial_value="all")
            self.compare_button = gui.add_button("Compare", icon=viser.Icon.ARROWS_DIFF, color="green")
            self.compare_md = gui.add_markdown("")
            self.compare_slider = gui.add_slider("time (s)", min=0.0, max=1.0, step=0.02, initial_value=0.0,
                                                 disabled=True)
            self.compare_taxels = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="taxels, A above B",
                                                format="png", visible=False)
            self.compare_plots = {key: self._compare_plot(gui, key) for key in COMPARE_PLOTS}
            self.compare_diff_md = gui.add_markdown("")
        with self.wide.add_tab("Feature space", viser.Icon.CHART_DOTS):
            self.space_set = gui.add_dropdown("feature set", list(FEATURE_SETS), initial_value="all")
            self.space_condition = gui.add_dropdown("condition", list(CONDITIONS), initial_value="stabilized")
            self.space_method = gui.add_dropdown("projection", ["pca", "tsne"], initial_value="pca",
                                                 hint="PCA of the standardized features; t-SNE (seeded) as an option")
            self.space_button = gui.add_button("Draw the feature space", icon=viser.Icon.CHART_DOTS, color="green")
            self.space_md = gui.add_markdown("")
            self.space_marks_md = gui.add_markdown("")
            self.space_selected = gui.add_markdown("")
        run_javascript(self.client, NOTICES_AT_BOTTOM_JS)
        self.wide.float(x=8, y=8, width=WIDE_WIDTH_PX, height=WIDE_HEIGHT_PX)
        self.wide.minimize()
        # the trials the feature space rings: "opened" (the last one this tab opened), "A" and "B" (a comparison)
        self._space_marks: dict[str, Any] = {}  # role -> TrialId

        self.cell_condition.on_update(lambda e: self._show_inspect_results())
        self.cell_set.on_update(lambda e: self._show_inspect_results())
        self.cell_trials.on_click(lambda e: self._open_listed(e.target.value, self.cell_open_md))
        self.failed_trials.on_click(lambda e: self._open_listed(e.target.value, self.failed_open_md))
        self.open_button.on_click(lambda e: self.open_trial(self.open_text.value, where=self.open_md))
        self.compare_button.on_click(lambda e: self.compare(self.compare_a.value, self.compare_b.value))
        self.compare_slider.on_update(lambda e: e.client is not None and self._compare_at(
            float(self.compare_slider.value)))
        self.space_button.on_click(lambda e: self.draw_feature_space())
        threading.Thread(target=self._open_from_address, name="trial-address", daemon=True).start()

    def _compare_plot(self, gui: viser.GuiApi, key: str) -> Any:
        title, spec, _ = COMPARE_PLOTS[key]
        series = [{"label": "t (s)"}]
        for dashed, who in ((False, "A"), (True, "B")):
            series += [{"label": f"{who} {label}", "stroke": COLORS[k % len(COLORS)], "width": 1.5,
                        **({"dash": [6, 4]} if dashed else {})} for k, (_, label) in enumerate(spec)]
        return gui.add_uplot(self._compare_series([], [], key), tuple(series), title=title,
                             scales={"x": {"time": False}}, aspect=3.0, legend={"show": True, "live": False})

    @staticmethod
    def _compare_series(rows_a: list, rows_b: list, key: str) -> tuple[np.ndarray, ...]:
        _, spec, scale = COMPARE_PLOTS[key]
        data = inspect.aligned_series(rows_a, rows_b, [c for c, _ in spec], scale=scale)
        return tuple(np.nan_to_num(a, nan=0.0) if k == 0 else a for k, a in enumerate(data))

    def show_wide(self) -> None:
        """Open the wide view (it starts minimized: the scene stays in sight until it is asked for)."""
        self.wide.expand()

    # -- results ---------------------------------------------------------------------------------------------
    def on_evaluation_done(self, job: Any) -> None:
        """An evaluation of this tab ended: its tables, confusions and outcomes go to the wide view."""
        report = job.report or {}
        self.wide_md.content = figures.accuracy_markdown(report)
        bars = job.image("accuracy_bars.png")
        if bars is not None:
            self.wide_bars.image, self.wide_bars.visible = figures.read_png(bars), True
        try:
            from workbench.data.schema import read_dataset

            frame = read_dataset(job.dataset)
        except WorkbenchError as exc:
            self.cells_md.content = f"⚠ cannot read the dataset for its trials: {exc}"
            return
        self._inspect_frame, self._inspect_path = frame, Path(job.dataset)
        self.predictions = inspect.predictions_of(report)
        conditions = [c for c in CONDITIONS if c in report.get("confusions", {})] or list(CONDITIONS)
        self.cell_condition.options = conditions
        if not self.predictions:
            self.cells_md.content = ("⚠ This report has no per-trial predictions (`predictions`: an older "
                                     "`workbench evaluate` wrote it); evaluate the dataset again to open its cells.")
        self._show_inspect_results()
        self.show_wide()

    def _show_inspect_results(self) -> None:
        condition, name = self.cell_condition.value, self.cell_set.value
        job = getattr(self, "evaluation", None)
        if job is not None and job.report is not None:
            confusion = job.report.get("confusions", {}).get(condition, {}).get(name)
            if confusion is not None:
                from workbench.learning.plots import confusion_name, plot_confusion

                path = job.out_dir / confusion_name(condition, name)
                if not path.exists():
                    plot_confusion(confusion, title=f"{condition}, {name}", path=path)
                self.wide_confusion.image, self.wide_confusion.visible = figures.read_png(path), True
        if self._inspect_frame is not None:
            self.outcome_md.content = inspect.outcome_markdown(self._inspect_frame, condition=condition)
            failed = [key for key, _, _ in inspect.failed_trials(self._inspect_frame, condition=condition)]
            self.failed_trials.options = failed or [NO_TRIALS]
            self.failed_trials.visible = bool(failed)
        if not self.predictions:
            return
        cells = inspect.confusion_cells(self.predictions, condition=condition, feature_set=name)
        for handle in self._cell_rows:
            handle.remove()
        self._cell_rows = []
        self._cells = cells
        with self.cells_folder:
            for true in sorted({t for t, _ in cells}):
                options = [inspect.cell_label(p, len(v)) for (t, p), v in cells.items() if t == true]
                row = self.client.gui.add_button_group(f"{true} →", options)
                row.on_click(lambda e, true=true: self._show_cell(true, e.target.value))
                self._cell_rows.append(row)
        wrong = sum(len(v) for (t, p), v in cells.items() if t != p)
        total = sum(len(v) for v in cells.values())
        self.cells_md.content = (f"**{condition}, {name}**: {total} trials, {wrong} misrecognized. Click a cell "
                                 "below to list its trials; click a trial to open it.")

    def _show_cell(self, true: str, label: str) -> None:
        cells = getattr(self, "_cells", {})
        predicted = next((p for (t, p), v in cells.items() if t == true and inspect.cell_label(p, len(v)) == label),
                         None)
        if predicted is None:
            return
        trials = cells[(true, predicted)]
        self.cell_md.content = inspect.cell_markdown(true, predicted, trials)
        self._cell_trials = {p.trial_id: p for p in trials}
        self.cell_trials.options = list(self._cell_trials)
        self.cell_trials.visible = True
        print(f"workbench serve: tab {self.id} lists cell {true} -> {predicted}: {len(trials)} trials", flush=True)

    def _open_listed(self, key: str, where: viser.GuiMarkdownHandle) -> None:
        if key == NO_TRIALS:
            return
        self.open_trial(key, where=where)

    # -- opening a dataset's trial ---------------------------------------------------------------------------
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

    # -- compare ---------------------------------------------------------------------------------------------
    def compare(self, text_a: str, text_b: str) -> bool:
        """Open two trials (each re-simulated, one after the other) and compare them once both have ended."""
        try:
            resolved = [self._resolve(t) for t in (text_a, text_b)]
        except WorkbenchError as exc:
            self.refuse(self.compare_md, exc)
            return False
        requests = []
        for text in (text_a, text_b):
            request = self.open_trial(text, where=self.compare_md, mark=False)
            if request is None:
                return False
            requests.append(request.request_id)
        self._compare = {"requests": requests, "rows": [r for _, _, r in resolved],
                         "keys": [tid.key for tid, _, _ in resolved]}
        for role, (tid, _, _) in zip("AB", resolved):
            self._space_marks[role] = tid
        self._show_space_marks()
        self.compare_md.content = (f"Simulating A = **{resolved[0][0].key}** and B = **{resolved[1][0].key}** "
                                   "(one after the other, in the scene) …")
        return True

    def _maybe_show_compare(self, ended: int) -> None:
        """Show the comparison once both its trials have ended (`ended`: the request that just did; another
        trial opened after a comparison does not show it again)."""
        wanted = self._compare.get("requests")
        if not wanted or ended not in wanted or "recs" in self._compare:
            return
        finished = {r.request.request_id: r for r in self.app.stage.finished}
        if not all(w in finished for w in wanted):
            return
        a, b = (finished[w] for w in wanted)
        self._compare["recs"] = (a, b)
        if not hasattr(self, "compare_scene"):
            self.compare_scene = TrialScene(self.client.scene, self.app.rest, root="/compare",
                                            offset_m=COMPARE_OFFSET_M)
        self.compare_scene.root_frame.visible = True
        self.compare_scene.set_object(self.app.catalog[b.request.object_key])
        duration = max(a.duration_s, b.duration_s, 0.02)
        self.compare_slider.max = duration
        self.compare_slider.disabled = False
        self.compare_slider.value = round(duration / 0.02) * 0.02
        rows_a, rows_b = a.rows(len(a) - 1), b.rows(len(b) - 1)
        for key, handle in self.compare_plots.items():
            handle.data = self._compare_series(rows_a, rows_b, key)
        fa = a.summary.get("features") or self._compare["rows"][0]
        fb = b.summary.get("features") or self._compare["rows"][1]
        ka, kb = self._compare["keys"]
        self.compare_diff_md.content = inspect.feature_difference_markdown(
            fa, fb, feature_set=self.compare_set.value, names=(f"A {ka}", f"B {kb}"))
        self.compare_md.content = (f"**A** = `{ka}` ({a.status}, {a.duration_s:.2f} s) in front, **B** = `{kb}` "
                                   f"({b.status}, {b.duration_s:.2f} s) beside it. Move the time slider to see "
                                   "both at one moment.")
        self._compare_at(duration)
        print(f"workbench serve: tab {self.id} compares {ka} with {kb}", flush=True)

    def _compare_at(self, t_s: float) -> None:
        recs = self._compare.get("recs")
        if not recs:
            return
        a, b = recs
        ia, ib = a.index_at(t_s), b.index_at(t_s)
        if ia >= 0:
            with self._lock:
                self.mode, self.replaying = "replay", a
            self.live_button.disabled = False  # the Trial tab's "Back to live" leaves the comparison
            self._show(a, ia, plots=True, status=f"compare: A {self._compare['keys'][0]}")
        if ib >= 0:
            with self.client.atomic():
                self.compare_scene.show(b.frames[ib])
        taxels = []
        for rec, i in ((a, ia), (b, ib)):
            frame = rec.frames[i] if i >= 0 else self.app.rest
            taxels.append(geometry.taxel_heatmap({"thumb": frame.taxels("thumb"), "middle": frame.taxels("middle")}))
        self.compare_taxels.image = np.concatenate([taxels[0], np.full((6, taxels[0].shape[1], 3), 255, np.uint8),
                                                    taxels[1]], axis=0)
        self.compare_taxels.visible = True

    # -- the feature space -----------------------------------------------------------------------------------
    def draw_feature_space(self) -> bool:
        """Project the dataset's chosen feature set and draw one point per ok trial in the scene."""
        from workbench.learning.feature_space import project

        if self._inspect_frame is None:
            self.refuse(self.space_md, WorkbenchError("no dataset yet: evaluate one in the Results tab first"))
            return False
        try:
            space = project(self._inspect_frame, feature_set=self.space_set.value, method=self.space_method.value,
                            seed=0, condition=self.space_condition.value)
        except WorkbenchError as exc:
            self.refuse(self.space_md, exc)
            return False
        for node in self._space_nodes + self._space_rings:
            node.remove()
        self._space_nodes, self._space_rings = [], []
        scene = self.client.scene
        lo, hi = space.xy.min(axis=0), space.xy.max(axis=0)
        span = float(max((hi - lo).max(), 1e-9))
        points = SPACE_CENTRE_M + np.c_[(space.xy - (lo + hi) / 2) / span * SPACE_SIDE_M, np.zeros(len(space.xy))]
        self._space = (space, points)
        objects = sorted(set(space.objects))
        legend = []
        self._space_nodes.append(scene.add_grid("/feature_space/grid", width=SPACE_SIDE_M * 1.1,
                                                height=SPACE_SIDE_M * 1.1, cell_size=SPACE_SIDE_M / 10,
                                                position=tuple(SPACE_CENTRE_M - [0, 0, 0.002]),
                                                shadow_opacity=0.0))
        axes = ("PC1, PC2" if space.method == "pca" else "t-SNE 1, 2")
        explained = (f" ({100 * space.explained[0]:.0f} % and {100 * space.explained[1]:.0f} % of the variance)"
                     if space.explained is not None else "")
        # the title and the legend above the plot (the notifications take the bottom left), the legend in
        # LEGEND_COLUMNS columns: the wide view is minimized while the plot is looked at
        rows = -(-len(objects) // LEGEND_COLUMNS)
        corner = SPACE_CENTRE_M + [-SPACE_SIDE_M * 0.55, SPACE_SIDE_M * 0.55 + 0.03, 0.0]
        self._space_nodes.append(scene.add_label("/feature_space/title", f"{self.space_condition.value}, "
                                                 f"{space.feature_set}: {axes}{explained}",
                                                 position=tuple(corner + [0.0, LEGEND_ROW_M * rows, 0.0]),
                                                 anchor="bottom-left"))
        for k, obj in enumerate(objects):
            mask = np.array(space.objects) == obj
            color = PALETTE[k % len(PALETTE)]
            cloud = scene.add_point_cloud(f"/feature_space/{obj}", points[mask].astype(np.float32),
                                          np.tile(np.array(color, np.uint8), (int(mask.sum()), 1)),
                                          point_size=0.012, point_shape="circle", precision="float32")
            self._space_nodes.append(cloud)
            legend.append(f"<span style='color:rgb{color}'>●</span> {obj} ({int(mask.sum())})")
            row, column = divmod(k, LEGEND_COLUMNS)
            at = corner + [0.01 + column * SPACE_SIDE_M * 1.1 / LEGEND_COLUMNS, LEGEND_ROW_M * (rows - 1 - row), 0.0]
            self._space_nodes.append(scene.add_icosphere(f"/feature_space/legend/{obj}/dot", radius=0.008,
                                                         color=color, position=tuple(at)))
            self._space_nodes.append(scene.add_label(f"/feature_space/legend/{obj}/label",
                                                     f"{obj} ({int(mask.sum())})", position=tuple(at + [0.02, 0, 0]),
                                                     anchor="center-left"))
        # viser's point clouds take no clicks: a faint square under the plot does, and the click's ray picks the
        # nearest point on the plot's plane
        half = SPACE_SIDE_M * 0.55
        pad = scene.add_mesh_simple(
            "/feature_space/pad", vertices=np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0],
                                                     [-half, half, 0.0]], np.float32),
            faces=np.array([[0, 1, 2], [0, 2, 3]], np.uint32), color=(200, 200, 200), opacity=0.15,
            side="double", position=tuple(SPACE_CENTRE_M - [0, 0, 0.001]))
        pad.on_click(lambda e: self._space_clicked(e.ray_origin, e.ray_direction))
        self._space_nodes.append(pad)
        self.space_md.content = (f"**{len(space.trial_ids)} ok trials drawn**, {self.space_condition.value}, "
                                 f"{space.feature_set}, {axes}{explained}, in the scene (this view is minimized to "
                                 "show it; its bar expands it again). Click a point to open its trial; the trial "
                                 "plays at the hand (the Trial tab's camera buttons look at it).\n\n"
                                 + " · ".join(legend))
        self._show_space_marks()
        camera = self.client.camera
        with self.client.atomic():
            camera.up_direction = (0.0, 1.0, 0.0)
            camera.position = tuple(SPACE_CENTRE_M + SPACE_LOOK_OFFSET_M + [0.0, 0.0, 0.9])
            camera.look_at = tuple(SPACE_CENTRE_M + SPACE_LOOK_OFFSET_M)
        self.wide.minimize()  # it covers the scene: the plot is to be seen and clicked
        print(f"workbench serve: tab {self.id} drew the feature space: {len(space.trial_ids)} points, "
              f"{len(objects)} objects ({space.method}, {space.feature_set})", flush=True)
        return True

    def _in_space(self, tid: Any) -> bool:
        """Is this trial one of the drawn feature space's points (its dataset, its condition, ok)?"""
        if self._space is None or self._inspect_path is None:
            return False
        return (Path(tid.dataset).resolve() == self._inspect_path.resolve()
                and tid.key in self._space[0].trial_ids)

    def _show_space_marks(self) -> None:
        """Ring and name the marked trials in the feature space (drawn again whenever a mark changes)."""
        if self._space is None:
            return
        space, points = self._space
        for node in self._space_rings:
            node.remove()
        self._space_rings = []
        roles: dict[str, list[str]] = {}
        for role in ("A", "B", "opened"):
            tid = self._space_marks.get(role)
            if tid is not None and self._in_space(tid):
                roles.setdefault(tid.key, []).append(role)
        scene = self.client.scene
        for n, (key, names) in enumerate(roles.items()):
            at = points[space.trial_ids.index(key)]
            role = ", ".join(names)
            self._space_rings.append(scene.add_icosphere(f"/feature_space/marks/{n}/ring", radius=0.016,
                                                         color=(0, 0, 0), opacity=0.35, position=tuple(at)))
            self._space_rings.append(scene.add_label(f"/feature_space/marks/{n}/label", f"{role}: {key}",
                                                     position=tuple(at + [0.0, 0.022, 0.0]),
                                                     anchor="bottom-center"))
        self.space_marks_md.content = ("Ringed in the scene: " + "; ".join(
            f"{', '.join(names)} **{key}**" for key, names in roles.items())) if roles else ""
        print(f"workbench serve: tab {self.id} rings in the feature space: "
              + ("; ".join(f"{', '.join(names)} {key}" for key, names in roles.items()) or "none"), flush=True)

    def _space_clicked(self, origin: tuple[float, float, float], direction: tuple[float, float, float]) -> None:
        """A click on the feature space's pad: open the trial of the point nearest the click, if one is near."""
        if self._space is None:
            return
        space, points = self._space
        o, d = np.asarray(origin, float), np.asarray(direction, float)
        if abs(d[2]) < 1e-9:
            return
        hit = o + d * (SPACE_CENTRE_M[2] - o[2]) / d[2]  # the ray meets the plot's plane
        distance = np.linalg.norm(points[:, :2] - hit[:2], axis=1)
        i = int(np.argmin(distance))
        if distance[i] > PICK_RADIUS_M:
            self.space_selected.content = (f"No point within {100 * PICK_RADIUS_M:.0f} cm of the click (the nearest, "
                                           f"{space.trial_ids[i]}, is {100 * distance[i]:.1f} cm away).")
            return
        print(f"workbench serve: tab {self.id} clicked the feature space's point of {space.trial_ids[i]}", flush=True)
        self.open_space_point(space.trial_ids[i])

    def open_space_point(self, key: str) -> Any:
        """Open the trial of a feature-space point (its key "object/condition/trial"); it is ringed as opened."""
        if self._space is None or self._inspect_path is None:
            return None
        space, _ = self._space
        obj = space.objects[space.trial_ids.index(key)]
        self.space_selected.content = f"Clicked **{key}** ({obj})."
        return self.open_trial(f"{self._inspect_path}:{key}", where=self.space_selected)
