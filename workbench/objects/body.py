"""An object as a PyBullet body: loaded from its URDF with the catalog's contact parameters, and posed by its own
frame (geometric centre, x = pinch axis) rather than by its centre of mass (`objects_ycb/README.md`, Frames).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from workbench.core.errors import ConfigError, SimulationError
from workbench.objects.spec import ObjectSpec


def load_object(
    client_id: int,
    spec: ObjectSpec,
    *,
    position_m: Sequence[float] = (0.0, 0.0, 0.0),
    orientation_xyzw: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
    fixed_base: bool = False,
) -> int:
    """Load an object's URDF into a PyBullet client and apply the catalog's contact parameters.

    The URDF is loaded with its own inertia (`URDF_USE_INERTIA_FROM_FILE`, otherwise Bullet would guess it from
    the collision shapes) and true cylinders (`URDF_USE_IMPLICIT_CYLINDER`, otherwise a cylinder becomes a
    faceted hull 1 mm too wide). Friction, contact stiffness and damping are then set from `spec` on every link,
    so the catalog, not the URDF text, is authoritative. Sleeping is disabled: a resting object must still
    answer slow finger motion.

    Args:
        client_id: PyBullet physics client id.
        spec: the object.
        position_m: base (geometric centre) position in the world (3,), m.
        orientation_xyzw: base orientation quaternion (4,), PyBullet's x, y, z, w order.
        fixed_base: load with a fixed base (for inspection; trials use a free object).

    Returns:
        The PyBullet body id.

    Raises:
        SimulationError: PyBullet could not load the URDF, or the URDF's mass is not the catalog's (stale files).

    Note:
        `getBasePositionAndOrientation` / `resetBasePositionAndOrientation` then read and write the centre of
        mass and principal axes, not the object frame; use `object_pose` / `set_object_pose` for the latter.
    """
    from workbench.core.bullet import pybullet as p

    position = [float(v) for v in position_m]
    orientation = [float(v) for v in orientation_xyzw]
    if len(position) != 3 or len(orientation) != 4:
        raise ConfigError.out_of_range("position_m/orientation_xyzw", (position_m, orientation_xyzw),
                                       "3 position values (m) and a 4-value quaternion (x, y, z, w)")
    flags = p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER
    try:
        body = p.loadURDF(str(spec.urdf_path), basePosition=position, baseOrientation=orientation,
                          useFixedBase=fixed_base, flags=flags, physicsClientId=client_id)
    except p.error as exc:
        raise SimulationError(f"cannot load object {spec.key!r} from {spec.urdf_path}: {exc}") from None
    urdf_mass = p.getDynamicsInfo(body, -1, physicsClientId=client_id)[0]
    if not fixed_base and not math.isclose(urdf_mass, spec.mass_kg, rel_tol=1e-6):  # a fixed base reports 0 kg
        p.removeBody(body, physicsClientId=client_id)
        raise SimulationError(
            f"object {spec.key!r}: {spec.urdf_path.name} has mass {urdf_mass:g} kg but the catalog says "
            f"{spec.mass_kg:g} kg; regenerate the object set with `python objects_ycb/generate.py`")
    for link in range(-1, p.getNumJoints(body, physicsClientId=client_id)):
        p.changeDynamics(
            body, link,
            lateralFriction=spec.friction,
            spinningFriction=spec.spinning_friction,
            rollingFriction=spec.rolling_friction,
            contactStiffness=spec.contact_stiffness_n_per_m,
            contactDamping=spec.contact_damping_n_s_per_m,
            activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=client_id,
        )
    return body


def object_pose(client_id: int, body_id: int) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """The pose of an object's own frame (geometric centre, x = pinch axis) in the world.

    PyBullet's `getBasePositionAndOrientation` reports the inertial frame: the centre of mass, with axes along
    the principal axes of inertia. Those differ from the object frame for the pear, the cup and the rubber duck
    (whose principal axes are also rotated); this undoes the local inertial transform.

    Args:
        client_id: PyBullet physics client id.
        body_id: a body loaded by `load_object`.

    Returns:
        (position_m (3,), orientation_xyzw (4,)) of the object frame in the world.
    """
    from workbench.core.bullet import pybullet as p

    com_pos, com_orn = p.getBasePositionAndOrientation(body_id, physicsClientId=client_id)
    info = p.getDynamicsInfo(body_id, -1, physicsClientId=client_id)
    inv_pos, inv_orn = p.invertTransform(info[3], info[4])
    pos, orn = p.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)
    return tuple(pos), tuple(orn)


def set_object_pose(
    client_id: int,
    body_id: int,
    *,
    position_m: Sequence[float],
    orientation_xyzw: Sequence[float],
) -> None:
    """Teleport an object so that its own frame (not its centre of mass) is at the given world pose.

    `resetBasePositionAndOrientation` places the inertial frame; this applies the local inertial transform
    first, so it is the inverse of `object_pose`. Velocities are left unchanged.

    Args:
        client_id: PyBullet physics client id.
        body_id: a body loaded by `load_object`.
        position_m: object-frame origin in the world (3,), m.
        orientation_xyzw: object-frame orientation (4,), x, y, z, w.
    """
    from workbench.core.bullet import pybullet as p

    info = p.getDynamicsInfo(body_id, -1, physicsClientId=client_id)
    pos, orn = p.multiplyTransforms([float(v) for v in position_m], [float(v) for v in orientation_xyzw],
                                    info[3], info[4])
    p.resetBasePositionAndOrientation(body_id, pos, orn, physicsClientId=client_id)
