"""The plant's true friction law and its configuration."""


import numpy as np
import pytest

from toc_ros.core.config import config_from_dict, load_config, to_dict
from toc_ros.core.errors import ConfigError
from toc_ros.core.model.friction import LinearFriction
from toc_ros.core.plant.joint_friction import JointFriction, kinetic_friction


def test_from_linear_is_exactly_the_paper_lines_away_from_zero():
    lines = LinearFriction.paper()
    f = JointFriction.from_linear(lines)
    v = np.array([[0.01, -0.01], [1.3, -2.2], [-0.4, 0.9], [-3.0, 3.0]])
    assert np.allclose(f.torque(v), lines.torque(v), rtol=0, atol=1e-12)
    # break-away = the line offsets
    assert f.breakaway_pos == (1.6, 1.4) and f.breakaway_neg == (1.3, 2.0)


def test_stribeck_law_values():
    f = JointFriction.from_config(load_config().plant.friction)
    cfg = load_config().plant.friction[0]
    vs = cfg.stribeck_velocity
    # at v -> 0+ the friction equals the break-away; far above v_s it is Coulomb + viscous
    assert f.kinetic(0, 0.0, 1) == pytest.approx(cfg.positive.breakaway, abs=1e-12)
    assert f.kinetic(0, 0.0, -1) == pytest.approx(-cfg.negative.breakaway, abs=1e-12)
    v = 20 * vs
    assert f.kinetic(0, v, 1) == pytest.approx(cfg.positive.coulomb + cfg.positive.viscous * v, abs=1e-9)
    # at v = v_s the excess over Coulomb has fallen by 1/e
    excess = f.kinetic(0, vs, 1) - cfg.positive.coulomb - cfg.positive.viscous * vs
    assert excess == pytest.approx((cfg.positive.breakaway - cfg.positive.coulomb) / np.e, rel=1e-12)
    # vectorised form agrees with the scalar one
    vv = np.array([[0.03, -0.2], [-1.0, 0.5]])
    ref = [[f.kinetic(j, x, 1 if x > 0 else -1) for j, x in enumerate(row)] for row in vv]
    assert np.allclose(f.torque(vv), ref, atol=1e-12)


def test_breakaway_below_coulomb_refused():
    d = to_dict(load_config())
    d["plant"]["friction"][1]["negative"]["breakaway"] = 1.0
    with pytest.raises(ConfigError, match=r"plant.friction\[1\].negative.breakaway: expected >= coulomb"):
        config_from_dict(d)


@pytest.mark.parametrize("law", ["config", "linear"])
def test_the_kernel_law_is_the_vectorised_law(law):
    """`kinetic` (the compiled kernel the integrator calls) against `torque` (numpy), both
    joints and directions, and its interpreted form bit for bit."""
    f = JointFriction.from_config(load_config().plant.friction) if law == "config" \
        else JointFriction.from_linear(LinearFriction.paper())
    rng = np.random.default_rng(3)
    for j in range(2):
        for d in (1, -1):
            for v in d * np.r_[np.abs(rng.normal(0.0, 0.3, 20)), 5.0]:
                v = float(v)
                want = f.torque(np.array([v, v]))[j]
                assert f.kinetic(j, v, d) == pytest.approx(want, rel=1e-14, abs=1e-14)
                assert f.kinetic(j, v, d) == kinetic_friction.py_func(f.params[j], v, d)
