"""The iCub fingertip: 12 capacitive taxels whose responses come from the object's geometry and the solver's force.

Taxel centres and outward normals come from `urdf/fingertip_taxels.csv` (copied from shared/reference; source:
icub-tech-iit/electronics-boards-public, FTx2 README). Taxel frame: origin on the distal joint axis, -x along the
finger towards the tip, +y out of the pad. In the distal link's frame (x towards the tip, pad on +y, see
`workbench.sim.hand`) the taxel frame is turned by pi about y: x_link = -x_taxel, y_link = y_taxel, z_link = -z_taxel.

Response model, at each read of a fingertip, for every object in contact with its link (PyBullet's contact points
of the link say which; only those are queried):

1. Sample points. The undeformed cover surface is the fingertip's collision capsule (radius R_c = 6.5 mm around the
   taxel ring of 4.4 mm: the ~2 mm silicone foam and conductive layer; urdf/README.md) from the start of the pad
   (8 mm from the joint axis) to the tip. It is covered once, on first use, by sample points about 1 mm apart
   (`sample_spacing_m`), each with its area A_j and outward normal n_j; points too far from every electrode to
   load one (the back of the finger) are dropped: 647 remain.
2. Intrusion. The points are moved into the object's frame (the object's pose and the fingertip link's pose) and
   the object's signed distance (`workbench.objects.sdf`) gives how far the object intrudes into the cover at each of
   them: delta_j = max(0, -sdf(p_j)), averaged over the point's cell (`cell_intrusion`, so that an edge's line,
   narrower than the spacing, cannot fall between points). The solver lets the bodies overlap by its soft-contact
   penetration (d ~ F / k: 0.4 mm on a hard object at 3 N, centimetres in a foam), so the overlap's shape is the
   contact patch: a flat face loads a band along the pad, an edge a line, a small sphere a spot, a large sphere a
   wide patch, and a soft object, into which the fingertip sinks, a wide one.
3. Pressure. A thin elastic layer (Winkler foundation: the cover on a hard object, the object's surface on a
   soft one) carries pressure p_j = (E* / h) delta_j along the cover's normal n_j. The field is then scaled so
   that its total sum_j p_j A_j equals the normal force the solver applies to that fingertip (the sum of the
   normal forces of the link's contact points with that object): the force stays physical, the spread comes from
   geometry (E* / h cancels). Fallback: if the geometry finds no intrusion while the solver reports force (the
   solver's contact margin, or a body without geometry), the force is put on a patch at the force-weighted
   contact point (a Gaussian of variance R_c d / 5 + spacing^2, d the contact's penetration), so it is never lost.
4. The cover's blur, electrode integration, gain. Taxel i responds to the load on each point through the cover,
   s_i = G sum_j W_ij p_j A_j with W_ij = (1/m) sum_e A_e g(|q_ie - q_j|) max(0, n_i . n_j): the point's load
   projected radially onto the sensor surface (q_j), spread by the cover as a 2-D Gaussian g of spread
   `cover_spread_m`, integrated over the electrode (m sub-points q_ie over its disc of area A_e), and weighted by
   how much the load faces the electrode. W (12 x n) is computed once, on first use; a read gathers only the
   rows of the loaded points.
5. Imperfections (`TactileConfig`, on by default; `TactileConfig.noise_free()` turns them off): a per-fingertip
   gain factor, a per-taxel baseline offset and linear drift, all drawn once per trial from the trial's Generator
   for that fingertip on its first read, white noise drawn at every read, and the skin driver's touch threshold
   subtracted. Then rounding to whole counts and saturation at 0..255 (the raw iCub range).

Force estimate (paper, Section II-A): f = || sum_i s_i n_i || / K_cal (N). K_cal (counts per newton) is computed
from this same model (without imperfections) by `calibration_counts_per_n()`: the mean of ||sum_i s_i n_i|| over
1 N pushes of a hard 30 mm sphere on a 3 x 3 grid over the pad where a pinch touches (x = -10.3, -12.2,
-14.1 mm: the taxel rows 0-2, between them, and 5-7; +-30 deg around the pad normal), so the estimate of a pure
normal push is unbiased on average over the pad (tests/test_tactile.py gives its range over the pad for flat,
edge and spherical probes). The robot's calibration does not know a fingertip's gain factor, so with
imperfections on its estimate is off by that factor, as on the real hand.

The taxels' layout, the settings and the cover's precomputed geometry (step 1) are `workbench.sim.taxels`; the
response pipeline (steps 2-5) and the force estimate, pure functions, are `workbench.sim.taxel_response`. This
module reads a fingertip in a PyBullet scene (`Fingertip`, `ObjectGeometry`) and re-exports both.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from workbench.core.bullet import pybullet as p
from workbench.objects.grid_sdf import GridSDF
from workbench.sim.taxel_response import (PROBE_BOX_HALF_M, PROBES, Imperfections, calibration_counts_per_n,
                                          cell_intrusion, fallback_loads, finalize_counts, force_estimate_n,
                                          force_vector_counts, object_points, pad_probe_pose, pressure_loads,
                                          probe_counts, responses_from_loads, sparse_loads, taxel_responses)
from workbench.sim.taxel_response import _loads_at, _sparse_loads
from workbench.sim.taxels import (CALIBRATION_SPHERE_RADIUS_M, CALIBRATION_STIFFNESS_N_PER_M, CAP_CENTER_X_M,
                                  COVER_RADIUS_M, MAX_COUNTS, N_TAXELS, PAD_POINT_TAXEL_M, PAD_START_X_M, PAD_TAXELS,
                                  SENSOR_RADIUS_M,
                                  TAXEL_NORMALS, TAXEL_NORMALS_LINK, TAXEL_POSITIONS_LINK_M, TAXEL_POSITIONS_M,
                                  TAXEL_TO_LINK, TactileConfig, project_to_sensor, sensor_geometry)

__all__ = ["CALIBRATION_SPHERE_RADIUS_M", "CALIBRATION_STIFFNESS_N_PER_M", "CAP_CENTER_X_M", "COVER_RADIUS_M",
           "MAX_COUNTS", "N_TAXELS", "PAD_POINT_TAXEL_M", "PAD_START_X_M", "PAD_TAXELS", "PROBES", "PROBE_BOX_HALF_M", "SENSOR_RADIUS_M",
           "TAXEL_NORMALS", "TAXEL_NORMALS_LINK", "TAXEL_POSITIONS_LINK_M", "TAXEL_POSITIONS_M", "TAXEL_TO_LINK",
           "Fingertip", "Imperfections", "ObjectGeometry", "TactileConfig", "calibration_counts_per_n",
           "cell_intrusion", "fallback_loads", "finalize_counts", "force_estimate_n", "force_vector_counts",
           "object_points", "pad_probe_pose", "pressure_loads", "probe_counts", "project_to_sensor",
           "responses_from_loads", "sensor_geometry", "sparse_loads", "taxel_responses"]


_POSE_BITS = struct.Struct("7d")
#: The SDFs whose reads skip the cover points that provably cannot be loaded (`Fingertip._culled_loads`): the
#: grid's, whose distance costs about 0.05 us a point beyond its fixed cost; the analytic SDFs cost too little per
#: point for the cull's bookkeeping (a dozen array operations) to pay: switched on for them, held reads of the tennis
#: ball and the sponge were slower (docs/explanation/speed.md).
CULLED_SDFS = (GridSDF,)
#: Slack (m) of the cull's test, far above the rounding of the distances and the poses (about 1e-17 m): a point is
#: skipped only when its lower bound clears the loading threshold by this much.
CULL_SLACK_M = 1e-9


@dataclass(frozen=True)
class ObjectGeometry:
    """What a fingertip needs to feel a body: its SDF and its object frame in its inertial (base) frame.

    Attributes:
        sdf: the shape's signed distance, object frame.
        frame_in_base_rotation: (3, 3), object frame -> the body's base (inertial) frame.
        frame_in_base_m: (3,), the object frame's origin in the base frame (m).
    """

    sdf: object
    frame_in_base_rotation: np.ndarray
    frame_in_base_m: np.ndarray

    def __post_init__(self) -> None:
        # the last base pose `frame_in_world` was asked for and its answer: the fingertips read at one physics
        # state ask for the same pose, one after the other
        object.__setattr__(self, "_last_frame", (None, None))

    def frame_in_world(self, base_position_m, base_orientation_xyzw) -> tuple[np.ndarray, np.ndarray]:
        """The object frame in the world, from the body's base pose as PyBullet reports it.

        Args:
            base_position_m: (3,) the base (inertial) frame's position (m), `getBasePositionAndOrientation`'s.
            base_orientation_xyzw: (4,) its orientation.

        Returns:
            (rotation (3, 3) world -> object frame (the transpose of object -> world), the object frame's origin
            (3,) in the world, m). Computed once per base pose: asked again with the same pose (the next
            fingertip read at the same physics state), the same arrays come back.
        """
        # the pose's bits as the key: equal floats of another sign of zero must not share an answer
        key = _POSE_BITS.pack(*base_position_m, *base_orientation_xyzw)
        last_key, frame = self._last_frame
        if key != last_key:
            rot_bw = _quat_matrix(base_orientation_xyzw)
            rot_ow = rot_bw @ self.frame_in_base_rotation  # object -> world
            frame = (rot_ow.T, np.array(base_position_m) + rot_bw @ self.frame_in_base_m)
            object.__setattr__(self, "_last_frame", (key, frame))
        return frame

    @classmethod
    def of_body(cls, client: int, body: int, sdf) -> "ObjectGeometry":
        """Read a loaded body's inertial offset (PyBullet reports the base at the centre of mass)."""
        info = p.getDynamicsInfo(body, -1, physicsClientId=client)
        inv_pos, inv_orn = p.invertTransform(info[3], info[4])
        return cls(sdf, _quat_matrix(inv_orn), np.array(inv_pos))


