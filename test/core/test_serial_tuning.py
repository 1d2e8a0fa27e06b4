"""The serial arm's gain sweep: the joints' design inertia from the mass matrix, the step test
against the closed form of a critically damped joint, and `toc-ros tune-gains --robot`."""

import json
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from toc_ros.cli.main import main
from toc_ros.core.model.model import load_model
from toc_ros.core.model.serial_model import build_serial_model
from toc_ros.core.robot_config import JointPathConfig
from toc_ros.core.studies import serial_tuning


@pytest.fixture(scope="module")
def ur5():
    return load_model(robot="ur5")


def first_joints(model, n: int):
    """The model of the arm's first n joints (the rest locked at 0), its config cut to n joints."""
    cfg = model.config
    cut = lambda section, keys: replace(section, **{k: tuple(getattr(section, k))[:n] for k in keys  # noqa: E731
                                                    if getattr(section, k) is not None})
    arm = replace(cfg.arm, joint_names=tuple(cfg.arm.joint_names)[:n])
    path = JointPathConfig(waypoints=tuple(tuple(w)[:n] for w in cfg.path.waypoints))
    limits = cut(cfg.limits, ("torque_max", "torque_min", "velocity_max", "acceleration_max"))
    plant = cut(cfg.plant, ("gear_ratio", "rotor_inertia", "viscous", "coulomb", "torque_limit"))
    controller = cut(cfg.controller, ("torque_kp", "torque_kv", "torque_limit"))
    friction = None if cfg.friction is None else replace(cfg.friction, motors=cfg.friction.motors[:n])
    return build_serial_model(replace(cfg, arm=arm, path=path, limits=limits, plant=plant,
                                      controller=controller, friction=friction))


def test_design_inertia_is_the_heaviest_diagonal_along_the_path_plus_the_rotor(ur5):
    q = ur5.path.joint(np.linspace(0.0, ur5.path.length, 201))
    m, d = ur5.arm.model, ur5.arm.model.createData()
    heaviest = np.max([np.diag(pin.crba(m, d, row)) for row in q], axis=0)  # (the diagonal is filled)
    p = ur5.config.plant
    expected = heaviest + np.array(p.gear_ratio) ** 2 * np.array(p.rotor_inertia)
    np.testing.assert_allclose(serial_tuning.joint_inertia(ur5), expected, rtol=1e-12)
    # the packaged gains are J ω² and 2 J ω at ω = 30 rad/s, rounded to two or three digits
    np.testing.assert_allclose(ur5.config.controller.torque_kp, 900.0 * expected, rtol=0.02)
    np.testing.assert_allclose(ur5.config.controller.torque_kv, 60.0 * expected, rtol=0.02)


def test_step_of_a_critically_damped_joint_settles_as_the_closed_form(ur5):
    """The base joint alone (the rest locked): its axis is vertical, so J is constant and gravity
    does no work; J θ̈ = K_p e + K_v ė at ζ = 1 steps as 1 − (1 + ω t) e^(−ω t): no overshoot,
    within 2 % from ω t = 5.83 on. The 1 kHz loop, its derivative filter (0.5 ms) and the
    encoder's counts change that by a few per cent."""
    model = first_joints(ur5, 1)
    omega = 30.0
    J = serial_tuning.joint_inertia(model)
    m = serial_tuning.with_gains(model, J * omega**2, 2.0 * J * omega)
    step = serial_tuning.step_test(m, "ideal")
    assert step["overshoot"][0] < 0.005
    assert step["settling_time_s"] == pytest.approx(5.834 / omega, rel=0.05)
    assert step["rest_torque_rms_nm"][0] < 1e-3 * model.config.plant.torque_limit[0]


def test_tune_gains_for_a_serial_arm(capsys):
    assert main(["tune-gains", "--robot", "ur5", "--omegas", "30,400", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    low, high = out["rows"]
    assert out["joints"][0] == "shoulder_pan_joint" and out["plant"] == "friction"
    assert low["well_damped"] and not high["well_damped"]  # 400 rad/s: the sampled loop rings
    assert min(high["pole_damping"]) < min(low["pole_damping"])
    assert out["selected_omega_rad_s"] == 30.0
    # the PD alone tracks better with the bandwidth
    assert high["pd_mean_tracking_error_rad"] < low["pd_mean_tracking_error_rad"]
    for extra, reason in ((["--seed", "3"], "--seed: the five-bar's plant drift"),
                          (["--plant", "full"],
                           "--plant: expected one of ideal, friction for the geared drive, got 'full'")):
        assert main(["tune-gains", "--robot", "ur5", *extra]) != 0
        assert reason in capsys.readouterr().err
