"""The wide view's Feature space tab (`workbench.web.panels.inspect`): the chosen feature set of the dataset in
2-D (`workbench.learning.feature_space`: PCA, or t-SNE), drawn in the scene away from the hand, one colour per
object, the wide view minimized to show it. The trials in view are ringed and named there (the one last opened,
and a comparison's A and B); a click on a point opens its trial (the nearest point of the click, within
`PICK_RADIUS_M`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import viser

from workbench.core.errors import WorkbenchError
from workbench.protocol.features import FEATURE_SETS
from workbench.protocol.results import CONDITIONS

#: The feature-space plot in the scene: its centre (m, world) and the side of its square (m). Far from the hand,
#: so that the camera looking at it sees nothing else.
SPACE_CENTRE_M = np.array([0.0, 1.5, 0.0])
SPACE_SIDE_M = 0.5
#: A click on the feature space opens the trial of the nearest point if it is this close to the click (m, in the
#: plot's plane; the points' spacing is at least a point's size, 0.012 m, where they do not overlap).
PICK_RADIUS_M = 0.05
#: The feature space's legend: columns, and the height of a row (m).
LEGEND_COLUMNS, LEGEND_ROW_M = 3, 0.035
#: The camera looks at the plot's centre plus this (m): the plot sits in the upper part of the view.
SPACE_LOOK_OFFSET_M = np.array([0.0, -0.14, 0.0])
#: One colour per object of the feature-space view (tab20's first ten, then its light shades).
PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207), (174, 199, 232), (255, 187, 120),
           (152, 223, 138), (255, 152, 150), (197, 176, 213), (196, 156, 148), (247, 182, 210), (199, 199, 199),
           (219, 219, 141), (158, 218, 229))


class FeatureSpaceTab:
    """The Feature space tab of `workbench.web.panels.inspect.InspectPanel`."""

    client: viser.ClientHandle

    def _build_space_tab(self, gui: viser.GuiApi) -> None:
        self.space_set = gui.add_dropdown("feature set", list(FEATURE_SETS), initial_value="all")
        self.space_condition = gui.add_dropdown("condition", list(CONDITIONS), initial_value="stabilized")
        self.space_method = gui.add_dropdown("projection", ["pca", "tsne"], initial_value="pca",
                                             hint="PCA of the standardized features; t-SNE (seeded) as an option")
        self.space_button = gui.add_button("Draw the feature space", icon=viser.Icon.CHART_DOTS, color="green")
        self.space_md = gui.add_markdown("")
        self.space_marks_md = gui.add_markdown("")
        self.space_selected = gui.add_markdown("")

        self.space_button.on_click(lambda e: self.draw_feature_space())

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
        # the title and the legend above the plot, the legend in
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
