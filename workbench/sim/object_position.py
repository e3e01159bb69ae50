"""The object position alpha_o (paper, Fig. 2): where the pinched object sits between thumb and middle finger, from
the two contact points and the two fingers' proximal joint axes.

A measurement of the scene: the environment computes it from what the robot senses (`HandEnv.observe`), the
grasp stabilizer's high-level loop controls it (`workbench.protocol.controllers.GripController`).
"""

from __future__ import annotations

import math

import numpy as np


def object_position_rad(a_m: np.ndarray, b_m: np.ndarray, contact_thumb_m: np.ndarray,
                        contact_middle_m: np.ndarray) -> float:
    """The object position alpha_o (paper, Fig. 2), radians in [0, pi].

    C_o is the midpoint of the two contact points, A and B the bases of thumb and middle finger (their proximal
    joint axes), O the midpoint of A and B; alpha_o is the angle between OC_o and OB. It grows as the object moves
    from the middle finger's side towards the thumb's. All points in one frame (world), metres.
    """
    # numpy's arithmetic written out on floats (the same operations in the same order, so the same bits): np.cross
    # costs 20 us on 3-vectors, np.linalg.norm and the dot product several, and this runs at every tick
    (a0, a1, a2), (b0, b1, b2) = _xyz(a_m), _xyz(b_m)
    (t0, t1, t2), (m0, m1, m2) = _xyz(contact_thumb_m), _xyz(contact_middle_m)
    o0, o1, o2 = (a0 + b0) / 2.0, (a1 + b1) / 2.0, (a2 + b2) / 2.0
    x0, x1, x2 = b0 - o0, b1 - o1, b2 - o2  # OB
    y0, y1, y2 = (t0 + m0) / 2.0 - o0, (t1 + m1) / 2.0 - o1, (t2 + m2) / 2.0 - o2  # OC
    c0, c1, c2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    # |OB x OC| and OB . OC summed left to right, as numpy's norm and dot of 3-vectors do
    return math.atan2(math.sqrt(c0 * c0 + c1 * c1 + c2 * c2), x0 * y0 + x1 * y1 + x2 * y2)  # the C library's atan2


def _xyz(v) -> list[float]:
    return np.asarray(v, dtype=float).tolist()
