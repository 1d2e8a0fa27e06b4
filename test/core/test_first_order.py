"""`core.control.first_order.lfilter` gives scipy.signal.lfilter's results bit for bit."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.signal import lfilter as scipy_lfilter

from toc_ros.core.control.first_order import lfilter


def _signals():
    rng = np.random.default_rng(7)
    yield rng.normal(size=1500)
    yield np.cumsum(rng.normal(size=3000)) * 1e-3
    yield np.concatenate([np.zeros(5), -np.ones(7), [0.0, -0.0, 1e-300, -1e300]])


CASES = [
    ([1.0, -0.9], [3.5, -2.1]),             # invert_pd: (1 - a q^-1) / ((Kp + c) - (a Kp + c) q^-1)
    ([0.0952], [1.0, -(1.0 - 0.0952)]),      # the driver's exponential smoothing
    ([2.0], [4.0]),
    ([0.5, 0.25], [1.0]),
    ([1.0], [1.0, 0.3]),
]


@pytest.mark.parametrize("b, a", CASES)
def test_one_dimensional_bit_identical(b, a):
    for x in _signals():
        np.testing.assert_array_equal(lfilter(b, a, x), scipy_lfilter(b, a, x))


@pytest.mark.parametrize("axis", [0, 1, -1])
def test_along_an_axis_bit_identical(axis):
    x = np.random.default_rng(3).normal(size=(400, 2)) if axis == 0 else np.random.default_rng(3).normal(
        size=(2, 400))
    for b, a in CASES:
        got, want = lfilter(b, a, x, axis=axis), scipy_lfilter(b, a, x, axis=axis)
        assert got.shape == want.shape
        np.testing.assert_array_equal(got, want)


def test_higher_order_and_other_types_go_to_scipy():
    x = np.linspace(0.0, 1.0, 50)
    b, a = [0.1, 0.2, 0.3], [1.0, -0.5, 0.1]
    np.testing.assert_array_equal(lfilter(b, a, x), scipy_lfilter(b, a, x))
    xi = np.arange(20, dtype=np.float32)
    b, a = [1.0, -0.5], [2.0, -1.0]
    np.testing.assert_array_equal(lfilter(b, a, xi), scipy_lfilter(b, a, xi))


def test_controller_and_preshaper_do_not_import_scipy_signal():
    code = ("import sys; import toc_ros.core.control.preshaper, toc_ros.core.control.controller; "
            "print('scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
