"""The PD controller and the preshaper for n joints, and the UR5's offline closed loop."""

from dataclasses import replace

import numpy as np
import pytest

from toc_ros.cli.main import main
from toc_ros.core.config import PreshaperConfig
from toc_ros.core.control.controller import PDController, PDGains
from toc_ros.core.control.preshaper import DriverGains, Preshaper
from toc_ros.core.errors import ConfigError, InputError
from toc_ros.core.model.model import load_model
from toc_ros.core.sim.metrics import joint_metrics
from toc_ros.core.sim.result import RunResult
from toc_ros.core.sim.serial_runner import simulate_serial
from toc_ros.core.trajectory import Trajectory

T = 1e-3
INERTIA = np.array([0.5, 1.0, 2.0])  # kg m², three decoupled joints
GAINS = PDGains([200.0, 400.0, 900.0], [10.0, 20.0, 60.0], [np.inf] * 3, 0.0005)
NAMES = ("a", "b", "c")


def double_integrators(torque):
    """Exact samples of J θ̈ = u from rest at 0, u held over each period (zero-order hold)."""
    theta, omega = [np.zeros(3)], [np.zeros(3)]
    for u in torque[:-1]:
        theta.append(theta[-1] + T * omega[-1] + 0.5 * T ** 2 * u / INERTIA)
        omega.append(omega[-1] + T * u / INERTIA)
    return np.array(theta), np.array(omega)


def toy_trajectory():
    """Torques held over blocks of 37 samples, random levels, zero at the end."""
    rng = np.random.default_rng(11)
    levels = rng.uniform(-5.0, 5.0, (10, 3))
    torque = np.vstack([np.repeat(levels, 37, axis=0), np.zeros((1, 3))])
    theta, omega = double_integrators(torque)
    t = T * np.arange(len(torque))
    return Trajectory(t, theta, omega, torque / INERTIA, torque, joint_names=NAMES)


def run_toy(y):
    """The discrete PD on the exact double integrators, from rest at y's nominal start."""
    pd = PDController(GAINS, T, "torque")
    pd.reset()
    theta, omega, commands = np.zeros(3), np.zeros(3), []
    out = [theta]
    for yk in y:
        u = pd.update(yk, theta)
        commands.append(u)
        theta, omega = theta + T * omega + 0.5 * T ** 2 * u / INERTIA, omega + T * u / INERTIA
        out.append(theta)
    return np.array(out[:-1]), np.array(commands)


def test_inverted_pd_reproduces_the_torques_of_three_decoupled_joints():
    traj = toy_trajectory()
    cfg = PreshaperConfig(friction_compensation=False, feedforward=False, invert_controller=True,
                          torque_hold="sample")
    ref = Preshaper(cfg, None, GAINS, T, None, "torque").shape(traj)
    theta, commands = run_toy(ref.y)
    # the PD's output is the nominal torque and the joints follow the nominal samples, to rounding
    np.testing.assert_allclose(commands, traj.torque, rtol=0, atol=1e-9 * np.abs(traj.torque).max())
    np.testing.assert_allclose(theta, traj.theta, rtol=0, atol=1e-12 * np.abs(traj.theta).max() + 1e-15)
    # plain PD on the same motion lags by about u / K_p
    theta_pd, _ = run_toy(traj.theta)
    assert np.abs(theta_pd - traj.theta).max() > 1e3 * np.abs(theta - traj.theta).max()


def test_velocity_mode_preshaper_for_three_joints():
    driver = DriverGains([0.5, 1.0, 2.0], 1.0, [2.0, 2.0, 2.0])
    assert driver.velocity_feedback_gain.tolist() == [1.0, 1.0, 1.0]
    cfg = PreshaperConfig(friction_compensation=False, feedforward=True, invert_controller=False,
                          velocity_estimate="nominal")
    p = Preshaper(cfg, driver, GAINS, T, None, "velocity")
    theta, omega, torque = np.zeros((4, 3)), np.ones((4, 3)), np.tile([1.0, 2.0, 4.0], (4, 1))
    _, v = p.positions_for(theta, omega, torque)
    # eq. 15: v = K_fv ω + T_d / (K_va K_t)
    np.testing.assert_allclose(v, 1.0 + torque / np.array([1.0, 2.0, 4.0]), rtol=1e-15)


def test_gains_for_n_joints_name_the_field():
    with pytest.raises(ConfigError, match="gains.kv: expected 3 non-negative numbers"):
        PDGains([1.0, 2.0, 3.0], [0.0, 0.0], [1.0, 1.0, 1.0])
    with pytest.raises(ConfigError, match="driver gains.torque_constant: expected 3 numbers"):
        DriverGains([1.0, 1.0, 1.0], 1.0, [1.0, 1.0])
    pd = PDController(GAINS, T, "torque")
    with pytest.raises(InputError, match="expected 3 positions each"):
        pd.update([0.0, 0.0], [0.0, 0.0])


