"""The contact model of every object, built-in (`workbench.objects.ycb.generate`) or from a mesh
(`workbench.objects.mesh`): stiffness from the softness class, damping, spinning and rolling friction derived from
it (objects_ycb/README.md, "Softness model").
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable

from workbench.objects.spec import ObjectSpec

__all__ = ["DAMPING_RATIO", "FINGERTIP_RADIUS_M", "FINGERTIP_STIFFNESS_N_PER_M", "NOMINAL_GRIP_FORCE_N",
           "RIGID_STIFFNESS_N_PER_M", "ROLLING_HYSTERESIS", "class_defaults", "contact_parameters"]

#: Contact stiffness given to objects the reference calls "rigid": much stiffer than the fingertip, so that
#: in Bullet's series combination 1/k = 1/k_object + 1/k_fingertip the fingertip dominates.
RIGID_STIFFNESS_N_PER_M = 2.0e5
#: Nominal fingertip contact stiffness (set on the hand by the hand model, about 8000 N/m). Used only to size
#: the object's damping and contact patch for the spring the object actually sits on in the hand.
FINGERTIP_STIFFNESS_N_PER_M = 8000.0
#: Damping ratio of the object's mass on that spring: d = 2 * zeta * sqrt(k_series * m).
DAMPING_RATIO = 1.0
#: Nominal grip force and fingertip radius for the contact-patch estimate a = sqrt(R * F / k) (Hertz-like).
NOMINAL_GRIP_FORCE_N = 1.0
FINGERTIP_RADIUS_M = 0.007
#: Hysteresis loss fraction per softness class for the rolling lever arm e = (3/16) * alpha * a (Tabor).
ROLLING_HYSTERESIS = {"hard": 0.1, "compliant": 0.3, "soft": 0.5}


def class_defaults(softness: str, builtin: Iterable[ObjectSpec]) -> dict[str, float]:
    """Stiffness and friction of a softness class, from the built-in objects: 2e5 N/m for hard objects (the
    built-in rule), else the median stiffness of the built-in objects of that class; friction the class median.

    Args:
        softness: the class.
        builtin: the built-in catalog's objects (`workbench.objects.catalog.load_catalog()`).

    Returns:
        {"contact_stiffness_n_per_m": N/m, "friction": coefficient}.
    """
    builtin = [s for s in builtin if s.softness == softness]
    k = RIGID_STIFFNESS_N_PER_M if softness == "hard" else statistics.median(s.contact_stiffness_n_per_m
                                                                              for s in builtin)
    return {"contact_stiffness_n_per_m": float(k), "friction": float(statistics.median(s.friction for s in builtin))}


def contact_parameters(softness: str, mass_kg: float, stiffness_n_per_m: float) -> dict[str, float]:
    """Contact stiffness, damping, spinning and rolling friction of an object of this softness class, mass (kg)
    and stiffness (N/m); the built-in catalog and mesh objects both use it.

    Returns:
        "contact_stiffness_n_per_m" (N/m), "contact_damping_n_s_per_m" (N s/m), "spinning_friction" (m) and
        "rolling_friction" (m), each rounded as the catalog lists it.
    """
    k = stiffness_n_per_m
    k_series = 1.0 / (1.0 / k + 1.0 / FINGERTIP_STIFFNESS_N_PER_M)
    patch = min(math.sqrt(FINGERTIP_RADIUS_M * NOMINAL_GRIP_FORCE_N / k), FINGERTIP_RADIUS_M)
    return {
        "contact_stiffness_n_per_m": float(f"{k:.6g}"),
        "contact_damping_n_s_per_m": float(f"{2.0 * DAMPING_RATIO * math.sqrt(k_series * mass_kg):.4g}"),
        "spinning_friction": float(f"{3.0 * math.pi / 16.0 * patch:.3g}"),
        "rolling_friction": float(f"{3.0 / 16.0 * ROLLING_HYSTERESIS[softness] * patch:.3g}"),
    }
