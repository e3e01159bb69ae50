"""Every catalog object: loads, sits in a closed thumb-middle pinch for 2 s without exploding, and both
fingertips feel it.

The operator keeps holding the object firmly (a 30 N hand instead of the protocol's loose 3 N one) for the whole
2 s while the grip closes on it, so this checks the model's physical soundness for each object; whether the grip
alone holds it through the protocol is a measured rate (`workbench bench`, the collection's status counts), not
a contract (the thin sponge, pinched across its 72 mm side, slips out of the thumb under a loose hold).
"""

import numpy as np
import pytest

from workbench.objects.catalog import load_catalog
from workbench.sim.env import HandEnv
from workbench.protocol.trial import ProtocolConfig, ScriptedProtocol, TrialConfig

#: Each of the 30 objects held in a closed pinch in PyBullet (seconds each).
pytestmark = pytest.mark.slow

CONFIG = TrialConfig(protocol=ProtocolConfig(stabilize_s=2.0, release_after_s=10.0, operator_grip_n=30.0))


@pytest.mark.parametrize("key", load_catalog().keys)
def test_object_rests_in_a_closed_pinch_and_is_felt_by_both_fingertips(key):
    with HandEnv(CONFIG.env) as env:
        trial = ScriptedProtocol(env, "benchmark", config=CONFIG, stop_after="stabilize")
        trial.run(key, 7)
        s = trial.sense()
        info = env.info()
        pos, orn = info["object_position_m"], info["object_orientation_xyzw"]
        lin = info["object_velocity_m_s"]
        ang = env.world.object_velocity()[1]
        t_contact = trial.phase_end["approach"]
        held_s = env.time_s - t_contact
    assert held_s >= 2.0 - 1e-9
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(orn))
    assert np.linalg.norm(lin) < 0.05 and np.linalg.norm(ang) < 2.0  # at rest: no explosion, no jitter
    assert s["taxels"]["thumb"].sum() > 0 and s["taxels"]["middle"].sum() > 0
    assert s["force"]["thumb"] > 0.5 and s["force"]["middle"] > 0.5  # the grip is on
