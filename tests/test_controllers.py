"""Controllers in isolation: PID step response and anti-windup, the set-point split, GMR, alpha_o."""

import math

import numpy as np
import pytest

from workbench.protocol.controllers import PID, PIDConfig, GripController, min_jerk, object_position_rad, split_setpoints
from workbench.core.errors import ConfigError
from workbench.protocol.stable_grasp import StableGraspModel


def test_pid_step_response_of_a_first_order_plant():
    # plant: y' = (u - y) / tau; PI with kp=2, ki=4 settles a unit step without steady error
    pid = PID(PIDConfig(kp=2.0, ki=4.0, output_min=-10, output_max=10))
    y, dt, tau = 0.0, 0.01, 0.2
    trace = []
    for _ in range(400):
        u = pid.step(1.0, y, dt)
        y += dt * (u - y) / tau
        trace.append(y)
    assert trace[-1] == pytest.approx(1.0, abs=1e-3)
    assert max(trace) < 1.15  # overshoot below 15 %
    assert next(i for i, v in enumerate(trace) if v > 0.9) * dt < 1.0  # 90 % within 1 s


def test_pid_anti_windup_freezes_the_integrator_in_saturation():
    pid = PID(PIDConfig(kp=1.0, ki=10.0, output_min=-1, output_max=1))
    for _ in range(100):
        assert pid.step(5.0, 0.0, 0.01) == 1.0
    assert pid.integral * 10.0 <= 1.0 + 1e-9  # no wind-up beyond what saturates the output
    # leaving saturation is immediate once the error reverses
    assert pid.step(-5.0, 0.0, 0.01) < 0


def test_pid_rejects_bad_settings():
    with pytest.raises(ConfigError, match="kp"):
        PIDConfig(kp=-1)
    with pytest.raises(ConfigError, match="output_min"):
        PIDConfig(kp=1, output_min=1, output_max=0)


@pytest.mark.parametrize("g,u", [(3.0, 0.0), (3.0, 1.2), (3.0, -2.0), (2.0, 9.0), (1.0, -9.0)])
def test_split_keeps_the_grip_strength(g, u):
    f_th, f_mid = split_setpoints(g, u, min_force_n=0.3)
    assert (f_th + f_mid) / 2 == pytest.approx(g)
    assert min(f_th, f_mid) >= 0.3 - 1e-12
    if abs(u) / 2 <= g - 0.3:
        assert f_mid - f_th == pytest.approx(u)


def test_grip_controller_moves_force_towards_the_middle_when_alpha_is_too_small():
    ctl = GripController()
    f_th, f_mid = ctl.step(alpha_ref_rad=1.6, alpha_rad=1.5, grip_n=3.0, dt_s=0.02)
    assert f_mid > f_th and (f_th + f_mid) / 2 == pytest.approx(3.0)


def test_gmr_matches_a_hand_computed_two_component_case():
    # two components in (x, y1..y4); only y1 depends on x within a component
    means = np.array([[0.0, 1.0, 0, 0, 0], [1.0, 3.0, 0, 0, 0]])
    cov = np.tile(np.eye(5) * 0.1, (2, 1, 1))
    cov[0, 0, 1] = cov[0, 1, 0] = 0.05  # S_yx = 0.05, S_xx = 0.1 -> slope 0.5
    cov[1, 0, 1] = cov[1, 1, 0] = -0.05  # slope -0.5
    model = StableGraspModel(np.array([0.3, 0.7]), means, cov)
    x = 0.4
    n0 = 0.3 * math.exp(-0.5 * x**2 / 0.1)
    n1 = 0.7 * math.exp(-0.5 * (x - 1) ** 2 / 0.1)
    h0, h1 = n0 / (n0 + n1), n1 / (n0 + n1)
    expected = h0 * (1.0 + 0.5 * x) + h1 * (3.0 - 0.5 * (x - 1.0))
    y = model.regress(np.array([x]))[0]
    assert y[0] == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(y[1:], 0.0, atol=1e-15)


def test_gmm_fit_recovers_a_linear_relation_and_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    d = rng.uniform(0.03, 0.075, 60)
    data = np.column_stack([d, 1.4 + 2 * d, 1.3 - d, 0.5 + d, 0.4 + 0 * d]) + rng.normal(0, 1e-3, (60, 5))
    model = StableGraspModel.fit(data, n_components=2, seed=0)
    pred = model.predict(0.05)
    assert pred.alpha_ref_rad == pytest.approx(1.5, abs=0.01)
    assert pred.theta_np_rad["thumb_opposition"] == pytest.approx(1.25, abs=0.01)
    model.save(tmp_path / "m.json")
    again = StableGraspModel.load(tmp_path / "m.json").predict(0.05)  # the file keeps 12 significant digits
    assert again.alpha_ref_rad == pytest.approx(pred.alpha_ref_rad, rel=1e-9)
    assert again.theta_np_rad == pytest.approx(pred.theta_np_rad, rel=1e-9)


def test_alpha_o_geometry():
    a, b = np.array([-1.0, 0, 0]), np.array([1.0, 0, 0])
    assert object_position_rad(a, b, np.array([-0.1, 1, 0]), np.array([0.1, 1, 0])) == pytest.approx(math.pi / 2)
    # contact midpoint towards the thumb's base (A): alpha grows
    assert object_position_rad(a, b, np.array([-1, 1, 0]), np.array([-1, 1, 0])) == pytest.approx(3 * math.pi / 4)


def test_min_jerk_profile():
    assert min_jerk(0, 2) == 0 and min_jerk(2, 2) == 1 and min_jerk(1, 2) == pytest.approx(0.5)
