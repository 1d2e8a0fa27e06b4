"""The 12-joint chain of two UR5s: Pinocchio loads it as a serial arm, its gravity torque is the
gradient of its potential energy, and it carries twice the UR5's mass."""

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from toc_ros.core.model.chain_urdf import write_double_ur5  # noqa: E402
from toc_ros.core.model.serial_arm import SerialArm  # noqa: E402


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    return SerialArm.from_urdf(write_double_ur5(tmp_path_factory.mktemp("urdf") / "double_ur5.urdf"))


def test_twelve_revolute_joints_with_the_ur5_limits(chain):
    ur5 = SerialArm.from_robot("ur5")
    assert chain.n == 12
    assert chain.joint_names == tuple(f"{p}_{j}" for p in "ab" for j in ur5.joint_names)
    assert all(j.shortname().startswith("JointModelR") for j in chain.model.joints[1:])
    np.testing.assert_array_equal(chain.effort_limit, np.tile(ur5.effort_limit, 2))
    np.testing.assert_array_equal(chain.position_upper, np.tile(ur5.position_upper, 2))
    mass = sum(i.mass for i in chain.model.inertias)
    assert mass == pytest.approx(2 * sum(i.mass for i in ur5.model.inertias), rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gravity_torque_is_the_gradient_of_the_potential_energy(chain, seed):
    """g(q) = dV/dq; central differences with step 1e-5 rad have truncation error ~h² V''' and
    rounding ~1e-16 V/h, both below 1e-8 of max |g| here: the two must agree to 1e-6 of it."""
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, 12)
    g = chain.gravity_torque(q)[0]
    h = 1e-5
    dv = np.empty(12)
    for i in range(12):
        e = np.zeros(12)
        e[i] = h
        dv[i] = (chain.potential_energy(q + e)[0] - chain.potential_energy(q - e)[0]) / (2 * h)
    assert np.max(np.abs(g)) > 10.0  # a pose where gravity loads the chain
    np.testing.assert_allclose(g, dv, rtol=0, atol=1e-6 * np.max(np.abs(g)))
