"""The elastic couplings' figures: a blocked phalanx and its coupled neighbours, as tests/test_hand.py sets them up.

    python docs/scripts/coupling_figures.py

1. A fixed 6 mm box where the index's middle phalanx would be at 1.4 rad; the index distal motor commanded to
   1.6 rad (0.8 rad per joint through its q/2 tendons), 1 s of physics: the middle joint's angle, the distal
   joint's angle and the blocked joint's tendon load.
2. The same box in the ring's proximal phalanx's path; the ring+little motor commanded to 2.4 rad (0.8 rad per
   joint through its q/3 tendons), 1 s: the 6 encoder channels of ring and little (noise-free).
Ideal sensors (exact encoders), so the figures are the mechanism's, not the noise's.
"""

from __future__ import annotations

import math

from workbench.core.bullet import pybullet as p
from workbench.protocol.features import ENCODER_CHANNELS
from workbench.sim.world import World, WorldConfig


def _fixed_box(w: World, position_m, half_m: float = 0.003) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[half_m] * 3, physicsClientId=w.client)
    return p.createMultiBody(0, col, basePosition=list(position_m), physicsClientId=w.client)


def _swept_com(w: World, joint: str, q_rad: float):
    """World position of the joint's link's centre of mass with that joint at q_rad, every other at 0."""
    hand = w.hand
    hand.reset({})
    p.resetJointState(hand.body, hand.joint_index[joint], q_rad, physicsClientId=w.client)
    s = p.getLinkState(hand.body, hand.joint_index[joint], computeForwardKinematics=True, physicsClientId=w.client)
    hand.reset({})
    return s[0]


def main() -> int:
    with World(WorldConfig(ideal_sensors=True)) as w:
        h = w.hand
        _fixed_box(w, _swept_com(w, "index_2", 1.4))
        h.set_position("index_distal", 1.6)
        w.step(500)
        q = h.joint_positions()
        k = h.config.tendon.stiffness_n_m_per_rad
        print(f"index distal motor at 1.6 rad, the middle phalanx blocked: index_2 {q['index_2']:.3f} rad, "
              f"index_3 {q['index_3']:.3f} rad (its share 0.800); the blocked joint's tendon load "
              f"{k * (0.8 - q['index_2']):.3f} N m ({k:g} N m/rad x its lag)")
    with World(WorldConfig(ideal_sensors=True)) as w:
        h = w.hand
        _fixed_box(w, _swept_com(w, "ring_1", 1.0))
        h.set_position("ring_little", 2.4)
        w.step(500)
        enc = dict(zip(ENCODER_CHANNELS, h.encoders_deg()))
        print(f"ring+little motor at 2.4 rad (share {math.degrees(0.8):.1f} deg per joint), the ring's proximal "
              f"phalanx blocked: " + ", ".join(f"{c} {enc[c]:.1f}" for c in ENCODER_CHANNELS
                                                if c.startswith(("ring", "little"))) + " deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
