"""The 3D scene of one browser tab: the hand, the object, the taxels, contact forces and the Fig. 2 overlay.

`TrialScene` builds its nodes once in a viser `SceneApi` (a client's own scene, so that each tab can replay a
different trial) and then only moves them: `show(frame)` sets the link and object poses, recolours the taxels
and redraws contacts and the overlay. The geometry comes from `workbench.web.geometry`; this module only talks to viser.

Scene tree (names are stable; the browser tests read them):

- `/hand/<link>`: one frame per URDF link (world pose), with its capsule or box under `/hand/<link>/visual`;
  the fingertips carry `/hand/<link>/taxels`, 12 markers coloured by response (pale: 0, dark red: 255 counts).
- `/object`: the object's own frame (geometric centre, x = pinch axis), its mesh under `/object/mesh`.
- `/contacts/<finger>` and `/forces/<finger>`: the taxel-centroid contact point and the force the fingertip
  applies to the object (arrow length `geometry.FORCE_ARROW_M_PER_N` per newton).
- `/overlay`: A, B, O, C_o and the arc of alpha_o (lines and labels); toggled as a whole.

A second scene of the same tab (the compare view's other trial) puts the same tree under a root, e.g.
`/compare/hand/<link>`, and that root frame beside the first hand (`offset_m`).
"""

from __future__ import annotations

import threading
import xml.etree.ElementTree as ET
from functools import lru_cache

import numpy as np
import trimesh
import viser

from workbench.web import geometry
from workbench.web.geometry import Frame
from workbench.protocol.features import FINGERS
from workbench.sim.hand import FINGERTIP_LINK
from workbench.objects.catalog import ObjectSpec

FORCE_COLOR = (214, 39, 40)
CONTACT_COLOR = (31, 119, 180)
OVERLAY_COLOR = (20, 150, 60)
GRID_HEIGHT_M = 0.12
#: The object is drawn translucent so that the contact points and force arrows inside it show.
OBJECT_OPACITY = 0.7


#: Grid of the vertex clustering that thins the iCub's link meshes for the browser (m): the CAD meshes' 63k
#: triangles drew the page at 2.5 times fewer frames than the capsules with software WebGL (`python -m workbench.web.measure`);
#: 1.2 mm is a tenth of a phalanx's width, so the shapes stay recognisable.
HAND_MESH_CELL_M = 0.0012


def _cluster_vertices(mesh: trimesh.Trimesh, cell: np.ndarray) -> trimesh.Trimesh:
    """Merge the vertices within each grid cell (their mean) and drop the triangles that collapse."""
    vertices = np.asarray(mesh.vertices, float)
    key = np.floor(vertices / cell).astype(np.int64)
    _, index = np.unique(key, axis=0, return_inverse=True)
    index = index.reshape(-1)
    merged = np.zeros((index.max() + 1, 3))
    np.add.at(merged, index, vertices)
    merged /= np.bincount(index)[:, None]
    faces = index[np.asarray(mesh.faces)]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return trimesh.Trimesh(merged, faces[keep], process=False)


@lru_cache(maxsize=64)
def _link_mesh(link: str) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int]]:
    """Vertices (link frame, m), faces and colour of a link's visual."""
    visual = next(v for v in geometry.load_hand_visuals() if v.link == link)
    if visual.kind == "mesh":
        mesh = _cluster_vertices(trimesh.load(str(visual.mesh_path), force="mesh", process=False),
                                 HAND_MESH_CELL_M / np.asarray(visual.size_m))
        mesh.apply_scale(visual.size_m)
    elif visual.kind == "capsule":
        radius, length = visual.size_m
        mesh = trimesh.creation.capsule(height=length, radius=radius, count=[14, 14])
    else:
        mesh = trimesh.creation.box(extents=visual.size_m)
    mesh.apply_transform(visual.local_transform())
    color = tuple(int(round(255 * c)) for c in visual.rgba[:3])
    return np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.uint32), color  # type: ignore[return-value]


