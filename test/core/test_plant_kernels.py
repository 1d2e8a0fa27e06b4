"""The plant's compiled kernels against two references, on the fixed command sequences of
data/make_plant_reference.py (every level, driver mode and inverter model, the arm-as-built
effects off and on):

- data/plant_reference.npz, the outputs of the plant before its physics were compiled (pure
  Python integrator, driver and inverter loops; the script beside the file made it);
- the same kernels interpreted (`NUMBA_DISABLE_JIT=1`, in a subprocess).

Both within 1e-12 relative (positions, velocities, torques, θ, θ̇, base angle, energy
terms); the saturation flags, limiter counts and refusals exactly.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parent / "data"
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(DATA))
import make_plant_reference as ref  # noqa: E402

CASES = [(level, mode, pwm, as_built) for level in ref.LEVELS for mode in ref.MODES for pwm in ref.PWMS
         for as_built in (False, True)]


def _key(level, mode, pwm, as_built):
    return f"{level}_{mode}_{pwm}_{'asbuilt' if as_built else 'nominal'}"


@pytest.fixture(scope="module")
def compiled(model):
    return {_key(*c): ref.run(model, *c) for c in CASES}


@pytest.fixture(scope="module")
def interpreted(tmp_path_factory):
    """The runs with numba's compilation switched off, in a fresh interpreter."""
    out = tmp_path_factory.mktemp("interpreted") / "runs.npz"
    script = (f"import sys; sys.path.insert(0, {str(DATA)!r}); import numpy as np; "
              "import make_plant_reference as r; from toc_ros.core.model.model import load_model; "
              "m = load_model(); out = {}\n"
              f"for c in {CASES!r}:\n"
              "    key = f\"{c[0]}_{c[1]}_{c[2]}_{'asbuilt' if c[3] else 'nominal'}\"\n"
              "    out.update({f'{key}/{n}': v for n, v in r.run(m, *c).items()})\n"
              f"np.savez({str(out)!r}, **out)\n")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(ROOT))
    subprocess.run([sys.executable, "-c", script], check=True, cwd=ROOT, env=env, timeout=600)
    return np.load(out)


def _assert_same(got: dict, want, key: str):
    for name in ("rows", "energy"):
        np.testing.assert_allclose(got[name], want[f"{key}/{name}"], rtol=1e-12, atol=0.0,
                                   err_msg=f"{key}/{name}")
    np.testing.assert_array_equal(got["flags"], want[f"{key}/flags"], err_msg=f"{key}/flags")


@pytest.mark.parametrize("case", CASES, ids=[_key(*c) for c in CASES])
def test_the_compiled_plant_reproduces_the_pure_python_plant(compiled, case):
    _assert_same(compiled[_key(*case)], np.load(DATA / "plant_reference.npz"), _key(*case))


@pytest.mark.parametrize("case", CASES, ids=[_key(*c) for c in CASES])
def test_the_compiled_kernels_equal_the_interpreted_kernels(compiled, interpreted, case):
    _assert_same(compiled[_key(*case)], interpreted, _key(*case))


def test_the_sequences_meet_stiction_the_limits_the_limiter_and_a_refusal(compiled):
    for key, run in compiled.items():
        flags = run["flags"]
        assert flags[-1, 4] == 1, key  # the one non-finite command
        assert flags[:, :2].any(), key  # a driver or bus limit acted
        if key.startswith("full"):
            assert np.all(flags[-1, 2:4] > 0), key  # the current limiter acted on both joints
        if not key.startswith("ideal"):
            assert np.any(run["rows"][:, 9:11] == 0.0), key  # a joint stuck
