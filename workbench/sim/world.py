"""The simulated world: one PyBullet client holding the hand (fixed base) and at most one object.

The hand is mounted palm-down, tilted so that gravity is perpendicular to the thumb-middle pinch line: in the
palm frame the thumb->middle pad direction of a pinch is about (-0.82, 0.56, 0) (scan of the reference
kinematics, urdf/README.md), so world up is the palm-frame direction (sin 35deg, cos 35deg, 0) and world x is the
palm frame's z. A pinched object then hangs below the palm and only the grip's friction holds it; one that slips
falls away from the hand.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from workbench.core.bullet import pybullet as p
from workbench.core.errors import ConfigError, SimulationError
from workbench.sim.hand import Hand, HandConfig
from workbench.objects.body import load_object, object_pose, set_object_pose
from workbench.objects.catalog import ObjectSpec
from workbench.objects.sdf import sdf_for
from workbench.sim.tactile import Fingertip, ObjectGeometry, TactileConfig

#: World up in the palm frame, and the hand's base orientation (palm frame -> world), see the module docstring.
HAND_TILT_RAD = float(np.radians(35.0))
_UP_IN_HAND = np.array([math.sin(HAND_TILT_RAD), math.cos(HAND_TILT_RAD), 0.0])
_X_IN_HAND = np.array([0.0, 0.0, 1.0])
HAND_BASE_ROTATION = np.vstack([_X_IN_HAND, np.cross(_UP_IN_HAND, _X_IN_HAND), _UP_IN_HAND])  # v_w = R v_hand
HAND_BASE_ORIENTATION_XYZW = tuple(float(x) for x in Rotation.from_matrix(HAND_BASE_ROTATION).as_quat())
HAND_BASE_POSITION_M = (0.0, 0.0, 0.30)


@dataclass(frozen=True)
class PhysicsConfig:
    """Physics settings of the world.

    Attributes:
        time_step_s: physics step (s). 2 ms: with the motors' reflected inertia the proximal joints are stable at
            k*dt/J = 0.22, and Bullet's soft contacts (the 8 kN/m fingertip cover) are implicit; a 50 g sphere held
            at 1.5 N drifts as little at 2 ms as at 1 ms, at twice the speed (measured, urdf/README.md).
        solver_iterations: constraint solver iterations per step; 20 holds the pinch as well as 50 did
            (object drift within 2 mm over 6 s) at 1.6 times the speed; 10 lets it creep (10 mm).
        gravity_m_s2: gravitational acceleration (m/s^2), along world -z.
        contact_erp: error reduction of contacts without their own stiffness (0..1).
        friction_anchor: keep lateral friction anchors between steps, which stops slow slip of a held object.
    """

    time_step_s: float = 0.002
    solver_iterations: int = 20
    gravity_m_s2: float = 9.81
    contact_erp: float = 0.2
    friction_anchor: bool = True

    def __post_init__(self) -> None:
        if not 1e-4 <= self.time_step_s <= 0.005:
            raise ConfigError.out_of_range("time_step_s", self.time_step_s, "in [0.0001, 0.005] s")
        if not 1 <= int(self.solver_iterations) <= 1000:
            raise ConfigError.out_of_range("solver_iterations", self.solver_iterations, "in [1, 1000]")
        if not 0 <= self.gravity_m_s2 <= 30:
            raise ConfigError.out_of_range("gravity_m_s2", self.gravity_m_s2, "in [0, 30] m/s^2")
        if not 0 < self.contact_erp <= 1:
            raise ConfigError.out_of_range("contact_erp", self.contact_erp, "in (0, 1]")


@dataclass(frozen=True)
class SoftnessConfig:
    """Foam densification of soft objects.

    Bullet's contact spring is linear; real foam stiffens as its cells collapse. Without that, a fingertip
    pushed with 3-6 N sinks through a 5 g, 325 N/m sponge cube (d fell from 47 to 26 mm, then the contact broke
    and the cube was ejected: measured). At every control tick the object's contact stiffness is set to
    k(delta) = k0 * (1 + (delta / delta_d)^2), delta the deepest current penetration and delta_d =
    `densification_strain` * grasp width / 2. Objects stiffer than `rigid_above_n_per_m` are left alone.

    Attributes:
        densification_strain: penetration (as a fraction of the object's half pinch width) at which the
            stiffness has doubled.
        rigid_above_n_per_m: objects with a catalog stiffness above this are not updated (N/m).
    """

    densification_strain: float = 0.25
    rigid_above_n_per_m: float = 5.0e4

    def __post_init__(self) -> None:
        if not 0 < self.densification_strain <= 1:
            raise ConfigError.out_of_range("densification_strain", self.densification_strain, "in (0, 1]")

    def densification_depth_m(self, grasp_width_m: float) -> float:
        """delta_d (m): the penetration at which a soft object of this pinch width has doubled its stiffness."""
        return self.densification_strain * grasp_width_m / 2.0

    def stiffness_n_per_m(self, depth_m: float, stiffness_n_per_m: float, grasp_width_m: float) -> float:
        """k(delta) (N/m): the densified contact stiffness of a soft object of this catalog stiffness, at a
        penetration depth (m; negative: apart)."""
        return stiffness_n_per_m * (1.0 + (max(depth_m, 0.0) / self.densification_depth_m(grasp_width_m)) ** 2)

    def penetration_m(self, force_n: float, stiffness_n_per_m: float, grasp_width_m: float) -> float:
        """How deep (m) a fingertip pressing with `force_n` sinks into an object of this catalog stiffness, at
        equilibrium: force = k(delta) * delta with the densified k of a soft object (`stiffness_n_per_m`),
        k0 * delta for a rigid one."""
        if force_n <= 0:
            return 0.0
        if stiffness_n_per_m > self.rigid_above_n_per_m:
            return force_n / stiffness_n_per_m
        delta_d = self.densification_depth_m(grasp_width_m)
        # k0 delta^3 / delta_d^2 + k0 delta - force = 0: increasing in delta, one real root
        roots = np.roots([stiffness_n_per_m / delta_d ** 2, 0.0, stiffness_n_per_m, -force_n])
        return float(max(r.real for r in roots if abs(r.imag) < 1e-12))


@dataclass(frozen=True)
class WorldConfig:
    """Everything that defines the simulated scene.

    Attributes:
        ideal_sensors: one switch for every sensor imperfection: when True the fingertips are built with
            `tactile.noise_free()` and the encoders read the exact joint angles (`EncoderConfig.exact()`), for
            tests that need exactness. The mechanics (tendons, contacts) are unchanged.
    """

    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    softness: SoftnessConfig = field(default_factory=SoftnessConfig)
    hand: HandConfig = field(default_factory=HandConfig)
    tactile: TactileConfig = field(default_factory=TactileConfig)
    ideal_sensors: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.ideal_sensors, bool):
            raise ConfigError(f"ideal_sensors={self.ideal_sensors!r}: expected True or False")
        spring, damper = self.hand.tendon.stability(self.physics.time_step_s)
        if not (spring <= 1.0 and damper <= 1.0):
            raise ConfigError(f"tendon springs unstable at a {self.physics.time_step_s} s step: k*dt^2/J = "
                              f"{spring:.2f} and c*dt/J = {damper:.2f}, expected both <= 1 (raise armature_kg_m2)")

    def hand_config(self) -> HandConfig:
        """The hand as built: exact encoders when `ideal_sensors`."""
        return replace(self.hand, encoder=self.hand.encoder.exact()) if self.ideal_sensors else self.hand

    def tactile_config(self) -> TactileConfig:
        """The fingertips as built: noise-free when `ideal_sensors`."""
        return self.tactile.noise_free() if self.ideal_sensors else self.tactile


class World:
    """One PyBullet client with the hand; DIRECT (headless) by default, GUI on request.

    Deterministic: the same sequence of calls gives a bit-identical state.
    Use as a context manager, or call `close()`.

    The fingertips (`fingertips[finger].read(body, rng)`) feel the objects listed in `object_geometry` (body id ->
    `tactile.ObjectGeometry`: the shape's SDF and its frame in the body's inertial frame), which `add_object`
    fills, and read the world's clock `time_s` for their baseline drift.
    """

    def __init__(self, config: WorldConfig | None = None, *, gui: bool = False):
        self.config = config or WorldConfig()
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        if self.client < 0:
            raise SimulationError("could not start a PyBullet client")
        self._hold = None
        self.reset()

    def reset(self) -> None:
        """Empty the client and build the scene again, as a fresh `World` of the same config has it: the same
        calls in the same order after `resetSimulation`, so that the state is bit-identical to a new client's
        (tests/test_env.py compares episodes) without a new client and its start-up."""
        c, ph = self.client, self.config.physics
        self._hold = None
        p.resetSimulation(physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=ph.time_step_s, numSolverIterations=int(ph.solver_iterations),
                                    numSubSteps=0, deterministicOverlappingPairs=1, contactERP=ph.contact_erp,
                                    enableConeFriction=1, physicsClientId=c)
        p.setGravity(0.0, 0.0, -ph.gravity_m_s2, physicsClientId=c)
        self.hand = Hand(c, config=self.config.hand_config(), base_position_m=HAND_BASE_POSITION_M,
                         base_orientation_xyzw=HAND_BASE_ORIENTATION_XYZW)
        # body id -> geometry of the objects the fingertips can feel (filled by add_object)
        self.object_geometry: dict[int, ObjectGeometry] = {}
        tactile_config = self.config.tactile_config()
        # one contact query per physics state, bucketed by hand link, for the fingertips, the foam update and the
        # recordings (PyBullet's contact points change only with a step or a collision detection)
        self._contacts: tuple[int, dict[int, list]] | None = None
        self._contact_epoch = 0
        self.fingertips = {f: Fingertip(c, self.hand.body, link, config=tactile_config,
                                        geometry=self.object_geometry, clock=lambda: self.time_s,
                                        contact_source=self._shared_contacts)
                           for f, link in self.hand.fingertip_links.items()}
        self.object_body: int | None = None
        self.object_spec: ObjectSpec | None = None
        self.time_s = 0.0
        self.steps = 0
        self.step_wall_s = 0.0  # wall time spent inside stepSimulation

    # -- contacts --------------------------------------------------------------------------------------------
    def hand_object_contacts(self) -> dict[int, list]:
        """The contact points between the hand and the object, by hand link index (PyBullet's tuples, each link's
        in the order its own `getContactPoints(linkIndexA=...)` gives them); {} without an object. One query per
        physics state."""
        if self.object_body is None:
            return {}
        if self._contacts is None or self._contacts[0] != self._contact_epoch:
            by_link: dict[int, list] = {}
            for cp in p.getContactPoints(bodyA=self.hand.body, bodyB=self.object_body, physicsClientId=self.client):
                by_link.setdefault(cp[3], []).append(cp)
            self._contacts = (self._contact_epoch, by_link)
        return self._contacts[1]

    def _shared_contacts(self, body: int) -> dict[int, list] | None:
        return self.hand_object_contacts() if body == self.object_body and body is not None else None

    def detect_collisions(self) -> None:
        """PyBullet's collision detection at the current poses, without stepping (the placement preview)."""
        p.performCollisionDetection(physicsClientId=self.client)
        self._contact_epoch += 1

    # -- objects ---------------------------------------------------------------------------------------------
    def add_object(self, spec: ObjectSpec, *, position_m, orientation_xyzw) -> int:
        """Load an object (replacing any previous one) at a world pose."""
        self.remove_object()
        self._contact_epoch += 1
        self.object_body = load_object(self.client, spec, position_m=position_m, orientation_xyzw=orientation_xyzw)
        if self.config.physics.friction_anchor:
            p.changeDynamics(self.object_body, -1, frictionAnchor=1, physicsClientId=self.client)
        self.object_spec = spec
        self.object_geometry[self.object_body] = ObjectGeometry.of_body(self.client, self.object_body, sdf_for(spec))
        self._object_stiffness = spec.contact_stiffness_n_per_m
        return self.object_body

    def hold_object(self, position_m, orientation_xyzw, *, max_force_n: float) -> None:
        """The operator holds the object at a pose with a hand of limited strength.

        A fixed constraint between the world and the object frame, whose force is capped at `max_force_n`: the
        fingers closing on the object can push it a little, as they push a person's loosely held object, instead
        of pressing against an immovable one. `release_object()` lets go.
        """
        self.release_object()
        self.set_object_kinematic(position_m, orientation_xyzw)
        com_pos, com_orn = p.getBasePositionAndOrientation(self.object_body, physicsClientId=self.client)
        self._hold = p.createConstraint(self.object_body, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                        com_pos, childFrameOrientation=com_orn, physicsClientId=self.client)
        p.changeConstraint(self._hold, maxForce=max_force_n, physicsClientId=self.client)

    @property
    def holding(self) -> bool:
        """The operator still holds the object."""
        return getattr(self, "_hold", None) is not None

    def release_object(self) -> None:
        if getattr(self, "_hold", None) is not None:
            p.removeConstraint(self._hold, physicsClientId=self.client)
        self._hold = None

    def update_softness(self) -> None:
        """Foam densification: stiffen a soft object's contacts with its current penetration (SoftnessConfig)."""
        spec, cfg = self.object_spec, self.config.softness
        if spec is None or spec.contact_stiffness_n_per_m > cfg.rigid_above_n_per_m:
            return
        # the hand is the only other body: the object's contacts are the hand's
        depth = max((-cp[8] for cps in self.hand_object_contacts().values() for cp in cps), default=0.0)
        k = cfg.stiffness_n_per_m(depth, spec.contact_stiffness_n_per_m, spec.grasp_width_m)
        if abs(k - self._object_stiffness) > 0.02 * self._object_stiffness:
            p.changeDynamics(self.object_body, -1, contactStiffness=k,
                             contactDamping=spec.contact_damping_n_s_per_m, physicsClientId=self.client)
            self._object_stiffness = k

    def remove_object(self) -> None:
        self.release_object()
        if self.object_body is not None:
            p.removeBody(self.object_body, physicsClientId=self.client)
            self.object_geometry.pop(self.object_body, None)
        self.object_body, self.object_spec = None, None
        self._contact_epoch += 1

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and orientation (xyzw) of the object's own frame (geometric centre) in the world."""
        pos, orn = object_pose(self.client, self.object_body)
        return np.array(pos), np.array(orn)

    def object_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Object linear (m/s) and angular (rad/s) velocity in the world."""
        lin, ang = p.getBaseVelocity(self.object_body, physicsClientId=self.client)
        return np.array(lin), np.array(ang)

    def set_object_kinematic(self, pose_m, orientation_xyzw) -> None:
        """Hold the object (its own frame) at a pose with zero velocity (the operator's hand)."""
        set_object_pose(self.client, self.object_body, position_m=pose_m, orientation_xyzw=orientation_xyzw)
        p.resetBaseVelocity(self.object_body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    # -- stepping --------------------------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance the physics by n steps, applying the hand's motor commands before each."""
        c = self.client
        for _ in range(n):
            self.hand.apply()
            t0 = time.perf_counter()
            p.stepSimulation(physicsClientId=c)
            self.step_wall_s += time.perf_counter() - t0
        self.steps += n
        self._contact_epoch += 1
        self.time_s = self.steps * self.config.physics.time_step_s

    def contact_force_n(self, links: tuple[int, ...]) -> float:
        """Total normal force (N) between these hand links and the object (0 when apart): ground truth from the
        solver, for recordings and tests only; the robot never decides on it (docs/method.md).

        PyBullet also reports manifold points that are still within the contact margin (positive distance, no
        force); only points carrying force count.
        """
        if self.object_body is None:
            return 0.0
        total = 0.0
        contacts = self.hand_object_contacts()
        for link in links:
            for cp in contacts.get(link, ()):
                total += cp[9]
        return total

    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:  # already gone
                pass
            self.client = -1

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
