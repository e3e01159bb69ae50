"""The hand model against the reference kinematics, its couplings, motor model and encoders."""

import csv
import math
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p
import pytest

from workbench import paths
from workbench.errors import ConfigError
from workbench.features import ENCODER_CHANNELS
from workbench.hand import COUPLING, MOTORS, VOLTAGE_MOTORS, HandConfig, MotorModelConfig
from workbench.world import World

REFERENCE = paths.ROOT.parent / "shared" / "reference" / "icub_hand_v2_joints.csv"


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def test_urdf_copy_of_reference_is_identical():
    if not REFERENCE.exists():
        pytest.skip("shared/reference not beside the checkout")
    assert (paths.URDF_DIR / "icub_hand_v2_joints.csv").read_text() == REFERENCE.read_text()


def test_urdf_segment_lengths_axes_and_limits_match_reference_table():
    ref = {r["joint"]: r for r in _rows(paths.URDF_DIR / "icub_hand_v2_joints.csv") if r["type"] == "revolute"}
    urdf = ET.parse(paths.HAND_URDF).getroot()
    joints = {j.get("name"): j for j in urdf.findall("joint")}
    assert set(ref) == {n for n, j in joints.items() if j.get("type") == "revolute"}
    for name, r in ref.items():
        j = joints[name]
        xyz = [float(v) for v in j.find("origin").get("xyz").split()]
        rpy = [float(v) for v in j.find("origin").get("rpy").split()]
        np.testing.assert_allclose(xyz, [float(r["x"]), float(r["y"]), float(r["z"])], atol=1e-6)
        np.testing.assert_allclose(rpy, [float(r["roll"]), float(r["pitch"]), float(r["yaw"])], atol=1e-5)
        np.testing.assert_allclose([float(v) for v in j.find("axis").get("xyz").split()],
                                   [float(r["axis_x"]), float(r["axis_y"]), float(r["axis_z"])])
        lim = j.find("limit")
        assert float(lim.get("lower")) == pytest.approx(float(r["lower"]), abs=1e-5)
        assert float(lim.get("upper")) == pytest.approx(float(r["upper"]), abs=1e-5)


def test_generator_reproduces_committed_urdf(tmp_path):
    import subprocess
    import sys
    out = tmp_path / "hand.urdf"
    subprocess.run([sys.executable, str(paths.URDF_DIR / "generate_hand.py"), "--out", str(out)], check=True,
                   capture_output=True)
    assert out.read_text() == paths.HAND_URDF.read_text()


def test_hand_mass_is_plausible():
    with World() as w:
        total = sum(p.getDynamicsInfo(w.hand.body, j, physicsClientId=w.client)[0]
                    for j in range(-1, p.getNumJoints(w.hand.body, physicsClientId=w.client)))
    assert 0.15 < total < 0.4  # the iCub v2 hand weighs about 0.2-0.3 kg


def test_couplings_drive_the_real_joints():
    with World() as w:
        h = w.hand
        h.reset({"thumb_distal": 1.0, "ring_little": 1.5, "adduction": 0.2})
        q = h.joint_positions()
        assert q["thumb_2"] == pytest.approx(0.5) and q["thumb_3"] == pytest.approx(0.5)
        for f in ("ring", "little"):
            for k in (1, 2, 3):
                assert q[f"{f}_{k}"] == pytest.approx(0.5)
        assert q["index_0"] == pytest.approx(-0.2) and q["ring_0"] == pytest.approx(0.2)
        assert set(MOTORS) == set(COUPLING) and len(MOTORS) == 9


def test_position_motor_holds_coupled_joints_at_half_angle():
    with World() as w:
        h = w.hand
        h.reset({"middle_distal": 0.2})
        h.set_position("middle_distal", 0.8)
        w.step(250)
        q = h.joint_positions()
        assert q["middle_2"] == pytest.approx(0.4, abs=0.02) and q["middle_3"] == pytest.approx(0.4, abs=0.02)


def test_voltage_motor_reaches_the_motor_models_free_speed():
    with World() as w:
        h = w.hand
        h.reset({"middle_proximal": 0.2})
        h.set_voltage("middle_proximal", 0.1)
        w.step(50)
        q0 = h.joint_positions()["middle_1"]
        w.step(50)
        speed = (h.joint_positions()["middle_1"] - q0) / (50 * w.config.physics.time_step_s)
        # free speed at duty 0.1 is 0.1 * no-load speed, less the small gravity and damping loads
        assert speed == pytest.approx(0.1 * MotorModelConfig().no_load_speed_rad_s, rel=0.15)


def test_encoders_are_15_channels_in_degrees():
    with World() as w:
        w.hand.reset({"index_proximal": math.radians(30)})
        enc = dict(zip(ENCODER_CHANNELS, w.hand.encoders_deg()))
    assert len(enc) == 15 and enc["index_1"] == pytest.approx(30.0)


def test_bad_motor_commands_and_settings_are_refused():
    with World() as w:
        with pytest.raises(ConfigError, match="takes no voltage command"):
            w.hand.set_voltage("thumb_distal", 0.1)
        with pytest.raises(ConfigError, match="not position-controlled"):
            w.hand.set_position("thumb_proximal", 0.1)
    with pytest.raises(ConfigError, match="stall_torque_n_m"):
        MotorModelConfig(stall_torque_n_m=0)
    with pytest.raises(ConfigError, match="position_gain"):
        HandConfig(position_gain=2.0)
    assert set(VOLTAGE_MOTORS) == {"thumb_proximal", "index_proximal", "middle_proximal"}