def test_joint_metrics_against_a_known_offset():
    traj = toy_trajectory()
    n = len(traj.t) + 100  # a settle tail at the end point
    t = T * np.arange(n)
    theta = np.vstack([traj.theta, np.repeat(traj.theta[-1:], 100, axis=0)]) + [0.003, -0.004, 0.0]
    z = np.zeros((n - 1, 3))
    run = RunResult(t, theta, theta * 0, theta, theta * 0, theta, None, z, z, z.astype(bool), traj.duration)
    m = joint_metrics(traj, run)
    np.testing.assert_allclose(m["mean_joint_error_rad"], [0.003, 0.004, 0.0], atol=1e-15)
    assert m["mean_tracking_error_rad"] == pytest.approx(0.005, rel=1e-12)  # a 3-4-5 triangle
    assert m["final_tracking_error_rad"] == pytest.approx(0.005, rel=1e-12)


RUNS = {}


def runs(robot):
    """The robot's model, its pd run and its preshape-friction run of the same plan (once)."""
    if robot not in RUNS:
        model = load_model(robot=robot)
        pd = simulate_serial(model, "pd")
        RUNS[robot] = model, pd, simulate_serial(model, "preshape-friction", trajectory=pd.trajectory)
    return RUNS[robot]


@pytest.fixture(scope="module")
def ur5_runs():
    return runs("ur5")


@pytest.mark.parametrize("robot, joints", [("ur5", 6), ("panda", 7)])
def test_preshaped_loop_tracks_the_plan(robot, joints):
    model, pd, pre = runs(robot)
    m_pd, m_pre = pd.meta["joint_metrics"], pre.meta["joint_metrics"]
    assert pd.run.theta.shape[1] == joints and pre.reference.meta["samples_beyond_limit"] == 0
    # plain PD needs an error of about T_d / K_p to produce the torque: the estimate from the
    # nominal drive torques, over the motion
    kp = np.array(model.config.controller.torque_kp)
    motion = pre.reference.t <= pre.reference.motion_time
    estimate = np.linalg.norm(pre.reference.T_d[motion] / kp, axis=1).mean()
    assert 0.5 * estimate < m_pd["mean_tracking_error_rad"] < 2.0 * estimate
    # preshaped with the friction model, the PD's output is the drives' nominal torque: left over
    # are the encoder's 5e-7 rad steps, the smooth Coulomb friction near zero speed and the
    # torque held between samples; at least 100 x better than plain PD
    assert m_pre["mean_tracking_error_rad"] < 1e-4
    assert m_pd["mean_tracking_error_rad"] > 100 * m_pre["mean_tracking_error_rad"]
    # at rest after the motion the preshaped reference holds the arm against gravity; plain PD
    # sags until K_p e + K_v ė balances g(θ_end) less what the Coulomb friction holds (|f| <= F_c)
    assert m_pre["final_tracking_error_rad"] < 1e-4
    end = pd.trajectory.theta[-1]
    g_end = model.arm.gravity_torque(end)[0]
    sag, speed = end - pd.run.theta[-1], pd.run.theta_dot[-1]
    held = kp * sag - np.array(model.config.controller.torque_kv) * speed - g_end
    assert np.all(np.abs(held) <= np.array(model.config.plant.coulomb) + 1e-3)
    assert np.linalg.norm(sag) > 0.5 * np.linalg.norm(g_end / kp)


def test_serial_simulate_needs_its_sections_and_takes_its_modes(ur5_runs):
    model = ur5_runs[0]
    with pytest.raises(ConfigError, match="plant: the serial-arm config has no plant section"):
        simulate_serial(replace(model, config=replace(model.config, plant=None)), "pd")
    with pytest.raises(ConfigError, match="mode: expected one of pd, preshape, preshape-friction"):
        simulate_serial(model, "trapezoid")


def test_simulate_cli_runs_a_serial_arm(capsys):
    import json

    assert main(["simulate", "--robot", "ur5", "--mode", "pd", "--settle", "0.05", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["joints"][0] == "shoulder_pan_joint" and len(out["mean_joint_error_rad"]) == 6
    assert out["mode"] == "pd" and out["plant"] == "friction" and out["mean_tracking_error_rad"] > 1e-3
    assert main(["simulate", "--robot", "ur5", "--csv", "x.csv"]) == 2
    err = capsys.readouterr().err
    assert "--csv: the five-bar's options" in err and len(err.strip().splitlines()) == 1


def test_bench_loop_of_a_serial_arm_times_its_levels_beside_the_five_bar(capsys, ur5_runs):
    import json

    assert main(["bench", "loop", "--robot", "ur5", "--repeats", "1", "--json"]) == 0
    rows = {r["level"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    assert set(rows) == {"ideal", "friction", "five-bar full"}
    assert rows["friction"]["joints"] == 6 and rows["five-bar full"]["joints"] == 2
    # one tick per sample of the plan (its duration / T + 1 samples, no settling)
    duration = ur5_runs[1].trajectory.duration
    assert rows["friction"]["simulated_time_s"] == pytest.approx(duration + T, abs=1e-9)
    assert rows["friction"]["plant_realtime_factor"] > 0
    assert rows["five-bar full"]["plant_realtime_factor"] is None
