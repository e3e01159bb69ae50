"""The wide view's Confusions tab (`workbench.web.panels.inspect`): Tables I and II with the paper's figures, the
comparison, the accuracy bars, the confusion matrix of the chosen condition and feature set, and under it the matrix
as a grid of buttons (one row per true object, one button per non-empty cell): a cell lists its trials (true,
predicted, top scores, fold), one click on a trial opens it. The outcome table (ok, dropped, unstable, ... per
object) links the failed trials the same way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import viser

from workbench.core.errors import WorkbenchError
from workbench.protocol.features import FEATURE_SETS
from workbench.protocol.results import CONDITIONS
from workbench.web import figures, inspect

NO_TRIALS = "(no trials)"


class ConfusionsTab:
    """The Confusions tab of `workbench.web.panels.inspect.InspectPanel`."""

    client: viser.ClientHandle

    def _build_confusions_tab(self, gui: viser.GuiApi) -> None:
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

        self.cell_condition.on_update(lambda e: self._show_inspect_results())
        self.cell_set.on_update(lambda e: self._show_inspect_results())
        self.cell_trials.on_click(lambda e: self._open_listed(e.target.value, self.cell_open_md))
        self.failed_trials.on_click(lambda e: self._open_listed(e.target.value, self.failed_open_md))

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
