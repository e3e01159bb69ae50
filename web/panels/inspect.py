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
moves them to the page's bottom right, over the right-hand panel's last plot (its persistent "Software WebGL
rendering detected" notice, on a machine without a GPU, would otherwise hide the tabs until closed).

One module per tab (`inspect_confusions`, `inspect_reopen`, `inspect_compare`, `inspect_space`), each a mixin
with its tab's controls and callbacks; this one builds the panel and its tabs. The logic is
`workbench.web.inspect`'s (no viser there); these mixins only draw.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import viser

from workbench.web import inspect
from workbench.web.gate import run_javascript
from workbench.web.panels.inspect_compare import CompareTab
from workbench.web.panels.inspect_confusions import ConfusionsTab
from workbench.web.panels.inspect_reopen import ReopenTab
from workbench.web.panels.inspect_space import FeatureSpaceTab

#: The wide panel's size (CSS pixels): readable at 1280 x 800, and its bottom clear of a notification of up to
#: 180 px at the bottom (`NOTICES_AT_BOTTOM_JS`; viser's WebGL notice is 171 px high there).
WIDE_WIDTH_PX, WIDE_HEIGHT_PX = 860, 600
#: viser (client/src/App.tsx, NotificationsPanel) pins its notifications at the top left of the scene, where the
#: wide view's tabs are, and offers no setting; its "Software WebGL rendering detected" notice never closes by
#: itself. A style sheet moves them to the page's bottom right (Mantine's `mantine-Notifications-root` static
#: class; the inline `top` and `left` are overridden with !important). The right, not the left: a stack of them
#: grows upwards, and the column they take there (the right 20em) is clear of the wide view's tabs, which start at
#: its left edge (at the bottom left, the stack a page gathered in one run of the browser test pushed the oldest
#: up over the tabs). Idempotent: a tab built again adds no second sheet.
NOTICES_AT_BOTTOM_JS = """
if (!document.getElementById("workbench-notices")) {
  const style = document.createElement("style");
  style.id = "workbench-notices";
  style.textContent = ".mantine-Notifications-root { top: auto !important; bottom: 1em !important; "
    + "left: auto !important; right: 1em !important; }";
  document.head.appendChild(style);
}
"""


class InspectPanel(ConfusionsTab, ReopenTab, CompareTab, FeatureSpaceTab):
    """The wide view of a `workbench.web.session.Session` (see the module's docstring)."""

    client: viser.ClientHandle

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
        # the trials the feature space rings: "opened" (the last one this tab opened), "A" and "B" (a comparison)
        self._space_marks: dict[str, Any] = {}  # role -> TrialId
        self.wide = gui.add_panel()
        with self.wide.add_tab("Confusions", viser.Icon.TABLE):
            self._build_confusions_tab(gui)
        with self.wide.add_tab("Reopen", viser.Icon.HAND_GRAB):
            self._build_reopen_tab(gui)
        with self.wide.add_tab("Compare", viser.Icon.ARROWS_DIFF):
            self._build_compare_tab(gui)
        with self.wide.add_tab("Feature space", viser.Icon.CHART_DOTS):
            self._build_space_tab(gui)
        run_javascript(self.client, NOTICES_AT_BOTTOM_JS)
        self.wide.float(x=8, y=8, width=WIDE_WIDTH_PX, height=WIDE_HEIGHT_PX)
        self.wide.minimize()
        threading.Thread(target=self._open_from_address, name="trial-address", daemon=True).start()

    def show_wide(self) -> None:
        """Open the wide view (it starts minimized: the scene stays in sight until it is asked for)."""
        self.wide.expand()
