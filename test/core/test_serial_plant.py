"""The serial arm's plant: the rigid body's physics against Pinocchio and closed forms, the geared
servo (reflected inertia, friction, torque limit), the encoders and the input checks."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from toc_ros.core.errors import ConfigError, InputError
from toc_ros.core.model.model import load_model
from toc_ros.core.model.serial_arm import SerialArm
from toc_ros.core.plant.serial_plant import SerialPlant

T = 1e-3


@pytest.fixture(scope="module")
def ur5():
    return load_model(robot="ur5")


def pose(model, k=2):
    return np.array(model.config.path.waypoints[k], float)


def true_energy(model, plant_cfg, q, v):
    """½ vᵀ (M + diag(N² J_r)) v + potential energy, from the URDF's model without armature."""
    m, d = model.arm.model, model.arm.model.createData()
    mass = pin.crba(m, d, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    reflected = np.array(plant_cfg.gear_ratio) ** 2 * np.array(plant_cfg.rotor_inertia)
    return 0.5 * v @ (mass + np.diag(reflected)) @ v + pin.computePotentialEnergy(m, d, q)


def free_fall(model, step, seconds=1.0):
    """The ideal plant (no friction), zero torque, from a pose moving on every joint."""
    plant = SerialPlant(model.arm, replace(model.config.plant, internal_step=step), T, "ideal")
    plant.reset(pose(model), [0.5, -0.3, 0.4, 0.8, -0.6, 1.0])
    energies = []
    for _ in range(int(round(seconds / T))):
        m = plant.step(np.zeros(6))
        energies.append(true_energy(model, model.config.plant, m.theta, m.theta_dot))
    return plant, np.array(energies)


def test_free_arm_conserves_energy_to_fourth_order(ur5):
    # 1 s of free swinging (the joints travel several rad, 56 J): RK4's energy error is O(h^4),
    # so at the configured 0.5 ms it stays below 1e-9 of the energy and halving h shrinks it
    # about 16 times
    e0 = true_energy(ur5, ur5.config.plant, pose(ur5), np.array([0.5, -0.3, 0.4, 0.8, -0.6, 1.0]))
    h = ur5.config.plant.internal_step
    plant, energies = free_fall(ur5, h)
    fine, fine_energies = free_fall(ur5, h / 2)
    drift, fine_drift = np.abs(energies - e0).max(), np.abs(fine_energies - e0).max()
    assert drift < 1e-9 * e0
    assert drift > 8 * fine_drift  # fourth order: 16 in the limit; 8 leaves room for rounding
    # agreement with the finer step: the global error O(h^4) far below the encoder's 5e-7 rad
    assert np.max(np.abs(plant.q - fine.q)) < 1e-9
    assert np.max(np.abs(plant.v - fine.v)) < 1e-8


def test_energy_balance_under_a_held_torque(ur5):
    # no friction: the energy gained is the drives' work, sum over periods of τ_k · Δθ_k
    plant = SerialPlant.from_model(ur5, "ideal")
    m = plant.reset(pose(ur5))
    rng = np.random.default_rng(3)
    e0, work = true_energy(ur5, ur5.config.plant, m.theta, m.theta_dot), 0.0
    g = ur5.arm.gravity_torque(pose(ur5))[0]
    torques = g + rng.uniform(-10.0, 10.0, (6, 6))  # each held 50 periods
    for k in range(300):
        tau = torques[k // 50]
        before = m.theta
        m = plant.step(tau)
        work += tau @ (m.theta - before)
    e1 = true_energy(ur5, ur5.config.plant, m.theta, m.theta_dot)
    assert abs(work) > 1.0  # the test moves the arm
    assert e1 - e0 == pytest.approx(work, abs=1e-8)
    assert plant.motor_work == pytest.approx(work, rel=1e-12)
    assert plant.mechanical_energy() == pytest.approx(e1, rel=1e-12)  # the rotors counted once


def test_gravity_hold_torque_at_rest_and_the_acceleration_beyond_it(ur5):
    q0 = pose(ur5, 1)
    m_pin = ur5.arm.model
    g = pin.computeGeneralizedGravity(m_pin, m_pin.createData(), q0)
    plant = SerialPlant.from_model(ur5, "ideal")
    plant.reset(q0)
    for _ in range(100):
        m = plant.step(g)
    # held: after 0.1 s, only rounding (an error δ in the hold torque would move it δ t²/(2 J))
    assert np.max(np.abs(m.theta - q0)) < 1e-10 and np.max(np.abs(m.theta_dot)) < 1e-9
    # a torque δ on top accelerates the arm by (M + diag(N² J_r))⁻¹ δ: over 10 ms, Δq = ½ q̈ t²
    delta = np.array([1.0, -2.0, 1.5, 0.5, -0.5, 0.2])
    plant.reset(q0)
    for _ in range(10):
        m = plant.step(g + delta)
    mass = pin.crba(m_pin, m_pin.createData(), q0)
    mass = np.triu(mass) + np.triu(mass, 1).T
    cfg = ur5.config.plant
    mass += np.diag(np.array(cfg.gear_ratio) ** 2 * np.array(cfg.rotor_inertia))
    expected = 0.5 * np.linalg.solve(mass, delta) * 0.01 ** 2
    # the motion changes g by G Δq ~ 50 N m/rad x 1e-4 rad: under 1 % of δ
    np.testing.assert_allclose(m.theta - q0, expected, rtol=1e-2, atol=1e-3 * np.abs(expected).max())


def one_joint(model, level="ideal", **plant):
    arm = SerialArm.from_robot("ur5", joint_names=("shoulder_pan_joint",))  # the rest locked at 0
    cfg = model.config.plant
    lists = {k: getattr(cfg, k)[:1] for k in ("gear_ratio", "rotor_inertia", "viscous", "coulomb",
                                               "torque_limit")}
    return arm, SerialPlant(arm, replace(cfg, **{**lists, **plant}), T, level)


def test_reflected_inertia_of_a_joint_with_the_rest_locked(ur5):
    arm, plant = one_joint(ur5)
    m11 = pin.crba(arm.model, arm.model.createData(), np.zeros(1))[0, 0]
    n, jr = ur5.config.plant.gear_ratio[0], ur5.config.plant.rotor_inertia[0]
    inertia = n ** 2 * jr + m11
    assert n ** 2 * jr > 0.01 * m11  # the rotor's share (4 %) is far above the tolerance below
    plant.reset([0.0])
    for _ in range(200):
        m = plant.step([10.0])
    # the pan axis is vertical: no gravity, constant inertia, q = ½ (τ / J) t² exactly
    assert m.theta[0] == pytest.approx(0.5 * 10.0 / inertia * 0.2 ** 2, rel=1e-9)
    assert m.theta_dot[0] == pytest.approx(10.0 / inertia * 0.2, rel=1e-9)


def test_friction_sets_the_speed(ur5):
    # J v' = τ − F_c tanh(v / v_c) − b v; once v >> v_c (after about a millisecond) tanh = 1 and
    # v(t) = (τ − F_c) / b (1 − exp(−b t / J)); the first millisecond's shortfall of the Coulomb
    # friction adds about v_c, 1e-3 of v, to the speed
    arm, plant = one_joint(ur5, "friction", viscous=(3.0,), coulomb=(4.0,))
    cfg = ur5.config.plant
    inertia = pin.crba(arm.model, arm.model.createData(), np.zeros(1))[0, 0] + \
        cfg.gear_ratio[0] ** 2 * cfg.rotor_inertia[0]
    plant.reset([0.0])
    for _ in range(3000):
        m = plant.step([20.0])
    expected = (20.0 - 4.0) / 3.0 * (1.0 - np.exp(-3.0 * 3.0 / inertia))
    assert m.theta_dot[0] == pytest.approx(expected, rel=1e-3)
    # below the Coulomb level the joint barely creeps: the speed at which tanh balances the torque
    plant.reset([0.0])
    for _ in range(500):
        m = plant.step([2.0])
    vc = ur5.config.plant.coulomb_velocity
    assert m.theta_dot[0] == pytest.approx(np.arctanh(2.0 / 4.0) * vc, rel=1e-2)


def test_torque_limit_clips_and_flags(ur5):
    _, plant = one_joint(ur5)
    plant.reset([0.0])
    limit = ur5.config.plant.torque_limit[0]
    m = plant.step([3 * limit])
    assert m.torque[0] == limit and m.saturated[0] and plant.limited == [1]
    m = plant.step([-0.5 * limit])
    assert m.torque[0] == -0.5 * limit and not m.saturated[0]


def test_encoder_reads_in_steps_of_a_motor_count(ur5):
    plant = SerialPlant.from_model(ur5)
    cfg = ur5.config.plant
    step = 2 * np.pi / (cfg.encoder_counts * np.array(cfg.gear_ratio))
    plant.reset(pose(ur5))
    for _ in range(20):
        m = plant.step(np.zeros(6))
    counts = m.position / step
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.all(np.abs(m.position - m.theta) <= 0.5 * step * (1 + 1e-9))
    assert np.any(m.position != m.theta)


def test_non_finite_command_is_refused_and_the_last_held(ur5):
    _, plant = one_joint(ur5)
    plant.reset([0.0])
    plant.step([5.0])
    m = plant.step([np.nan])
    assert m.refused == 1 and m.torque[0] == 5.0


def test_brakes_hold_the_arm_until_the_first_command_and_then_the_last_is_held(ur5):
    """Under gravity, no command: the braked arm stays exactly where it was while time runs; from
    the first command on, no command holds the last one, as an explicit repeat would."""
    q0 = pose(ur5, 1)
    g = pin.computeGeneralizedGravity(ur5.arm.model, ur5.arm.model.createData(), q0)
    assert np.abs(g).max() > 10.0  # zero torque here would drop the arm
    plant = SerialPlant.from_model(ur5, "friction")
    plant.reset(q0)
    for _ in range(50):
        m = plant.step(None)
    assert np.array_equal(plant.q, q0) and np.array_equal(m.theta_dot, np.zeros(6))
    assert m.t == pytest.approx(50 * T) and np.array_equal(m.torque, np.zeros(6))
    repeated = SerialPlant.from_model(ur5, "friction")
    repeated.reset(q0)
    command = g + np.linspace(-3.0, 3.0, 6)
    plant.step(command)
    repeated.step(command)
    for _ in range(20):
        m, r = plant.step(None), repeated.step(command)
    assert np.array_equal(m.theta, r.theta) and np.array_equal(m.theta_dot, r.theta_dot)
    assert np.max(np.abs(plant.q - q0)) > 1e-4  # it moved: the brakes are open


def test_bad_input_names_the_field(ur5):
    plant = SerialPlant.from_model(ur5)
    with pytest.raises(InputError, match="reset first|call reset"):
        plant.step(np.zeros(6))
    with pytest.raises(InputError, match="theta: expected 6 finite numbers"):
        plant.reset([0.0, 0.0])
    plant.reset(pose(ur5))
    with pytest.raises(InputError, match="command: expected 6 numbers"):
        plant.step([1.0, 2.0])
    cfg = ur5.config.plant
    with pytest.raises(ConfigError, match="plant.gear_ratio: expected 6 values"):
        SerialPlant(ur5.arm, replace(cfg, gear_ratio=(100.0,)), T)
    with pytest.raises(ConfigError, match="plant.internal_step"):
        SerialPlant(ur5.arm, replace(cfg, internal_step=0.3e-3), T)
    refused = r"plant\.level: expected one of ideal, friction for the geared drive, got 'full' \(the full"
    with pytest.raises(ConfigError, match=refused):
        SerialPlant(ur5.arm, cfg, T, "full")
    plant.new_trial(1)  # no drift to draw: the state carries on
    with pytest.raises(InputError, match="payload_factor"):
        plant.new_trial(1, 1.5)


def test_warm_up_leaves_no_trace(ur5):
    """A plant warmed up and reset runs as a fresh one, bit for bit, and needs the reset."""
    commands = np.linspace(-20.0, 30.0, 6)
    fresh, warmed = SerialPlant.from_model(ur5), SerialPlant.from_model(ur5)
    warmed.warm_up(pose(ur5, 0))
    with pytest.raises(InputError, match="call reset"):
        warmed.step(commands)
    runs = []
    for plant in (fresh, warmed):
        plant.reset(pose(ur5))
        runs.append([plant.step(commands * (k % 3 - 1)) for k in range(20)][-1])
    a, b = runs
    assert np.array_equal(a.theta, b.theta) and np.array_equal(a.theta_dot, b.theta_dot)
    assert a.t == b.t == pytest.approx(20 * T) and a.refused == b.refused == 0
    assert np.array_equal(a.limited, b.limited)


def test_step_kernels_compiled_equal_their_python_form():
    """The bookkeeping kernels (numba) and the same source run by Python, on a sequence with
    clipped, accepted and refused commands: equal to the last bit."""
    from toc_ros.core.plant.serial_plant import hold_command, read_encoders

    rng = np.random.default_rng(7)
    limit = np.array([150.0, 150.0, 28.0])
    held = {f: np.zeros(3) for f in ("jit", "py")}
    limited = {f: np.zeros(3, np.int64) for f in held}
    for k in range(40):
        c = rng.normal(0.0, 100.0, 3)
        if k % 7 == 3:
            c[k % 3] = np.nan
        out = {"jit": hold_command(c, held["jit"], limit, limited["jit"]),
               "py": hold_command.py_func(c, held["py"], limit, limited["py"])}
        for f in out:
            limited[f] = out[f][2]
        for a, b in zip(out["jit"], out["py"]):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(held["jit"], held["py"])
        q = rng.uniform(-6.0, 6.0, 3)
        for a, b in zip(read_encoders(q, 1e-5, q - 1e-3, T), read_encoders.py_func(q, 1e-5, q - 1e-3, T)):
            np.testing.assert_array_equal(a, b)
    assert limited["jit"].sum() > 0
