"""The collaborative operator of the paper's protocol: presents an object between thumb and middle finger.

Each presentation is drawn from a seeded `numpy.random.Generator` (documented distribution):

- position: the pinch centre plus an offset along the pinch axis ~ U(-m, m) with
  m = min(6 mm, (aperture - grasp width)/2 - 2 mm - the centre's own shift along the axis), and offsets along
  the two other axes ~ U(-6 mm, 6 mm). The pinch centre is where the thumb and middle pads meet an object of
  that width: their midpoint with both proximal joints closed until the pads are the grasp width apart (the
  open hand's pad midpoint when not given). The fingertips move on arcs, not along the open hand's pinch line:
  closing to 27 mm moves the thumb pad 15 mm across that line and the midpoint 9 mm across and 3 mm down, so a
  small cube handed at the open hand's midpoint was missed by the thumb (docs/holding.md);
- orientation: the object's local x on the pinch axis and local z up, then rotated by roll about the pinch axis
  ~ U(-20, 20) deg, pitch ~ U(-10, 10) deg and yaw about world up ~ U(-15, 15) deg.

The operator holds the object still (kinematically) until both fingertips press on it, then lets go.

Where the drawn presentation is then moved to, so that only the two fingertips reach the object and their pinch
holds it, is the operator's search (`clear_of_hand`): kinematic previews of the hand closing from `OPEN_POSE`, on
PyBullet's ground-truth geometry. `workbench.sim.env.HandEnv.reset` draws and searches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from workbench.core.bullet import pybullet as p
from workbench.core.errors import ConfigError
from workbench.sim.taxels import PAD_POINT_TAXEL_M, TAXEL_TO_LINK

if TYPE_CHECKING:
    from workbench.objects.spec import ObjectSpec
    from workbench.sim.hand import Hand
    from workbench.sim.world import World

#: The open hand (motor angles, rad): thumb opposed, distal joints slightly flexed, the pinch aperture about 90 mm.
OPEN_POSE: dict[str, float] = {
    "adduction": 0.0, "thumb_opposition": 1.33, "thumb_proximal": 0.0, "thumb_distal": 0.4,
    "index_proximal": 0.0, "index_distal": 0.0, "middle_proximal": 0.2, "middle_distal": 0.4, "ring_little": 0.0,
}
#: The two fingers the operator presents the object between (the paper's pinch).
PINCH_FINGERS = ("thumb", "middle")


@dataclass(frozen=True)
class OperatorConfig:
    """The presentation distribution.

    Attributes:
        lateral_range_m: half-width of the uniform offsets across the pinch axis (m).
        axial_range_m: largest half-width of the uniform offset along the pinch axis (m).
        clearance_m: gap kept between the object and each open fingertip (m).
        roll_range_deg: half-width of the roll about the pinch axis (deg).
        pitch_range_deg: half-width of the pitch (deg).
        yaw_range_deg: half-width of the yaw about world up (deg).
        informed: the operator knows the object (the default, every collection so far): it pinches the object
            along the catalog's pinch axis (local x) and its search (`clear_of_hand`) judges a pinch with the
            object's true friction, mass and contact stiffness. False (an ablation, `workbench ablate --variants
            uninformed_operator`): the pinch axis is the object's principal axis that a pinch takes first
            (`principal_pinch_axis`, the rule the catalog applies to meshes without a given pinch axis), and the
            search assumes what a person handing over an unknown object can only guess: friction
            `ASSUMED_FRICTION`, no weight, a rigid object (no press depth).
    """

    lateral_range_m: float = 0.006
    axial_range_m: float = 0.006
    clearance_m: float = 0.002
    roll_range_deg: float = 20.0
    pitch_range_deg: float = 10.0
    yaw_range_deg: float = 15.0
    informed: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.informed, bool):
            raise ConfigError(f"informed={self.informed!r}: expected True or False")
        for name in ("lateral_range_m", "axial_range_m", "clearance_m"):
            if not 0 <= getattr(self, name) <= 0.03:
                raise ConfigError.out_of_range(name, getattr(self, name), "in [0, 0.03] m")
        for name in ("roll_range_deg", "pitch_range_deg", "yaw_range_deg"):
            if not 0 <= getattr(self, name) <= 180:
                raise ConfigError.out_of_range(name, getattr(self, name), "in [0, 180] deg")


@dataclass(frozen=True)
class Placement:
    """One presentation: offsets in the pinch frame (m) and rotations (rad), plus the resulting world pose."""

    dx_m: float
    dy_m: float
    dz_m: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    position_m: tuple[float, float, float]
    orientation_xyzw: tuple[float, float, float, float]

    def as_dict(self) -> dict[str, float]:
        return {"place_dx_m": self.dx_m, "place_dy_m": self.dy_m, "place_dz_m": self.dz_m,
                "place_roll_rad": self.roll_rad, "place_pitch_rad": self.pitch_rad, "place_yaw_rad": self.yaw_rad}


def pinch_frame(thumb_pad_m: np.ndarray, middle_pad_m: np.ndarray) -> np.ndarray:
    """Rotation (3x3, columns = axes in world) with x from thumb pad to middle pad and z as close to up as can be."""
    x = np.asarray(middle_pad_m, float) - np.asarray(thumb_pad_m, float)
    x /= np.linalg.norm(x)
    up = np.array([0.0, 0.0, 1.0])
    z = up - (up @ x) * x
    z /= np.linalg.norm(z)
    return np.column_stack([x, np.cross(z, x), z])


def draw_placement(rng: np.random.Generator, *, thumb_pad_m: np.ndarray, middle_pad_m: np.ndarray,
                   grasp_width_m: float, config: OperatorConfig = OperatorConfig(),
                   pinch_centre_m: np.ndarray | None = None) -> Placement:
    """Draw one presentation of an object of the given pinch width between the open fingertips.

    Args:
        thumb_pad_m, middle_pad_m: the pad points of the open hand (world, m): the pinch axis and aperture.
        grasp_width_m: the object's width across the pinch (m).
        config: the presentation distribution.
        pinch_centre_m: where the pads meet an object of this width (world, m); None: the open pads' midpoint.
    """
    aperture = float(np.linalg.norm(np.asarray(middle_pad_m) - np.asarray(thumb_pad_m)))
    frame = pinch_frame(thumb_pad_m, middle_pad_m)
    open_centre = (np.asarray(thumb_pad_m, float) + np.asarray(middle_pad_m, float)) / 2.0
    centre = open_centre if pinch_centre_m is None else np.asarray(pinch_centre_m, float)
    if centre.shape != (3,) or not np.all(np.isfinite(centre)):
        raise ConfigError(f"pinch_centre_m={pinch_centre_m!r}: expected a finite 3-vector (m)")
    margin = (aperture - grasp_width_m) / 2.0 - config.clearance_m - abs(float((centre - open_centre) @ frame[:, 0]))
    if margin < 0:
        raise ConfigError(f"object of grasp width {grasp_width_m * 1000:.1f} mm does not fit the open hand's "
                          f"{aperture * 1000:.1f} mm aperture (with {config.clearance_m * 1000:.1f} mm clearance)")
    axial = min(config.axial_range_m, margin)
    lat = config.lateral_range_m
    dx = rng.uniform(-axial, axial)
    dy = rng.uniform(-lat, lat)
    dz = rng.uniform(-lat, lat)
    roll = np.radians(rng.uniform(-config.roll_range_deg, config.roll_range_deg))
    pitch = np.radians(rng.uniform(-config.pitch_range_deg, config.pitch_range_deg))
    yaw = np.radians(rng.uniform(-config.yaw_range_deg, config.yaw_range_deg))
    position = centre + frame @ np.array([dx, dy, dz])
    return Placement(float(dx), float(dy), float(dz), float(roll), float(pitch), float(yaw),
                     tuple(float(v) for v in position),
                     presentation_orientation(frame, yaw_rad=yaw, roll_rad=roll, pitch_rad=pitch))


def presentation_orientation(frame: np.ndarray, *, yaw_rad: float = 0.0, roll_rad: float = 0.0,
                             pitch_rad: float = 0.0) -> tuple[float, float, float, float]:
    """An object's orientation (xyzw) in a pinch frame: its local x on the frame's pinch axis and local z up,
    rolled about the pinch axis and pitched, then turned by the yaw about world up. The one composition of
    `draw_placement`, `level_orientation` (the drawn yaw alone) and `square_orientation` (no turn at all)."""
    world = Rotation.from_matrix(frame)
    if yaw_rad:  # a zero turn is left out, not composed: composing the identity changes the quaternion's last bits
        world = Rotation.from_euler("z", yaw_rad) * world
    if roll_rad or pitch_rad:
        world = world * Rotation.from_euler("xyz", [roll_rad, pitch_rad, 0.0])
    return tuple(float(v) for v in world.as_quat())


def level_orientation(placement: Placement, thumb_pad_m: np.ndarray, middle_pad_m: np.ndarray) -> tuple:
    """The placement's orientation without its roll and pitch (xyzw): the drawn yaw about the vertical applied
    to the pinch frame of the open pads."""
    return presentation_orientation(pinch_frame(thumb_pad_m, middle_pad_m), yaw_rad=placement.yaw_rad)


def square_orientation(thumb_pad_m: np.ndarray, middle_pad_m: np.ndarray) -> tuple:
    """The pinch frame of the pads closed on the object (xyzw): the object's pinch axis on the line between the
    pads as they meet it, local z up; no roll, pitch or yaw (a box's faces square to the fingertips)."""
    return presentation_orientation(pinch_frame(thumb_pad_m, middle_pad_m))


# -- the uninformed operator (`OperatorConfig.informed` False) ----------------------------------------------
#: The friction coefficient an operator who does not know the object assumes in its search (1): 0.5, about
#: the middle of the catalog's 0.3 (a slippery box) to 1.0 (rubber); a stated reason, not a measurement.
ASSUMED_FRICTION = 0.5


def object_extents_m(spec: ObjectSpec) -> tuple[float, float, float]:
    """The object's extents along its local x, y, z (m), from its catalog sizes (`ObjectSpec.dims_m`)."""
    d = tuple(float(v) for v in spec.dims_m)
    if spec.shape == "sphere":
        return (d[0], d[0], d[0])
    if spec.shape in ("cylinder", "cup"):
        return (d[0], d[0], d[1])
    return (d[0], d[1], d[2])


def principal_pinch_axis(spec: ObjectSpec) -> int:
    """The local axis (0 x, 1 y, 2 z) an operator who does not know the catalog's pinch axis pinches: of the
    object's axes (for the catalog's primitives and meshes, its principal axes), the narrowest whose extent the
    hand can pinch (`workbench.objects.mesh.MIN_GRASP_WIDTH_M` .. `MAX_GRASP_WIDTH_M`), ties to the lower axis:
    the rule `workbench.objects.mesh` applies to a mesh without a given pinch axis. 0 (the catalog's axis) when
    no axis fits."""
    from workbench.objects.mesh import pinchable_axes

    fits = pinchable_axes(object_extents_m(spec))
    return fits[0] if fits else 0


#: Turns (object frame) that bring local axis i onto local x, where the presentation puts the pinch axis.
_AXIS_TO_X = {1: Rotation.from_euler("z", -np.pi / 2), 2: Rotation.from_euler("y", np.pi / 2)}


def pinch_on_axis(orientation_xyzw, axis: int) -> tuple[float, float, float, float]:
    """A presentation's orientation (xyzw) turned so that the object's local `axis` lies where its local x was
    (on the pinch axis); axis 0 returns it unchanged."""
    if axis == 0:
        return tuple(orientation_xyzw)
    return tuple(float(v) for v in (Rotation.from_quat(orientation_xyzw) * _AXIS_TO_X[axis]).as_quat())


# -- the operator's search: kinematic previews on ground-truth geometry --------------------------------------
#: The presented object's centre sits at least this far below the fingertips' touch line (m): a pinched object
#: is a pendulum about the pinch axis, stable only with its centre of mass below it; 2 mm covers the shift of
#: the contact centroid as the covers compress under the grip (about 1 mm at 3 N).
HANG_M = 0.002
#: Joint increment of the kinematic approach preview (rad): 0.5 mm of fingertip travel at 65 mm from the joint.
PREVIEW_STEP_RAD = 0.008
#: The preview first closes in steps of this (rad, 2.6 mm of fingertip travel: less than any object's width).
PREVIEW_COARSE_STEP_RAD = 0.04
#: The preview steps over the grid angles at which its fingertip cannot yet touch: those it reaches moving less than
#: its gap to the object less this (m, for Bullet's collision margins; `Hand.fingertip_reach_m` bounds the move);
#: within this range (m) the gap is measured, beyond it taken as this.
PREVIEW_SPARE_M = 0.0002
PREVIEW_GAP_RANGE_M = 0.05
#: The gap queries first look this far (m), and as far as PREVIEW_GAP_RANGE_M only when they find nothing: the fine
#: steps', which start one coarse step (2.6 mm of fingertip travel) short of a touch, so that their gaps are within
#: it, and the coarse steps', most of whose gaps are within 20 mm. A nearer threshold spares Bullet the distances
#: of the object's parts beyond it, and a query that finds a point gives the nearest distance that the query within
#: PREVIEW_GAP_RANGE_M gives (`within`).
PREVIEW_FINE_LOOK_M = 0.005
PREVIEW_COARSE_LOOK_M = 0.02
#: A presentation's rank in the operator's search (`clear_of_hand`): no fit; only the two fingertips
#: reach the object; and its pinch is antipodal; and the pinch also carries the object's weight.
NO_FIT, FITS, ANTIPODAL, CARRIES_WEIGHT = 0, 1, 2, 3


def within(points: Sequence[tuple], gap_m: float) -> list[tuple]:
    """Of PyBullet's closest points (`getClosestPoints` tuples), those at most `gap_m` apart, in their order.

    Applied to the points of one query at a threshold T, this is what the same query at any threshold t <= T
    returns (the preview asks once where it asked at several thresholds): Bullet computes each pair of collision
    shapes' distance the same whatever the threshold, and PyBullet keeps the points at most the threshold apart
    (bullet3 `PhysicsServerCommandProcessor.cpp`, closest-points mode: `m_distance1 <= m_closestDistanceThreshold`).
    The threshold only widens the shapes' bounding-box pre-tests (which pass every pair at most t apart, and leave
    the order of the depth-first traversal over the rest), picks the closest-point rather than the contact-point
    algorithm for a compound's child pair (for the convex shapes here both the same `btConvexConvexAlgorithm`
    creator, without perturbation, on a fresh manifold of the same two bodies) and moves GJK's early exit
    (`btGjkPairDetector`: it fires only once the pair is provably farther apart than the margins, the
    contact-breaking threshold and T, so never for a pair whose distance is at most t, and until it fires both
    queries do the same arithmetic); the capsule-sphere and capsule-capsule distances are closed forms that the
    threshold only cuts off above it. tests/test_presentation_fast.py checks the equality on every query of
    searches over the catalog.
    """
    return [cp for cp in points if cp[8] <= gap_m]


def pinch_is_antipodal(touches: Sequence[tuple], friction: float, *, grip_n: float = 1.0,
                       weight_n: float = 0.0) -> bool:
    """Whether a two-finger pinch can hold: each fingertip's push lies inside its friction cone.

    Two soft fingers hold an object against small loads only if the line joining their contacts lies within
    the friction cone (half-angle atan(mu)) at each (Nguyen 1988, "Constructing force-closure grasps", IJRR
    7(3)). A fingertip that meets a shoulder of a curved object or the edge of a thin one presses along a
    normal tilted past atan(mu) and squeezes the object out of the pinch: the rubber duck pinched above its
    belly's widest section was dropped in 4 of 20 trials of each condition that way (docs/holding.md).

    With `weight_n` > 0 the pinch must also carry the object's weight once the operator lets go: each fingertip
    pushes `grip_n` along the touch line and carries half the weight (straight up, world z; the two equal,
    symmetric covers share the tangential load equally), and that sum must lie inside its cone. A pinch on the
    cone's edge holds with no load and slides under the weight (the gelatin box pinched with one fingertip on
    its rounded edge, docs/holding.md); with `weight_n` = 0 this is Nguyen's condition alone.

    Args:
        touches: the thumb's and the middle fingertip's closest points to the object, as PyBullet's
            `getClosestPoints(object, hand, ...)` returns them (positionOnB [6] on the fingertip,
            contactNormalOnB [7] pointing from the fingertip toward the object: the direction it pushes).
        friction: the effective friction coefficient of the fingertip against the object.
        grip_n: the normal force each fingertip presses with when the pinch carries the weight (N).
        weight_n: the object's weight (N).
    """
    (thumb_cp, middle_cp) = touches
    line = np.asarray(middle_cp[6], float) - np.asarray(thumb_cp[6], float)
    length = float(np.linalg.norm(line))
    if length < 1e-9:
        return False
    line /= length
    lift = np.array([0.0, 0.0, 0.5 * weight_n])
    cos_cone = math.cos(math.atan(friction))
    for push, cp in ((grip_n * line + lift, thumb_cp), (-grip_n * line + lift, middle_cp)):
        if float(np.asarray(cp[7], float) @ push) < cos_cone * float(np.linalg.norm(push)):
            return False
    return True


def pad_points(hand: Hand) -> tuple[np.ndarray, np.ndarray]:
    """The thumb's and middle's pad points (world, m), from PyBullet's link poses."""
    out = []
    for f in PINCH_FINGERS:
        pos, orn = hand.link_pose(hand.fingertip_links[f])
        rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        out.append(pos + rot @ (TAXEL_TO_LINK @ PAD_POINT_TAXEL_M))
    return out[0], out[1]


def gap_m(w: World, finger: str) -> float:
    """Distance (m) between a fingertip and the world's object (0 when touching): ground truth."""
    cps = p.getClosestPoints(w.object_body, w.hand.body, 1.0, linkIndexB=w.hand.fingertip_links[finger],
                             physicsClientId=w.client)
    return max(0.0, min((cp[8] for cp in cps), default=math.inf))


def closed_pads(hand: Hand, width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The thumb's and middle's pad points (world, m) with both proximal joints closed (kinematically, in
    PREVIEW_STEP_RAD steps) until the pads are `width_m` apart. The hand is put back in its open pose.

    From the second step on only the two proximal joints turn, each pad on a circle about its joint's axis, so a
    step moves it at most its distance from the joint's origin times the step: the steps at which the pads cannot
    be `width_m` apart yet are reset, as every step is, but not measured."""
    pose = dict(OPEN_POSE)
    unmeasured = 0  # steps ahead at which the pads are provably farther apart than width_m
    arms = None  # the two pads' distances from their proximal joints' origins (m), summed
    for i in range(400):
        if unmeasured and i < 399:  # the last step is measured: its pads are the answer when none is close enough
            unmeasured -= 1
        else:
            thumb, middle = pad_points(hand)
            apart = float(np.linalg.norm(middle - thumb))
            if apart <= width_m:
                break
            if i >= 1:  # the hand at rest in the pose, only the two closing motors moving from here
                if arms is None:
                    arms = sum(float(np.linalg.norm(pad - hand.link_pose(hand.joint_index[f"{f}_1"])[0]))
                               for f, pad in zip(PINCH_FINGERS, (thumb, middle)))
                unmeasured = max(0, int((apart - width_m - PREVIEW_SPARE_M) / (arms * PREVIEW_STEP_RAD)))
        for m in ("thumb_proximal", "middle_proximal"):
            pose[m] = min(hand.motor_limits[m][1], pose[m] + PREVIEW_STEP_RAD)
        if i == 0:  # every joint at rest in the pose once, then only the two closing motors move
            hand.reset(pose)
        else:
            for m in ("thumb_proximal", "middle_proximal"):
                hand.reset_motor(m, pose[m])
    hand.reset(OPEN_POSE)
    return thumb, middle


def clear_of_hand(w: World, spec: ObjectSpec, position: np.ndarray, orientation_xyzw, *, grip_n: float,
                  press_grip_n: float, level_xyzw=None, square_xyzw=None,
                  informed: bool = True) -> tuple[tuple[np.ndarray, tuple], float, bool]:
    """Present the world's object (`spec`, loaded) so that only the thumb and middle fingertips will reach it.

    The operator holds the object between the fingertips, not against the palm or the phalanges. A
    candidate pose must clear both open fingertips by 1 mm; then the hand's closing is previewed
    kinematically: thumb and middle proximal joints close, each on its own, until its fingertip touches the
    object (the approach stops the finger there); then every hand link other than the two fingertips must
    clear the object (else a phalanx meets it first and blocks the fingertip), and the object's centre must
    hang at least HANG_M below the line through the two touch points.

    The operator tries an orientation and the same turned by +-90 deg about the pinch axis, moving the object
    out, perpendicular to the pinch axis (mostly down, away from the palm), in 1 mm steps up to 40 mm, and
    stops each at the smallest move whose pinch is antipodal (`pinch_is_antipodal`: the touch line inside
    both friction cones; the third value returned says whether the presentation is); moved further, an
    object is pinched nearer its edge (a tall can is held lying under the fingers, not through the palm,
    and large boxes are pinched near an edge, as a person hands them over). Of these it wants one whose
    pinch also carries the object's weight: previewed pressed as deep as the protocol's strongest grip
    (`press_grip_n`, the squeeze's) presses the fingertips in (`SoftnessConfig.penetration_m`: 6.5 mm in the
    sponge, 0.03 mm in a rigid box), no other hand link touching the object there, each fingertip pushing the
    stabilization grip (`grip_n`) along the touch line plus half the weight up inside its cone. The
    orientations, in turn until one carries the weight: the drawn one; levelled (`level_xyzw`: the drawn
    yaw without its roll and pitch, as a person straightens a thin sponge whose tilt put a fingertip over
    its edge); squared (`square_xyzw`: the object's pinch axis on the line between the pads as they close
    to its width, no roll, pitch or yaw, as a person hands a slippery box over with its faces square to
    the fingertips: the drawn yaw alone, up to 15 deg, tilts the touch line past the gelatin box's 16.7 deg
    cone). Without one that carries the weight it takes an antipodal pinch (the drawn orientation first,
    then the smallest move); without that, the smallest move that fits (a thin box pinched near its corner
    by fingertips at different heights). The hand is put back in its open pose afterwards.

    The preview used to close both fingers until the two pad points were the object's width apart; the
    fingertips' rounded covers then sank 5-10 mm into the object and the middle phalanx overlapped it, so
    the object was moved 14-20 mm further out than needed and the fingertips met it near its top edge:
    the cause of most failed trials (docs/holding.md).

    Args:
        w: the world, its object loaded (`World.add_object`); the object is moved kinematically.
        spec: the object's catalog entry (friction, mass, contact stiffness, grasp width).
        position: the drawn position (3,) (world, m).
        orientation_xyzw: the drawn orientation.
        grip_n: the grip (N) each fingertip presses with when the pinch carries the weight.
        press_grip_n: the strongest grip (N) the fingertips will press with: the preview presses them as deep.
        level_xyzw: the levelled orientation to try (`level_orientation`), or None.
        square_xyzw: the squared orientation to try (`square_orientation`), or None.
        informed: judge the pinch with the object's true friction, weight and press depth (the default); False:
            with `ASSUMED_FRICTION`, no weight and no press depth (`OperatorConfig.informed`).

    Returns:
        ((position (3,), orientation xyzw) of the presentation, the move it needed (m; NaN: none fitted),
        whether its pinch is antipodal).
    """
    hand, c, obj = w.hand, w.client, w.object_body
    thumb_pad, middle_pad = pad_points(hand)
    axis = (middle_pad - thumb_pad) / np.linalg.norm(middle_pad - thumb_pad)
    out = position - hand.link_position_base()
    out -= (out @ axis) * axis
    out /= np.linalg.norm(out)
    tips = {hand.fingertip_links["thumb"], hand.fingertip_links["middle"]}
    others = frozenset([-1] + [j for j in hand.link_index.values() if j not in tips])
    reach = {f: hand.fingertip_reach_m(f) for f in PINCH_FINGERS}
    hand.reset(OPEN_POSE)

    def near(link: int, gap_m: float) -> list:
        """The link's closest points to the object at most gap_m apart (PyBullet's tuples): none when clear."""
        return p.getClosestPoints(obj, hand.body, gap_m, linkIndexB=link, physicsClientId=c)

    def any_near(links: frozenset, gap_m: float) -> bool:
        """Whether any of these links is within gap_m of the object: one query of the whole hand, the
        same pairs as one query per link."""
        return any(cp[4] in links for cp in p.getClosestPoints(obj, hand.body, gap_m, physicsClientId=c))

    def gap(link: int, look_m: float = PREVIEW_GAP_RANGE_M) -> float:
        """The link's distance to the object as a query within PREVIEW_GAP_RANGE_M measures it (the range when
        farther): from a query within look_m when that finds a point (the same nearest distance, `within`)."""
        cps = near(link, look_m)
        if not cps and look_m < PREVIEW_GAP_RANGE_M:
            cps = near(link, PREVIEW_GAP_RANGE_M)
        return min((cp[8] for cp in cps), default=PREVIEW_GAP_RANGE_M)

    def look(tip: int, step: float) -> tuple[list, float | None]:
        """At the fingertip's pose, what the scan asks: its points on the object (at most 0 apart, as `near` gives
        them) and, when there are none, its gap (`gap`; None: not asked yet). A fine step's fingertip is within a
        coarse step of its touch, and one query within PREVIEW_FINE_LOOK_M answers both (`within`); a coarse
        step's, often far from the object, asks for the touch alone first."""
        if step == PREVIEW_STEP_RAD:
            cps = near(tip, PREVIEW_FINE_LOOK_M)
            if cps:
                return within(cps, 0.0), min(cp[8] for cp in cps)
            return [], gap(tip)
        return near(tip, 0.0), None

    def deepest(link: int):
        """The link's deepest point on the object (PyBullet's closest-point tuple); None when apart."""
        cps = near(link, 0.0)
        return min(cps, key=lambda cp: cp[8]) if cps else None

    def fits() -> int:
        """Preview the approach at the object's current pose: both fingertips touch, nothing else does.
        Returns the presentation's rank: NO_FIT, FITS, ANTIPODAL or CARRIES_WEIGHT."""
        pose = dict(OPEN_POSE)
        # only the two proximal motors move in the preview: the rest of the hand stays as the search's first
        # reset left it, open. Every reset is the step-by-step scan's own, at the angles its gaps give: the
        # physics after the search depends on each of them (each moves the links' bounding boxes in Bullet's
        # broadphase), not only on where the hand ends up; the queries, which change nothing, are what is saved
        for f in PINCH_FINGERS:
            hand.reset_motor(f"{f}_proximal", pose[f"{f}_proximal"])
        # each fingertip's points within PREVIEW_GAP_RANGE_M at the open pose answer its 1 mm clearance, and the
        # first step of its closing: touch and gap (closing the other finger moves neither it nor the object)
        opened = {}
        for f in PINCH_FINGERS:
            opened[f] = near(hand.fingertip_links[f], PREVIEW_GAP_RANGE_M)
            if within(opened[f], 0.001):
                return NO_FIT  # handed between the open fingertips, not against one (it would start pressed)
        touch = {}
        for f in PINCH_FINGERS:
            motor, tip = f"{f}_proximal", hand.fingertip_links[f]
            hi = hand.motor_limits[motor][1]
            touching = []  # clear by 1 mm at the open pose
            gap_m = min((cp[8] for cp in opened[f]), default=PREVIEW_GAP_RANGE_M)
            for step in (PREVIEW_COARSE_STEP_RAD, PREVIEW_STEP_RAD):  # coarse, then back one step and fine
                if step == PREVIEW_STEP_RAD and pose[motor] > OPEN_POSE[motor]:
                    pose[motor] = max(OPEN_POSE[motor], pose[motor] - PREVIEW_COARSE_STEP_RAD)
                    hand.reset_motor(motor, pose[motor])
                    touching, gap_m = look(tip, step)
                while not touching:
                    if gap_m is None:
                        gap_m = gap(tip, PREVIEW_COARSE_LOOK_M)
                    # the grid angles ahead at which the fingertip cannot touch yet (it moves at most reach[f]
                    # per radian): stepped over without a query, the same angles in the same additions
                    for _ in range(max(0, int((gap_m - PREVIEW_SPARE_M) / (reach[f] * step)))):
                        if pose[motor] >= hi:
                            break
                        pose[motor] = min(hi, pose[motor] + step)
                    if pose[motor] >= hi:
                        hand.reset_motor(motor, pose[motor])  # the hand left as the step-by-step scan leaves it
                        return NO_FIT  # this fingertip closes past the object
                    pose[motor] = min(hi, pose[motor] + step)
                    hand.reset_motor(motor, pose[motor])
                    touching, gap_m = look(tip, step)
            touch[f] = touching
        if any_near(others, 0.001):
            return NO_FIT
        # the object must hang from the pinch: its centre (its centre of mass, uniform primitives) at least
        # HANG_M below the line through the two touch points, else it balances on the fingertips and
        # topples about the pinch axis (the wood cube, pinched below its centre)
        # each fingertip's deepest point, from its points where it stopped: closing the other finger moved neither
        # this fingertip nor the object, so a query now returns the same points
        touches = [min(touch[f], key=lambda cp: cp[8]) for f in PINCH_FINGERS]
        touch_z = [cp[5][2] for cp in touches]
        if w.object_pose()[0][2] > float(np.mean(touch_z)) - HANG_M:
            return NO_FIT
        if not pinch_is_antipodal(touches, friction):
            return FITS
        # pressed: each fingertip closed on until it sinks as deep as the squeeze's grip presses it (a soft
        # object's fingertip sinks millimetres, and near a thin object's edge the contact's normal then turns
        # toward its top or bottom face: the sponge squeezed out over its 14 mm edge)
        pressed = []
        for f, point in zip(PINCH_FINGERS, touches):
            motor, tip = f"{f}_proximal", hand.fingertip_links[f]
            hi = hand.motor_limits[motor][1]
            while -point[8] < depth_m and pose[motor] < hi:
                pose[motor] = min(hi, pose[motor] + PREVIEW_STEP_RAD)
                hand.reset_motor(motor, pose[motor])
                point = deepest(tip)
                if point is None:
                    return ANTIPODAL  # the pressed fingertip passes the object: it would slide off it
            pressed.append(point)
        if any_near(others, 0.0):
            # a phalanx reaches the object once the fingertips have sunk in (the thumb's middle phalanx on the
            # sponge's top face): it pushes the object where no force sensor sees it
            return ANTIPODAL
        if pinch_is_antipodal(pressed, friction, grip_n=grip_n, weight_n=weight_n):
            return CARRIES_WEIGHT
        return ANTIPODAL

    # per orientation, the smallest move that gives an antipodal pinch (else the smallest that fits); among
    # those the highest rank (CARRIES_WEIGHT > ANTIPODAL > FITS), then a drawn orientation before a levelled
    # one before a squared one, then the smallest move
    weight_n = spec.mass_kg * w.config.physics.gravity_m_s2 if informed else 0.0
    friction = spec.friction if informed else ASSUMED_FRICTION
    # as deep as the squeeze presses: a pinch judged at the 4 N grip alone put the sponge's fingertips on its
    # edges' rims, which the 6 N squeeze pressed over them (docs/holding.md); unknown stiffness: taken as rigid
    depth_m = (w.config.softness.penetration_m(press_grip_n, spec.contact_stiffness_n_per_m, spec.grasp_width_m)
               if informed else 0.0)
    best = None  # (sort key, position, orientation)
    tries = [(0, orientation_xyzw, turn) for turn in (0.0, np.pi / 2, -np.pi / 2)]
    for group, xyzw in ((1, level_xyzw), (2, square_xyzw)):
        if xyzw is not None:
            tries += [(group, xyzw, turn) for turn in (0.0, np.pi / 2, -np.pi / 2)]
    for group, drawn, turn in tries:
        if group and best is not None and best[0][0] == -CARRIES_WEIGHT and best[0][1] < group:
            break  # levelled, then squared, only when what came before gives no pinch that carries the weight
        orn = tuple((Rotation.from_rotvec(turn * axis) * Rotation.from_quat(drawn)).as_quat())
        for k in range(41):
            if best is not None and best[0][0] == -CARRIES_WEIGHT and k >= best[0][2]:
                break
            pos = position + 0.001 * k * out
            w.set_object_kinematic(pos.tolist(), orn)
            w.detect_collisions()
            rank = fits()
            key = (-rank, group, k)
            if rank and (best is None or key < best[0]):
                best = (key, pos, orn)
            if rank >= ANTIPODAL:
                break  # this orientation's smallest antipodal move: moved further, it is pinched nearer an edge
    antipodal = best is not None and -best[0][0] >= ANTIPODAL
    hand.reset(OPEN_POSE)
    if best is None:
        return (position + 0.04 * out, tuple(orientation_xyzw)), math.nan, antipodal
    return (best[1], best[2]), 0.001 * best[0][2], antipodal