def _quat_matrix(q) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w)."""
    return np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)


class Fingertip:
    """One fingertip's sensor in a PyBullet scene.

    Args:
        client: PyBullet client id.
        hand_body: the hand's body id.
        link_index: the fingertip link.
        config: the taxel model's settings.
        geometry: body id -> ObjectGeometry, for the bodies the fingertip can feel (World fills it as it loads
            objects; a body in contact without an entry is felt through the fallback patch).
        clock: returns the simulated time (s), for the baseline drift; None: time 0.
        contact_source: body id -> {hand link index: [contact points of that link with the body]}, or None
            to query PyBullet: the world's one query per physics state, shared by the fingertips
            (`World.hand_object_contacts`); each link's points in PyBullet's order, as its own query gives them.
    """

    def __init__(self, client: int, hand_body: int, link_index: int, *, config: TactileConfig,
                 geometry: dict | None = None, clock=None, contact_source=None):
        self.client = client
        self.contact_source = contact_source
        self.hand_body = hand_body
        self.link = link_index
        self.config = config
        self.geometry = geometry if geometry is not None else {}
        self.clock = clock
        self._rng: np.random.Generator | None = None
        self._imperfections: Imperfections | None = None
        self._geo = sensor_geometry(config)
        self._spacing_m = config.sample_spacing_m
        self._gain = config.gain_counts_per_n
        # the cull (`_culled_loads`): a point is loaded when its intrusion -sdf exceeds -spacing / 2, so one whose
        # signed distance is at least spacing / 2 (plus a slack) provably is not
        self._cull_above_m = 0.5 * config.sample_spacing_m + CULL_SLACK_M
        # the farthest sample point from the link's origin (m), a little enlarged against rounding: a change da of
        # the link -> object rotation moves a point by at most |da|_F times this
        self._reach_m = float(np.sqrt((self._geo.points_link_m ** 2).sum(axis=1)).max()) * (1.0 + 1e-9)
        # body -> (its ObjectGeometry, a lower bound (n,) of each sample point's signed distance at the last
        # evaluated pose, that pose's rotation (3, 3) and offset (3,) link -> object frame)
        self._bounds: dict = {}
        #: how many times a body was felt through the fallback patch (force without geometric intrusion) since
        #: this fingertip was built, over all its reads: a count only, it changes no response
        self.fallbacks = 0

    def contacts(self, other_body: int | None = None) -> dict[int, list]:
        """PyBullet contact points of the link that carry force, per body (other_body only, if given)."""
        shared = self.contact_source(other_body) if other_body is not None and self.contact_source else None
        if shared is not None:
            cps = shared.get(self.link, ())
        elif other_body is None:
            cps = p.getContactPoints(bodyA=self.hand_body, linkIndexA=self.link, physicsClientId=self.client)
        else:
            cps = p.getContactPoints(bodyA=self.hand_body, bodyB=other_body, linkIndexA=self.link,
                                     physicsClientId=self.client)
        floor = self.config.contact_force_floor_n
        out: dict[int, list] = {}
        for c in cps:
            if c[9] > floor and c[2] != self.hand_body:
                out.setdefault(c[2], []).append(c)
        return out

    def raw(self, other_body: int | None = None) -> np.ndarray:
        """Noise-free, unsaturated responses (counts, (12,)) to the bodies in contact (or only `other_body`)."""
        contacts = self.contacts(other_body)
        if not contacts:
            return np.zeros(N_TAXELS)
        cfg, geo = self.config, self._geo
        state = p.getLinkState(self.hand_body, self.link, computeForwardKinematics=True, physicsClientId=self.client)
        origin, rot_lw = np.array(state[4]), _quat_matrix(state[5])  # link -> world
        out = np.zeros(N_TAXELS)
        for body, cps in contacts.items():
            force = sum(c[9] for c in cps)
            sparse = None
            g = self.geometry.get(body)
            if g is not None:
                com_pos, com_orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
                rot_ow_t, org_ow = g.frame_in_world(com_pos, com_orn)  # object -> world, transposed; origin
                # sample points: link frame -> world -> object frame, in one affine map
                a = rot_ow_t @ rot_lw
                b = rot_ow_t @ (origin - org_ow)
                lipschitz = getattr(g.sdf, "lipschitz_bound", None) if isinstance(g.sdf, CULLED_SDFS) else None
                if lipschitz is None:
                    sdf = g.sdf.distance((a @ geo.points_link_t + b[:, None]).T)
                    sparse = _sparse_loads(-sdf, force, self._spacing_m, geo.areas_m2)
                else:
                    sparse = self._culled_loads(body, g, lipschitz, a, b, force)
            if sparse is None:
                # the solver's margin (or a body without geometry): a patch at the force-weighted contact point
                pts_w = np.array([c[5] for c in cps])
                forces = np.array([c[9] for c in cps])
                point = ((pts_w - origin) @ (rot_lw @ TAXEL_TO_LINK)).T @ forces / force
                loads = fallback_loads(point, max(-c[8] for c in cps), force, cfg)
                self.fallbacks += 1
                out += responses_from_loads(loads, cfg)
            else:
                idx, loads = sparse
                out += self._gain * (loads @ geo.blur_t[idx])
        return out

    def _culled_loads(self, body: int, g: ObjectGeometry, lipschitz: float, a: np.ndarray, b: np.ndarray,
                      force: float) -> tuple[np.ndarray, np.ndarray] | None:
        """`_sparse_loads` of the body at the link -> object map (a, b), evaluating its SDF only at the points that
        may be loaded; the same loaded indices, intrusions and loads, bit for bit.

        Each point keeps a lower bound of its signed distance. The SDF is L-Lipschitz (`lipschitz`), and the map
        moved every point by at most |a - a'|_F R + |b - b'| (R the farthest point from the link's origin) since
        the last evaluation (a', b'), so each bound drops by L times that; the points whose bound stays at or above
        spacing / 2 (plus a slack) cannot be loaded and are skipped, the others are evaluated and their bounds
        become their distances. The points evaluated are a subset of the cover's in ascending order, mapped by the
        same matrix product column by column, so each gets the bits the full evaluation gives it.
        """
        geo = self._geo
        entry = self._bounds.get(body)
        if entry is None or entry[0] is not g:
            lower = np.full(len(geo.areas_m2), -np.inf)
        else:
            _, lower, a_prev, b_prev = entry
            da, db = (a - a_prev).ravel().tolist(), (b - b_prev).tolist()
            move = (math.sqrt(sum(x * x for x in da)) * self._reach_m
                    + math.sqrt(db[0] * db[0] + db[1] * db[1] + db[2] * db[2]))
            lower = lower - lipschitz * move * (1.0 + 1e-9)
        todo = np.flatnonzero(~(lower >= self._cull_above_m))  # NaN bounds are evaluated
        sdf = g.sdf.distance((a @ geo.points_link_t[:, todo] + b[:, None]).T)
        lower[todo] = sdf
        self._bounds[body] = (g, lower, a, b)
        intrusion = -sdf
        hit = intrusion > -0.5 * self._spacing_m
        if not hit.any():
            return None
        return _loads_at(todo[hit], intrusion[hit], force, self._spacing_m, geo.areas_m2)

    def read(self, other_body: int | None = None, rng: np.random.Generator | None = None) -> np.ndarray:
        """The 12 taxel responses (raw counts, 0..255), shape (12,).

        Args:
            other_body: only feel this body (None: every body in contact with the fingertip).
            rng: this fingertip's Generator for the trial. The first read with a given Generator draws the
                trial's imperfections (gain factor, baseline offsets and drift rates) from it; every read then
                draws the white noise. None: no imperfections (noise-free counts).
        """
        raw = self.raw(other_body)
        if rng is None or not self.config.imperfect:
            return finalize_counts(raw, self.config, None)
        now = float(self.clock()) if self.clock is not None else 0.0
        if rng is not self._rng:
            self._rng = rng
            self._imperfections = Imperfections.draw(rng, self.config, now)
        return finalize_counts(raw, self.config, rng, imperfections=self._imperfections, time_s=now)
