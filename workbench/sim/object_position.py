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
    o = (np.asarray(a_m) + np.asarray(b_m)) / 2.0
    c = (np.asarray(contact_thumb_m) + np.asarray(contact_middle_m)) / 2.0
    ob, oc = np.asarray(b_m) - o, c - o
    (x0, x1, x2), (y0, y1, y2) = ob.tolist(), oc.tolist()
    # np.cross's own arithmetic, written out: np.cross costs 20 us on 3-vectors, and this runs at every tick
    cross = np.array([x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0])
    return math.atan2(float(np.linalg.norm(cross)), float(ob @ oc))  # the C library's: CPU-independent (libm.py)
