"""The wide view's Compare tab (`workbench.web.panels.inspect`): two trials, e.g. a misclassified apple and the
baseball it was taken for: the second hand beside the first in the scene, their taxel maps, forces and joint angles
overlaid on one time axis, and the differences of their features.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from workbench.core.errors import WorkbenchError
from workbench.protocol.features import FEATURE_SETS
from workbench.web import geometry, inspect
from workbench.web.panels.host import SessionHost
from workbench.web.scene import TrialScene

#: Where the compare view's second hand stands: beside the first, along the world's y axis (m).
COMPARE_OFFSET_M = (0.0, 0.22, 0.0)
#: Compare plots: key -> (title, [(column, label)], scale), both trials overlaid (A solid, B dashed).
COMPARE_PLOTS: dict[str, tuple[str, list[tuple[str, str]], float]] = {
    "forces": ("Fingertip forces, A solid, B dashed (N)", [("f_thumb_n", "thumb"), ("f_middle_n", "middle")], 1.0),
    "pinch_joints": ("Thumb and middle joints, A solid, B dashed (deg)",
                     [(f"enc_{c}_deg", c) for c in geometry.PINCH_CHANNELS], 1.0),
    "wrap_joints": ("Index, ring and little joints, A solid, B dashed (deg)",
                    [(f"enc_{c}_deg", c) for c in geometry.WRAP_CHANNELS], 1.0),
}
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#bcbd22", "#e377c2")


class CompareTab:
    """The Compare tab of `workbench.web.panels.inspect.InspectPanel`."""

    app: SessionHost
    client: viser.ClientHandle

    def _build_compare_tab(self, gui: viser.GuiApi) -> None:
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

        self.compare_button.on_click(lambda e: self.compare(self.compare_a.value, self.compare_b.value))
        self.compare_slider.on_update(lambda e: e.client is not None and self._compare_at(
            float(self.compare_slider.value)))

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
