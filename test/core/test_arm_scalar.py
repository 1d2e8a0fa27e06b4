"""The scalar fast path of the five-bar against the vectorised FiveBarArm methods."""

import dataclasses

import numpy as np
import pytest

from toc_ros.core.errors import KinematicsError
from toc_ros.core.model.arm import FiveBarArm
from toc_ros.core.model.arm_scalar import ScalarArm


@pytest.fixture(scope="module")
def arms(model):
    cfg = dataclasses.replace(model.config.arm, gravity=(0.4, -9.81), payload_mass=0.7)
    arm = FiveBarArm(cfg)
    return arm, ScalarArm(arm)


def test_mass_velocity_and_gravity_terms_match_vectorised(model, arms):
    arm, fast = arms
    rng = np.random.default_rng(7)
    s = np.linspace(0.0, model.path.length, 9)
    theta = model.path.joint(s) + rng.normal(0.0, 0.05, (len(s), 2))
    for th in theta:
        w = rng.normal(0.0, 2.0, 2)
        snap = fast.snapshot(*th)
        M = np.array([[snap.m11, snap.m12], [snap.m12, snap.m22]])
        h = np.array(snap.h11) * w[0] ** 2 + np.array(snap.h12) * w[0] * w[1] + np.array(snap.h22) * w[1] ** 2
        scale = np.abs(arm.mass_matrix(th)).max()
        assert np.allclose(M, arm.mass_matrix(th), rtol=0, atol=1e-12 * scale)
        assert np.allclose(h, arm.coriolis(th, w), rtol=0, atol=1e-11 * (1 + np.abs(h).max()))
        assert np.allclose(snap.g, arm.gravity(th), rtol=0, atol=1e-11 * (1 + np.abs(snap.g).max()))
        assert fast.terms(*th) == snap.as_tuple()


def test_out_of_reach_raises(arms):
    _, fast = arms
    with pytest.raises(KinematicsError, match="out of reach"):
        fast.snapshot(np.pi, 0.0)  # elbows 1.0 m apart = both distal links stretched


def test_zero_gravity_gives_exact_zeros_and_the_same_other_terms(model, arms):
    """Without gravity `terms` skips the gravity projection: g is exactly (0, 0), and the
    mass and velocity terms are those of the same arm with gravity (gravity enters no other
    term)."""
    arm_g, fast_g = arms
    fast_0 = ScalarArm(FiveBarArm(dataclasses.replace(arm_g.config, gravity=(0.0, 0.0))))
    assert fast_g.has_gravity and not fast_0.has_gravity
    for s in np.linspace(0.0, model.path.length, 5):
        th = model.path.joint([s])[0]
        t0, tg = fast_0.terms(*th), fast_g.terms(*th)
        assert t0[9:] == (0.0, 0.0) and t0[:9] == tg[:9]
        assert np.allclose(tg[9:], arm_g.gravity(th), rtol=0, atol=1e-11 * (1 + np.abs(tg[9:]).max()))
