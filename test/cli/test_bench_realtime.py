"""`toc-ros bench realtime`: its arguments, its background load, one short run end to end."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from toc_ros.cli.main import main
from toc_ros.nodes import bench

REPO = Path(__file__).resolve().parents[2]


def refused(argv, capsys) -> str:
    assert main(argv) == 2
    return capsys.readouterr().err


def test_runs_must_be_positive(capsys):
    err = refused(["bench", "realtime", "--runs", "0"], capsys)
    assert "--runs: expected a positive integer, got 0" in err


@pytest.mark.parametrize("flag", [["--runs", "3"], ["--background"]])
def test_realtime_flags_are_refused_for_other_targets(flag, capsys):
    err = refused(["bench", "planner", *flag], capsys)
    assert f"{flag[0]}: only for the realtime target, not planner" in err


def test_background_load_runs_a_busy_process_and_kills_it():
    with bench.BackgroundLoad(1) as load:
        (p,) = load.procs
        assert p.poll() is None
    assert p.poll() is not None
    with pytest.raises(RuntimeError), bench.BackgroundLoad(1) as load:
        p = load.procs[0]
        raise RuntimeError("the body failed")
    assert p.poll() is not None


def test_aggregate_counts_failed_runs_and_the_bound():
    ok = {"p50_us": 3.0, "p99_us": 40.0, "max_us": 300.0, "overruns": 1, "ticks": 1700, "safe_stops": 0}
    a = bench._aggregate([ok, {**ok, "p99_us": 150.0, "overruns": 0}])
    assert (a["p99_us_worst"], a["overruns"], a["ticks"], a["runs_with_overrun"]) == (150.0, 1, 3400, 1)
    assert a["within_bound"]
    assert not bench._aggregate([ok, {**ok, "p99_us": 201.0}])["within_bound"]
    assert not bench._aggregate([ok, {**ok, "safe_stops": 1}])["within_bound"]
    failed = bench._aggregate([ok, {"error": "no evaluator summary after 120 s"}])
    assert (failed["runs_with_summary"], failed["runs_with_safe_stop"]) == (1, 1)
    assert not failed["within_bound"]


@pytest.mark.ros
def test_one_realtime_run_end_to_end(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    cmd = [sys.executable, "-m", "toc_ros.cli.main", "bench", "realtime", "--runs", "1", "--json"]
    p = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=150)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "bench realtime: run 1 of 1: controller period error p50" in p.stderr
    out = json.loads(p.stdout)
    (run,) = out["per_run"]
    # (the jitter as of the controller's last report before the end: some 900-2,500 ticks)
    assert run["ticks"] > 100 and run["p50_us"] <= run["p99_us"] <= run["max_us"]
    assert out["aggregate"]["runs"] == 1 and out["background_processes"] == 0
    assert {"evaluator", "plant", "controller", "preshaper", "planner"} <= set(out["peak_rss_mb"])
