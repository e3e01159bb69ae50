"""The operator's presentation search asks fewer and nearer closest-point queries than the step-by-step scan, and
finds what it finds (issue 27, "less outside the solver"): one query answers what the scan asked at several
thresholds (`presentation.within`), the gap queries look no farther than the gaps can be, the touch points come
from the query that found the touch, and `closed_pads` measures only the steps at which the pads can be close
enough. Every reset of the hand stays the scan's own (the physics after the search depends on them).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from workbench.core.bullet import pybullet as p
from workbench.sim import hand_joints, presentation
from workbench.sim.env import EnvConfig, HandEnv
from workbench.sim.hand import Hand
from workbench.sim.presentation import OPEN_POSE, OperatorConfig

#: One object of every collision make-up: a sphere, hulls (one, three, four), a box (rigid, soft), a cylinder, a
#: mesh and a sphere together, the cup's 49 parts.
OBJECTS = ("tennis_ball", "apple", "tomato_soup_can", "pear", "gelatin_box", "sponge", "water_bottle",
           "rubber_duck", "yellow_cup", "plush_toy")
UNINFORMED = OperatorConfig(informed=False)


def _env(informed: bool) -> HandEnv:
    return HandEnv(EnvConfig() if informed else replace(EnvConfig(), operator=UNINFORMED))


def _presentations(keys, seeds, informed: bool) -> list:
    out = []
    with _env(informed) as env:
        for key in keys:
            for seed in seeds:
                _, info = env.reset(object_key=key, seed=seed, observe=False)
                out.append((key, seed, repr(info["presented_pose"]), repr(info["presentation_move_m"]),
                            info["presentation_antipodal"]))
    return out


class _CheckedQueries:
    """Stands in for pybullet in `workbench.sim.presentation`: every closest-point query of one fingertip (or other
    link) is compared with the queries at the thresholds the step-by-step scan asked at (0, the 1 mm clearance,
    PREVIEW_GAP_RANGE_M), each asked on its own at the same state."""

    def __init__(self):
        self.checked = 0
        self.looked_nearer = 0

    def __getattr__(self, name):
        return getattr(p, name)

    def getClosestPoints(self, body_a, body_b, threshold, **kw):  # noqa: N802 (pybullet's name)
        points = p.getClosestPoints(body_a, body_b, threshold, **kw)
        if "linkIndexB" not in kw:
            return points
        for t in (0.0, 0.001, threshold):
            if t <= threshold:
                alone = p.getClosestPoints(body_a, body_b, t, **kw)
                assert presentation.within(points, t) == list(alone), (threshold, t)
                self.checked += 1
        if points and threshold < presentation.PREVIEW_GAP_RANGE_M:
            ranged = p.getClosestPoints(body_a, body_b, presentation.PREVIEW_GAP_RANGE_M, **kw)
            assert min(cp[8] for cp in points) == min(cp[8] for cp in ranged), threshold
            self.looked_nearer += 1
        return points


@pytest.mark.parametrize("informed", [True, False])
def test_one_query_returns_what_the_queries_at_each_nearer_threshold_return(informed, monkeypatch):
    # the search's shortcut rests on this (`within`): Bullet's distance of each pair of shapes does not depend on the
    # threshold, PyBullet keeps those at most the threshold apart. Checked on every query of real searches.
    queries = _CheckedQueries()
    monkeypatch.setattr(presentation, "p", queries)
    keys = OBJECTS if informed else OBJECTS[::2]
    assert len(_presentations(keys, range(2), informed)) == 2 * len(keys)
    # thousands of checks (about 2,000 per presentation), a quarter of them of a query nearer than the range
    assert queries.checked > 1000 * len(keys) and queries.looked_nearer > 200 * len(keys), (queries.checked,
                                                                                            queries.looked_nearer)


@pytest.mark.parametrize("informed", [True, False])
def test_the_search_finds_what_the_step_by_step_scan_with_a_query_per_threshold_finds(informed, monkeypatch):
    fast = _presentations(OBJECTS, range(2), informed)
    # the scan: every grid angle (no angle stepped over), its touch and its gap each asked on its own (a look of 0
    # finds no point where there is no touch, so every gap is measured within the full range)
    monkeypatch.setattr(Hand, "fingertip_reach_m", lambda self, finger: math.inf)
    monkeypatch.setattr(presentation, "PREVIEW_FINE_LOOK_M", 0.0)
    monkeypatch.setattr(presentation, "PREVIEW_COARSE_LOOK_M", 0.0)
    assert _presentations(OBJECTS, range(2), informed) == fast


def _closed_pads_step_by_step(hand: Hand, width_m: float):
    """`presentation.closed_pads` as it measured every step."""
    pose = dict(OPEN_POSE)
    for i in range(400):
        thumb, middle = presentation.pad_points(hand)
        if np.linalg.norm(middle - thumb) <= width_m:
            break
        for m in ("thumb_proximal", "middle_proximal"):
            pose[m] = min(hand.motor_limits[m][1], pose[m] + presentation.PREVIEW_STEP_RAD)
        if i == 0:
            hand.reset(pose)
        else:
            for m in ("thumb_proximal", "middle_proximal"):
                hand.reset_motor(m, pose[m])
    hand.reset(OPEN_POSE)
    return thumb, middle


def test_the_closed_pads_are_the_step_by_step_closings_bit_for_bit(monkeypatch):
    resets = []
    original = Hand.reset_motor
    monkeypatch.setattr(Hand, "reset_motor", lambda self, m, q: (resets.append((m, q)), original(self, m, q))[1])
    with HandEnv() as env:
        env.reset(object_key="golf_ball", seed=0, observe=False)
        env.world.remove_object()
        hand = env.world.hand
        # widths the pads reach at once, after a few steps, after many, and never (every step, to the limits)
        for width in (0.1, 0.089, 0.07, 0.05, 0.043, 0.027, 0.01, 0.0):
            got = {}
            for name, closing in (("fast", presentation.closed_pads), ("step", _closed_pads_step_by_step)):
                hand.reset(OPEN_POSE)
                env.world.step(1)  # as HandEnv.reset opens the hand before closing it
                resets.clear()
                pads = closing(hand, width)
                got[name] = (repr(pads), list(resets), repr(hand.joint_positions()))
            assert got["fast"] == got["step"], width
            assert len(got["fast"][1]) > 10 or width > 0.08  # it closed, resetting the hand at every step


def test_the_kinematic_table_is_read_once_and_cannot_be_changed_through_a_hand():
    a, b = hand_joints.joint_origins(), hand_joints.joint_origins()
    assert a is not b and a.keys() == b.keys() and len(a) == 20  # five fingers' four revolute joints
    assert all(a[k][0] is b[k][0] and a[k][1] is b[k][1] for k in a)
    xyz, rot = a["thumb_1"]
    with pytest.raises(ValueError):
        xyz[0] = 1.0
    with pytest.raises(ValueError):
        rot[0, 0] = 1.0
