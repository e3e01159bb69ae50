"""What the scene draws, computed without viser: hand link shapes, frames of a trial, taxel colours, overlays.

The simulation streams one `Frame` per 20 ms control tick: the series row (`workbench.protocol.trial`'s columns) plus
the world pose of every hand link and of the object's own frame. Everything the viewer shows is derived from
a frame here, so the same code serves a live trial and the replay of a finished one.

Frames: world z is up (`workbench.sim.world`); poses are (x, y, z) in metres and quaternions. PyBullet's
quaternions are (x, y, z, w); viser's are (w, x, y, z) -- `wxyz()` converts. Link poses are the URDF link
frames (PyBullet's `getLinkState(...)[4:6]`), in which the URDF's visual origins are expressed.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy.spatial.transform import Rotation

from workbench.core import paths
from workbench.sim import tactile
from workbench.protocol.features import ENCODER_CHANNELS, FINGERS
from workbench.sim.hand import FINGERTIP_LINK

#: The palm link (the URDF root); fixed in the world.
BASE_LINK = "r_hand"
#: A and B of the paper's Fig. 2: the proximal joint axes of thumb and middle finger.
LINK_A = "r_hand_thumb_1"
LINK_B = "r_hand_middle_1"
#: Taxel markers sit on the fingertip cover, outside the sensor PCB the taxel centres are measured on (m).
TAXEL_MARKER_LIFT_M = 0.0024
#: Arrow length per newton of fingertip force (m/N).
FORCE_ARROW_M_PER_N = 0.005
#: A fingertip whose force estimate is below this draws no arrow (N).
FORCE_ARROW_MIN_N = 0.05


@dataclass(frozen=True)
class LinkVisual:
    """One link's visual shape, as the URDF gives it.

    Attributes:
        link: URDF link name.
        kind: "capsule" (length along the visual frame's z) or "box".
        size_m: capsule (radius, length) or box (x, y, z) extents (m), or a mesh's scale (x, y, z).
        origin_xyz_m: visual origin in the link frame (m).
        origin_rpy_rad: visual orientation in the link frame (roll, pitch, yaw; rad, URDF's fixed-axis xyz).
        rgba: colour, components in 0..1.
    """

    link: str
    kind: Literal["capsule", "box", "mesh"]
    size_m: tuple[float, ...]
    origin_xyz_m: tuple[float, float, float]
    origin_rpy_rad: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    mesh_path: Path | None = None  # kind "mesh": the file (absolute)

    def local_transform(self) -> np.ndarray:
        """Homogeneous transform visual frame -> link frame, shape (4, 4)."""
        t = np.eye(4)
        t[:3, :3] = Rotation.from_euler("xyz", self.origin_rpy_rad).as_matrix()
        t[:3, 3] = self.origin_xyz_m
        return t


def _floats(text: str | None, n: int, default: float = 0.0) -> tuple[float, ...]:
    if not text:
        return (default,) * n
    values = tuple(float(v) for v in text.split())
    if len(values) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return values


@lru_cache(maxsize=4)
def load_hand_visuals(urdf_path: str | Path = paths.HAND_URDF) -> tuple[LinkVisual, ...]:
    """Parse the hand URDF's visual shapes, one per link, in file order (the palm first).

    Args:
        urdf_path: the hand model.

    Returns:
        The links' visuals.

    Raises:
        ValueError: a link whose visual is not a capsule, box or mesh.
    """
    root = ET.parse(str(urdf_path)).getroot()
    materials = {m.get("name"): m for m in root.iter("material") if m.find("color") is not None}
    out = []
    for link in root.findall("link"):
        visual = link.find("visual")
        if visual is None:
            continue
        origin = visual.find("origin")
        xyz = _floats(origin.get("xyz") if origin is not None else None, 3)
        rpy = _floats(origin.get("rpy") if origin is not None else None, 3)
        geometry = visual.find("geometry")
        capsule, box, mesh = geometry.find("capsule"), geometry.find("box"), geometry.find("mesh")
        mesh_path = None
        if mesh is not None:  # the iCub's own link meshes (urdf/meshes), relative to the URDF
            kind, size = "mesh", _floats(mesh.get("scale"), 3, 1.0)
            mesh_path = (Path(urdf_path).parent / mesh.get("filename")).resolve()
        elif capsule is not None:
            kind, size = "capsule", (float(capsule.get("radius")), float(capsule.get("length")))
        elif box is not None:
            kind, size = "box", _floats(box.get("size"), 3)
        else:
            raise ValueError(f"{urdf_path}: link {link.get('name')!r} has a visual that is neither capsule, box "
                             "nor mesh")
        material = visual.find("material")
        color = material.find("color") if material is not None else None
        if color is None and material is not None and material.get("name") in materials:
            color = materials[material.get("name")].find("color")
        rgba = _floats(color.get("rgba") if color is not None else None, 4, 0.8)
        out.append(LinkVisual(link.get("name"), kind, size, xyz, rpy, rgba, mesh_path))  # type: ignore[arg-type]
    return tuple(out)


def hand_links() -> tuple[str, ...]:
    """The links drawn, in the order of a frame's `links` array."""
    return tuple(v.link for v in load_hand_visuals())


def wxyz(xyzw: Any) -> np.ndarray:
    """PyBullet (x, y, z, w) quaternion(s) -> viser (w, x, y, z), shape (..., 4)."""
    q = np.asarray(xyzw, dtype=float)
    return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)


def rotation_matrix(xyzw: Any) -> np.ndarray:
    """Rotation matrix of an (x, y, z, w) quaternion, shape (3, 3)."""
    return Rotation.from_quat(np.asarray(xyzw, dtype=float)).as_matrix()


@dataclass
class Frame:
    """The state of a trial at one control tick.

    Attributes:
        index: tick number from 0.
        row: the series row (`workbench.protocol.trial` columns: t_s, phase, forces, taxels, encoders, ...).
        links: world pose of each link of `hand_links()`, rows (x, y, z, qx, qy, qz, qw), shape (n_links, 7).
        object_pose: world pose of the object's own frame (x, y, z, qx, qy, qz, qw), shape (7,); NaN before the
            object is placed.
    """

    index: int
    row: dict[str, Any]
    links: np.ndarray
    object_pose: np.ndarray = field(default_factory=lambda: np.full(7, np.nan))

    @property
    def t_s(self) -> float:
        return float(self.row.get("t_s", 0.0))

    @property
    def phase(self) -> str:
        return str(self.row.get("phase", "open"))

    def link_position(self, link: str) -> np.ndarray:
        return self.links[hand_links().index(link), :3]

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion xyzw (4,)) of a link."""
        row = self.links[hand_links().index(link)]
        return row[:3], row[3:]

    def taxels(self, finger: str) -> np.ndarray:
        """The 12 taxel responses of a fingertip (counts), shape (12,); zeros if the row has none."""
        return np.array([float(self.row.get(f"taxel_{finger}_{i:02d}", 0.0)) for i in range(tactile.N_TAXELS)])

    def has_object(self) -> bool:
        return bool(np.all(np.isfinite(self.object_pose)))


# ------------------------------------------------------------------------------------------------ taxels


def taxel_marker_positions_link() -> np.ndarray:
    """Where the taxel markers are drawn in the fingertip link frame (m), shape (12, 3): on the cover."""
    return tactile.TAXEL_POSITIONS_LINK_M + TAXEL_MARKER_LIFT_M * tactile.TAXEL_NORMALS_LINK


def _colormap_lut() -> np.ndarray:
    """256 RGB colours (uint8): pale grey for no response, through yellow and orange, to dark red at 255."""
    stops = np.array([
        [0.0, 205, 208, 214],
        [0.08, 255, 237, 160],
        [0.35, 254, 178, 76],
        [0.65, 240, 59, 32],
        [1.0, 128, 0, 38],
    ])
    x = np.linspace(0.0, 1.0, 256)
    return np.stack([np.interp(x, stops[:, 0], stops[:, k]) for k in (1, 2, 3)], axis=1).round().astype(np.uint8)


COLORMAP = _colormap_lut()


def taxel_colors(counts: np.ndarray) -> np.ndarray:
    """Colours of taxel responses (counts 0..255, any shape) -> uint8 RGB, shape (..., 3)."""
    idx = np.clip(np.rint(np.nan_to_num(np.asarray(counts, dtype=float))), 0, 255).astype(int)
    return COLORMAP[idx]


def _heatmap_layout() -> np.ndarray:
    """Unrolled fingertip: each taxel's (column, row) in the heat map grid, floats, shape (12, 2).

    Columns run along the finger (base to tip), rows around it (the pad in the middle row): taxel positions
    are projected onto the fingertip axis (x) and the angle around it (atan2(z, y)).
    """
    pos = tactile.TAXEL_POSITIONS_LINK_M
    along = pos[:, 0]
    angle = np.where(np.hypot(pos[:, 1], pos[:, 2]) > 1e-4, np.arctan2(pos[:, 2], pos[:, 1]), 0.0)
    cols = np.interp(along, (along.min(), along.max()), (0.0, 4.0))
    rows = np.interp(angle, (-np.pi / 2, np.pi / 2), (0.0, 4.0))
    return np.stack([cols, rows], axis=1)


HEATMAP_LAYOUT = _heatmap_layout()


def taxel_heatmap(counts_by_finger: dict[str, np.ndarray], *, cell_px: int = 22) -> np.ndarray:
    """A small image of fingertips' taxel responses side by side, each an unrolled fingertip of discs.

    Args:
        counts_by_finger: finger -> 12 responses (counts), drawn left to right in the given order.
        cell_px: grid spacing (pixels).

    Returns:
        RGB image, uint8, shape (H, W, 3). In each panel the finger's base is left, its tip right, the pad
        in the middle row.
    """
    pad = cell_px // 2 + 2
    panel_w, panel_h = int(4 * cell_px + 2 * pad), int(4 * cell_px + 2 * pad)
    gap = cell_px // 2
    n = len(counts_by_finger)
    img = np.full((panel_h, n * panel_w + (n - 1) * gap, 3), 255, dtype=np.uint8)
    yy, xx = np.mgrid[0:panel_h, 0:panel_w]
    radius = 0.46 * cell_px
    for k, counts in enumerate(counts_by_finger.values()):
        x0 = k * (panel_w + gap)
        panel = img[:, x0:x0 + panel_w]
        panel[:] = (244, 245, 247)
        colors = taxel_colors(counts)
        for (c, r), color in zip(HEATMAP_LAYOUT, colors):
            cx, cy = pad + c * cell_px, pad + r * cell_px
            disc = (xx - cx) ** 2 + (yy - cy) ** 2 <= radius**2
            ring = disc & ((xx - cx) ** 2 + (yy - cy) ** 2 >= (radius - 1.2) ** 2)
            panel[disc] = color
            panel[ring] = (90, 90, 100)
    return img


# ------------------------------------------------------------------------------------------ contact forces


@dataclass(frozen=True)
class FingertipForce:
    """A fingertip's contact as the taxels see it (world frame).

    Attributes:
        finger: finger name.
        point_m: response-weighted centroid of the taxels (m), shape (3,).
        direction: unit direction of the force the fingertip applies to the object, shape (3,).
        force_n: the paper's force estimate ||sum_i s_i n_i|| / K_cal (N).
    """

    finger: str
    point_m: np.ndarray
    direction: np.ndarray
    force_n: float


def fingertip_forces(frame: Frame, *, config: tactile.TactileConfig | None = None,
                     min_force_n: float = FORCE_ARROW_MIN_N) -> list[FingertipForce]:
    """Contacts of every fingertip that feels at least `min_force_n`.

    The point is the taxels' response-weighted centroid (as `workbench.protocol.trial` computes the pinch contacts);
    the direction is that of sum_i s_i n_i: the taxel normals point out of the fingertip's surface, towards
    the object it presses, which is the direction of the force the fingertip applies to it.
    """
    cfg = config or tactile.TactileConfig()
    out = []
    for finger in FINGERS:
        counts = frame.taxels(finger)
        total = counts.sum()
        if total <= 0:
            continue
        force = float(tactile.force_estimate_n(counts, cfg))
        if force < min_force_n:
            continue
        pos, quat = frame.link_pose(FINGERTIP_LINK[finger])
        rot = rotation_matrix(quat)
        local = (counts @ tactile.TAXEL_POSITIONS_M) / total
        point = pos + rot @ (tactile.TAXEL_TO_LINK @ local)
        vec = rot @ (tactile.TAXEL_TO_LINK @ tactile.force_vector_counts(counts))
        norm = np.linalg.norm(vec)
        if norm <= 0:
            continue
        out.append(FingertipForce(finger, point, vec / norm, force))
    return out


# ------------------------------------------------------------------------------------------ Fig. 2 overlay


@dataclass(frozen=True)
class ObjectPositionGeometry:
    """The paper's Fig. 2: the bases A (thumb) and B (middle) of the pinching fingers, their midpoint O, the
    contact points, their midpoint C_o, and alpha_o, the angle between OC_o and OB (rad). World frame, m."""

    a_m: np.ndarray
    b_m: np.ndarray
    o_m: np.ndarray
    contact_thumb_m: np.ndarray
    contact_middle_m: np.ndarray
    c_m: np.ndarray
    alpha_rad: float
    alpha_ref_rad: float

    def arc(self, *, n: int = 24, radius_fraction: float = 0.35) -> np.ndarray:
        """Points of the arc of alpha_o from OB towards OC_o, radius a fraction of |OC_o|, shape (n, 3)."""
        ob, oc = self.b_m - self.o_m, self.c_m - self.o_m
        r = radius_fraction * float(np.linalg.norm(oc))
        u = ob / max(np.linalg.norm(ob), 1e-12)
        w = oc - (oc @ u) * u
        if np.linalg.norm(w) < 1e-12:
            return np.repeat(self.o_m[None] + r * u, n, axis=0)
        w /= np.linalg.norm(w)
        angle = float(np.arctan2(oc @ w, oc @ u))
        t = np.linspace(0.0, angle, n)
        return self.o_m + r * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * w)

    def segments(self) -> np.ndarray:
        """Line segments A-B, O-C_o, contact-contact and the arc, shape (k, 2, 3)."""
        arc = self.arc()
        base = [(self.a_m, self.b_m), (self.o_m, self.c_m), (self.contact_thumb_m, self.contact_middle_m)]
        segs = np.array(base + list(zip(arc[:-1], arc[1:])))
        return segs


def object_position_geometry(frame: Frame) -> ObjectPositionGeometry | None:
    """The Fig. 2 geometry at a frame, or None before the pinch has contact points."""
    row = frame.row
    try:
        ct = np.array([row[f"contact_thumb_{k}_m"] for k in "xyz"], dtype=float)
        cm = np.array([row[f"contact_middle_{k}_m"] for k in "xyz"], dtype=float)
    except KeyError:
        return None
    if not (np.all(np.isfinite(ct)) and np.all(np.isfinite(cm))):
        return None
    a, b = frame.link_position(LINK_A), frame.link_position(LINK_B)
    o = (a + b) / 2.0
    c = (ct + cm) / 2.0
    ob, oc = b - o, c - o
    alpha = float(np.arctan2(np.linalg.norm(np.cross(ob, oc)), float(ob @ oc)))
    return ObjectPositionGeometry(a, b, o, ct, cm, c, alpha, float(row.get("alpha_ref_rad", math.nan)))


# ----------------------------------------------------------------------------------------------- cameras

CameraPreset = Literal["pinch", "hand"]
CAMERA_PRESETS: dict[str, str] = {"pinch": "close-up on the pinch", "hand": "whole hand"}
HAND_VIEW_AZIMUTH_DEG = 50
HAND_VIEW_RISE = -0.2
HAND_VIEW_DISTANCE_M = 0.24


@dataclass(frozen=True)
class CameraPose:
    """A viewpoint: camera position, the point it looks at, and the up direction (world frame, m)."""

    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray


def camera_pose(frame: Frame, preset: CameraPreset) -> CameraPose:
    """A camera for a preset, placed from the hand's current pose.

    "pinch" looks at the midpoint of the thumb and middle fingertips from 15 cm, across the pinch plane (the
    plane of A, B and the fingertips), so the object position geometry is seen face on; "hand" frames the
    whole hand from 40 cm, slightly from below the palm, where the fingers close.
    """
    up = np.array([0.0, 0.0, 1.0])
    thumb = frame.link_position(FINGERTIP_LINK["thumb"])
    middle = frame.link_position(FINGERTIP_LINK["middle"])
    a, b = frame.link_position(LINK_A), frame.link_position(LINK_B)
    target = (thumb + middle) / 2.0
    normal = np.cross(b - a, target - (a + b) / 2.0)
    if np.linalg.norm(normal) < 1e-9:
        normal = np.array([1.0, 0.0, 0.0])
    normal /= np.linalg.norm(normal)
    if preset == "pinch":
        # look across the pinch plane, from the side that has the viewer slightly above the fingertips
        if normal[2] < 0:
            normal = -normal
        direction = normal + np.array([0.0, 0.0, 0.25])
        direction /= np.linalg.norm(direction)
        return CameraPose(target + 0.15 * direction, target, up)
    if preset == "hand":
        # a three-quarter view from the fingers' side, a little below the palm, where the fingers close
        centre = frame.links[:, :3].mean(axis=0)
        side = normal if normal[2] >= 0 else -normal
        side = Rotation.from_rotvec([0.0, 0.0, np.radians(HAND_VIEW_AZIMUTH_DEG)]).apply(side)
        direction = side + np.array([0.0, 0.0, HAND_VIEW_RISE])
        direction /= np.linalg.norm(direction)
        return CameraPose(centre + HAND_VIEW_DISTANCE_M * direction, centre, up)
    raise ValueError(f"unknown camera preset {preset!r}; known: {', '.join(CAMERA_PRESETS)}")


# -------------------------------------------------------------------------------------------- the series

#: Encoder channels of the plots: the pinching fingers, and the wrapping ones.
PINCH_CHANNELS: tuple[str, ...] = tuple(c for c in ENCODER_CHANNELS if c.startswith(("thumb_", "middle_")))
WRAP_CHANNELS: tuple[str, ...] = tuple(c for c in ENCODER_CHANNELS if c.startswith(("index_", "ring_", "little_")))


def series_arrays(rows: list[dict[str, Any]], columns: tuple[str, ...], *, scale: float = 1.0) -> list[np.ndarray]:
    """Columns of rows as float arrays (missing -> NaN), multiplied by `scale`."""
    return [np.array([float(r.get(c, math.nan)) for r in rows], dtype=float) * scale for c in columns]


# ------------------------------------------------------------------------------------- from the simulation


def link_poses(hand: Any) -> np.ndarray:
    """World poses of `hand_links()` in a running `workbench.sim.hand.Hand`, shape (n_links, 7).

    The palm is the fixed base, mounted at `workbench.sim.world.HAND_BASE_*` (PyBullet reports a base's inertial
    frame, not its link frame, so the mount is used); the other links are read with forward kinematics.
    """
    from workbench.sim.world import HAND_BASE_ORIENTATION_XYZW, HAND_BASE_POSITION_M

    out = np.empty((len(hand_links()), 7))
    for i, name in enumerate(hand_links()):
        if name == BASE_LINK:
            out[i, :3], out[i, 3:] = HAND_BASE_POSITION_M, HAND_BASE_ORIENTATION_XYZW
        else:
            pos, quat = hand.link_pose(hand.link_index[name])
            out[i, :3], out[i, 3:] = pos, quat
    return out


@lru_cache(maxsize=1)
def rest_frame() -> Frame:
    """The open hand (`workbench.sim.env.OPEN_POSE`) without an object: what the scene shows before a trial."""
    from workbench.sim.env import OPEN_POSE
    from workbench.sim.world import World

    with World() as world:
        world.hand.reset(OPEN_POSE)
        links = link_poses(world.hand)
    return Frame(index=0, row={"t_s": 0.0, "phase": "open"}, links=links)
