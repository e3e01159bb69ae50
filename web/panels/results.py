"""The Results tab: evaluate a dataset (`workbench evaluate`) and show its tables, plots and confusions, and
show an ablation report (`workbench ablate`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from workbench.web import ablation_view, figures, validation
from workbench.web.panels.host import SessionHost
from workbench.core.errors import WorkbenchError
from workbench.protocol.features import FEATURE_SETS
from workbench.protocol.results import CONDITIONS


class ResultsPanel:
    """The Results tab of a `workbench.web.session.Session`."""

    app: SessionHost
    client: viser.ClientHandle

    def _build_results_tab(self, gui: viser.GuiApi) -> None:
        gui.add_markdown("Evaluate a dataset (`workbench evaluate`: 4-fold cross-validation of kernel RLS, as in "
                         "the paper). A dataset you collect in the Batch tab is filled in here.")
        default = self.app.dataset_default()
        self.dataset_text = gui.add_text("dataset", str(default) if default else "",
                                         hint=".parquet or .csv, absolute or relative to the repository, inside "
                                              "the server's data directories")
        self.curve_repeats = gui.add_text("curve repeats", "10", hint="random splits per point of the "
                                                                         "accuracy-versus-training-trials curve")
        self.evaluate_button = gui.add_button("Evaluate", icon=viser.Icon.PLAYER_PLAY, color="green")
        self.eval_progress = gui.add_progress_bar(0.0, animated=False, visible=False)
        self.eval_md = gui.add_markdown("No evaluation yet.")
        # Tables I and II, the confusions and the trials behind them need more than this panel's width: they are in
        # the wide view (`workbench.web.panels.inspect`), which this button opens
        self.wide_button = gui.add_button("Open the wide results view", icon=viser.Icon.TABLE, disabled=True,
                                          hint="tables, confusions you can click, outcomes, compare, feature space")
        self.accuracy_md = gui.add_markdown("")
        self.bars_image = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="accuracy, stabilized vs benchmark",
                                        format="png", visible=False)
        self.confusion_condition = gui.add_dropdown("confusion: condition", list(CONDITIONS),
                                                    initial_value="stabilized", visible=False)
        self.confusion_set = gui.add_dropdown("confusion: features", list(FEATURE_SETS), initial_value="all",
                                              visible=False)
        self.confusion_image = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="confusion matrix",
                                             format="png", visible=False)
        self.curve_image = gui.add_image(np.full((8, 8, 3), 255, np.uint8),
                                         label="accuracy vs training trials per object", format="png",
                                         visible=False)
        self.evaluate_button.on_click(lambda event: self._start_evaluation())
        self.wide_button.on_click(lambda event: self.show_wide())
        self.confusion_condition.on_update(lambda event: self._show_confusion())
        self.confusion_set.on_update(lambda event: self._show_confusion())
        with gui.add_folder("ablations (workbench ablate)", expand_by_default=False):
            self.ablation_text = gui.add_text("ablation report", "",
                                              hint="ablation.json of `workbench ablate --out DIR` (or DIR), inside "
                                                   "the server's data directories")
            self.ablation_button = gui.add_button("Show ablations", icon=viser.Icon.TABLE)
            self.ablation_md = gui.add_markdown("")
            self.ablation_images = {name: gui.add_image(np.full((8, 8, 3), 255, np.uint8), label=label,
                                                        format="png", visible=False)
                                    for name, label in ablation_view.PLOTS.items()}
        self.ablation_button.on_click(lambda event: self.show_ablation())

    def _start_evaluation(self) -> None:
        if self.evaluation is not None and self.evaluation.state == "running":
            self.notify("Evaluation", "an evaluation is already running in this tab", color="yellow")
            return
        try:
            config = self.app.config
            path = validation.parse_dataset_path(self.dataset_text.value, base=config.root,
                                                 within=config.allowed_dirs(),
                                                 also=tuple(p for p in (config.dataset, self.app.last_dataset)
                                                            if p is not None))
            repeats = validation.parse_int("curve repeats", self.curve_repeats.value, minimum=0, maximum=100)
        except WorkbenchError as exc:
            self.refuse(self.eval_md, exc)
            return
        self.evaluation = self.app.start_evaluation(path, curve_repeats=repeats)
        self.eval_progress.visible, self.eval_progress.animated, self.eval_progress.value = True, True, 100.0
        self.evaluate_button.disabled = True
        self.eval_md.content = f"Evaluating `{path}` …"

    def poll_evaluation(self) -> None:
        job = self.evaluation
        if job is None or job.state != "running":
            return
        state = job.poll()
        if state == "running":
            self.eval_md.content = f"Evaluating `{job.dataset}` … {job.elapsed_s:.0f} s"
            return
        self.eval_progress.visible = False
        self.evaluate_button.disabled = False
        if state != "done" or job.report is None:
            self.eval_md.content = f"**Evaluation {state}:** {job.message}"
            self.notify("Evaluation failed", job.message, color="red", seconds=None)
            return
        self.report = job.report
        self.recognition = self.app.recognizers.request(job.dataset)  # fitted once, in the background
        self.eval_md.content = (f"**Done.** Evaluated `{job.dataset}` in {job.elapsed_s:.0f} s. The Trial tab "
                                "recognizes your trials with it (live recognition).")
        self.poll_recognition()
        self.accuracy_md.content = figures.accuracy_summary_markdown(job.report)
        self.wide_button.disabled = False
        self.on_evaluation_done(job)  # the tables, confusions and outcomes in the wide view
        self._show_image(self.bars_image, job.image("accuracy_bars.png"))
        self._show_image(self.curve_image, job.image("accuracy_vs_training_trials.png"))
        conditions = [c for c in CONDITIONS if c in job.report.get("confusions", {})]
        if conditions:
            self.confusion_condition.options = conditions
            self.confusion_condition.visible = self.confusion_set.visible = True
        self._show_confusion()

    def _show_image(self, handle: viser.GuiImageHandle, path: Any) -> None:
        if path is None:
            handle.visible = False
            return
        handle.image = figures.read_png(path)
        handle.visible = True

    def _show_confusion(self) -> None:
        job, report = self.evaluation, self.report
        if job is None or report is None:
            return
        condition, name = self.confusion_condition.value, self.confusion_set.value
        confusion = report.get("confusions", {}).get(condition, {}).get(name)
        if confusion is None:
            self.confusion_image.visible = False
            return
        from workbench.learning.plots import confusion_name, plot_confusion

        path = job.out_dir / confusion_name(condition, name)
        if not path.exists():
            plot_confusion(confusion, title=f"{condition}, {name}", path=path)
        self._show_image(self.confusion_image, path)

    def show_ablation(self) -> None:
        """Read the typed ablation report (inside the data directories) and show its tables and plots."""
        config = self.app.config
        try:
            path = ablation_view.parse_ablation_path(self.ablation_text.value, base=config.root,
                                                     within=config.allowed_dirs())
            data = ablation_view.read_ablation(path)
            markdown = ablation_view.ablation_markdown(data, path=path)
        except WorkbenchError as exc:
            self.refuse(self.ablation_md, exc)
            return
        self.ablation_md.content = markdown
        import tempfile

        out = tempfile.mkdtemp(prefix="ablation-", dir=self.app.eval_root)
        try:
            plots = ablation_view.ablation_plots(data, out)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            self.notify("Ablation plots", f"cannot draw the plots: {exc}", color="red")
            plots = {}
        for name, handle in self.ablation_images.items():
            self._show_image(handle, plots.get(name))