@lru_cache(maxsize=64)
def object_mesh(spec: ObjectSpec) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int]]:
    """Vertices (object frame, m), faces and colour (the URDF's visual material) of an object."""
    mesh = trimesh.load(str(spec.mesh_path), force="mesh", process=False)
    color = (180, 180, 180)
    try:
        for c in ET.parse(str(spec.urdf_path)).getroot().iter("color"):
            rgba = [float(v) for v in c.get("rgba", "").split()]
            if len(rgba) >= 3:
                color = tuple(int(round(255 * v)) for v in rgba[:3])
                break
    except (ET.ParseError, OSError):
        pass
    return np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.uint32), color  # type: ignore[return-value]


class TrialScene:
    """The hand and object of one viewer, moved frame by frame.

    Args:
        scene: where to draw (a client's `client.scene`).
        frame: the initial state (the open hand, `geometry.rest_frame()`).
        root: the name under which the tree is built ("": the scene's top; "/compare": a second hand).
        offset_m: where the root frame sits (m, world): a second hand beside the first.
    """

    def __init__(self, scene: viser.SceneApi, frame: Frame, *, root: str = "",
                 offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)):
        self.scene = scene
        self.root = root
        self.root_frame = scene.add_frame(root, show_axes=False, position=offset_m) if root else None
        self._lock = threading.Lock()
        self._object_key: str | None = None
        self._object_nodes: list = []
        self.updates = 0  # frames shown, for the update-rate figure
        scene.add_grid(f"{self.root}/grid", width=0.6, height=0.6, cell_size=0.02, section_size=0.1,
                       position=(0.0, 0.0, GRID_HEIGHT_M), shadow_opacity=0.0)
        self.links: dict[str, viser.FrameHandle] = {}
        self.taxels: dict[str, viser.PointCloudHandle] = {}
        markers = geometry.taxel_marker_positions_link().astype(np.float32)
        tip_to_finger = {link: f for f, link in FINGERTIP_LINK.items()}
        for i, link in enumerate(geometry.hand_links()):
            pose = frame.links[i]
            self.links[link] = scene.add_frame(f"{self.root}/hand/{link}", show_axes=False, position=pose[:3],
                                               wxyz=geometry.wxyz(pose[3:]))
            vertices, faces, color = _link_mesh(link)
            # the iCub's CAD meshes have sharp edges: flat shading draws them as machined parts (smooth normals
            # averaged over their 90 degree edges striped them dark)
            scene.add_mesh_simple(f"{self.root}/hand/{link}/visual", vertices, faces, color=color, flat_shading=True,
                                  cast_shadow=False, receive_shadow=False)
            if link in tip_to_finger:
                self.taxels[tip_to_finger[link]] = scene.add_point_cloud(
                    f"{self.root}/hand/{link}/taxels", markers, geometry.taxel_colors(np.zeros(12)), point_size=0.0022,
                    point_shape="circle", precision="float32", point_shading="flat")
        self.object_frame = scene.add_frame(f"{self.root}/object", show_axes=False, visible=False)
        self.contacts = {f: scene.add_icosphere(f"{self.root}/contacts/{f}", radius=0.0018, color=CONTACT_COLOR,
                                                subdivisions=2, visible=False) for f in FINGERS}
        self.forces = {f: scene.add_arrows(f"{self.root}/forces/{f}", np.zeros((1, 2, 3), np.float32), FORCE_COLOR,
                                           shaft_radius=0.0011, head_radius=0.0026, head_length=0.005,
                                           visible=False) for f in FINGERS}
        self.overlay = scene.add_frame(f"{self.root}/overlay", show_axes=False, visible=True)
        self.overlay_lines = scene.add_line_segments(f"{self.root}/overlay/lines", np.zeros((26, 2, 3), np.float32),
                                                     OVERLAY_COLOR, thickness=0.0007, visible=False)
        self.overlay_labels = {name: scene.add_label(f"{self.root}/overlay/{name}", text, font_screen_scale=0.8,
                                                     anchor="bottom-left", visible=False)
                               for name, text in (("A", "A"), ("B", "B"), ("O", "O"), ("C_o", "C_o"),
                                                  ("alpha", "alpha_o"))}
        self.show(frame)

    # -- what is drawn ---------------------------------------------------------------------------------------
    def set_object(self, spec: ObjectSpec | None) -> None:
        """Show this object's mesh (None: no object), hidden until a frame places it."""
        with self._lock:
            key = spec.key if spec is not None else None
            if key == self._object_key:
                return
            for node in self._object_nodes:
                node.remove()
            self._object_nodes = []
            self._object_key = key
            self.object_frame.visible = False
            if spec is not None:
                vertices, faces, color = object_mesh(spec)
                self._object_nodes.append(self.scene.add_mesh_simple(
                    f"{self.root}/object/mesh", vertices, faces, color=color, opacity=OBJECT_OPACITY, cast_shadow=False,
                    receive_shadow=False))

    def set_overlay_visible(self, visible: bool) -> None:
        """Show or hide the object-position geometry (A, B, O, C_o, alpha_o)."""
        self.overlay.visible = bool(visible)

    def set_taxels_visible(self, visible: bool) -> None:
        for handle in self.taxels.values():
            handle.visible = bool(visible)

    def set_forces_visible(self, visible: bool) -> None:
        self._forces_visible = bool(visible)
        if not visible:
            for f in FINGERS:
                self.forces[f].visible = False
                self.contacts[f].visible = False

    _forces_visible = True

    def show(self, frame: Frame) -> None:
        """Move everything to a frame's state."""
        with self._lock:
            for i, link in enumerate(geometry.hand_links()):
                if link == geometry.BASE_LINK and self.updates > 0:
                    continue  # the palm is fixed
                handle = self.links[link]
                handle.position = frame.links[i, :3]
                handle.wxyz = geometry.wxyz(frame.links[i, 3:])
            if frame.has_object() and self._object_key is not None:
                self.object_frame.position = frame.object_pose[:3]
                self.object_frame.wxyz = geometry.wxyz(frame.object_pose[3:])
                self.object_frame.visible = True
            else:
                self.object_frame.visible = False
            for finger, handle in self.taxels.items():
                handle.colors = geometry.taxel_colors(frame.taxels(finger))
            self._show_forces(frame)
            self._show_overlay(frame)
            self.updates += 1

    def _show_forces(self, frame: Frame) -> None:
        if not self._forces_visible:
            return
        seen = set()
        for c in geometry.fingertip_forces(frame):
            seen.add(c.finger)
            # from the contact point into the object (drawn translucent so the arrow shows through)
            tail = c.point_m
            tip = tail + c.direction * geometry.FORCE_ARROW_M_PER_N * c.force_n
            self.forces[c.finger].points = np.array([[tail, tip]], np.float32)
            self.forces[c.finger].visible = True
            self.contacts[c.finger].position = tail
            self.contacts[c.finger].visible = True
        for f in FINGERS:
            if f not in seen:
                self.forces[f].visible = False
                self.contacts[f].visible = False

    def _show_overlay(self, frame: Frame) -> None:
        g = geometry.object_position_geometry(frame) if frame.phase not in ("open", "place") else None
        visible = g is not None
        self.overlay_lines.visible = visible
        for label in self.overlay_labels.values():
            label.visible = visible
        if g is None:
            return
        self.overlay_lines.points = g.segments().astype(np.float32)
        labels = self.overlay_labels
        labels["A"].position, labels["B"].position, labels["O"].position = g.a_m, g.b_m, g.o_m
        labels["C_o"].position = g.c_m
        arc = g.arc()
        labels["alpha"].position = arc[len(arc) // 2]
        ref = "" if not np.isfinite(g.alpha_ref_rad) else f" (ref {np.degrees(g.alpha_ref_rad):.1f} deg)"
        labels["alpha"].text = f"alpha_o {np.degrees(g.alpha_rad):.1f} deg{ref}"
