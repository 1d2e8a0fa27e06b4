"""Friction identification (paper §5.2) and the open-loop experiment (Figs 5-9)."""

import json

import numpy as np
import pytest

from toc_ros.core.errors import InputError
from toc_ros.core.model.friction import LinearFriction
from toc_ros.core.studies.identification import SquareWaveSettings, fit_lines, identify_friction
from toc_ros.core.studies.openloop import open_loop

PAPER = LinearFriction.paper()
FIELDS = ("offset_pos", "slope_pos", "offset_neg", "slope_neg")


def deviation(fit: LinearFriction, ref: LinearFriction) -> np.ndarray:
    return np.array([getattr(fit, f) / getattr(ref, f) - 1.0 for f in FIELDS])


@pytest.fixture(scope="module")
def full_ident(model):
    return identify_friction(model, level="full")


def test_recovers_the_true_lines_on_the_friction_level(model):
    """The friction level's true friction IS eq. 19-20: the procedure must give it back
    (limits: encoder quantisation through a 41 ms Savitzky-Golay differentiator)."""
    ident = identify_friction(model, level="friction")
    assert np.abs(deviation(ident.friction, PAPER)).max() < 0.02


def test_ideal_level_has_no_friction_to_find(model):
    ident = identify_friction(model, level="ideal")
    for f in FIELDS:
        assert np.abs(getattr(ident.friction, f)).max() < 0.05  # N m or N m s/rad


def test_full_plant_returns_eq_19_20_within_5_percent(full_ident):
    """The arm as built (Stribeck dip, ripple, drift, model error) still gives lines within 5 %
    of eq. 19-20: the true friction is calibrated so; what the lines miss is the residual."""
    dev = deviation(full_ident.friction, PAPER)
    assert np.abs(dev).max() < 0.05
    assert np.all(full_ident.points > 500)  # each line fitted to many samples
    assert np.all(full_ident.residual_rms < 0.3)  # N m: ripple and estimation noise only


def test_fitted_lines_differ_from_the_true_friction_by_the_driver_asymmetry(model, full_ident):
    """The lines absorb what the motor and driver add: with the amplifier gain 1 + a for
    positive currents the actual torque is larger, so the fitted positive offset of motor 1
    lies below its true Coulomb friction (by about a times the 5 N m command)."""
    a = model.config.driver.current_gain_asymmetry[0]
    true_c = model.config.plant.friction[0].positive.coulomb
    assert a > 0
    assert 0.3 * a * 5.0 < true_c - full_ident.friction.offset_pos[0] < 2.0 * a * 5.0


def test_result_round_trips_through_the_json_form(full_ident):
    d = json.loads(json.dumps(full_ident.friction.to_dict()))
    assert set(d) == {"motor1", "motor2"} and set(d["motor1"]) == {"positive", "negative"}
    back = LinearFriction.from_dict(d)
    for f in FIELDS:
        assert np.array_equal(getattr(back, f), getattr(full_ident.friction, f))
    v = np.array([[0.5, -0.7], [-1.0, 1.2]])
    assert np.allclose(back.torque(v), full_ident.friction.torque(v))


def test_bad_settings_and_too_few_points_are_refused(model):
    with pytest.raises(InputError, match="identification.window"):
        identify_friction(model, level="ideal", settings=SquareWaveSettings(window=40))
    with pytest.raises(InputError, match="only 3 samples with negative velocity"):
        fit_lines(np.r_[np.linspace(0.1, 1.0, 20), [-0.1, -0.2, -0.3]], np.zeros(23))
    with pytest.raises(InputError, match="same speed"):
        fit_lines(np.r_[[0.5] * 20, np.linspace(-1.0, -0.1, 20)], np.zeros(40))


def test_open_loop_gaps_as_the_paper_describes(model):
    """Ideal: actual = nominal. Friction and full: the actual torque falls short of the
    nominal by the friction (an offset of the sign of the motion), the full plant adds
    ripple, and the positions drift from the rigid-body integration. Of the models of the
    full plant, adding stiction to the motor model closes part of the torque gap and the
    eq. 19-20 lines most of it."""
    res = open_loop(model, settings=SquareWaveSettings(cycles=1))
    lv = res.summary["levels"]
    for m in ("motor1", "motor2"):
        assert lv["ideal"][m]["torque_gap_rms_nm"] < 0.15 and lv["ideal"][m]["position_gap_rms_rad"] == 0.0
        for level in ("friction", "full"):
            assert lv[level][m]["torque_gap_mean_positive_nm"] > 1.5
            assert lv[level][m]["torque_gap_mean_negative_nm"] < -1.5
            assert lv[level][m]["position_gap_rms_rad"] > 0.05
        assert lv["friction"][m]["ripple_rms_nm"] < 1e-9 < 0.05 < lv["full"][m]["ripple_rms_nm"]
        mv = res.summary["models_vs_full"]
        gap = {k: mv[k][m]["torque_gap_rms_nm"] for k in mv}
        assert gap["friction_lines"] < 0.3 * gap["motor_stiction"]
        assert gap["motor_stiction"] < 0.7 * gap["motor"]
