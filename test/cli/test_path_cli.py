"""`toc-ros path`, `--help`, `--version`, and the one-line error contract of the CLI."""

import json
import subprocess
import sys

from toc_ros.cli.main import main


def test_path_json(capsys, model):
    assert main(["path", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["path_length_m"] - model.path.length) < 1e-12
    assert out["workspace_margin_m"] > 0.0 and out["singularity_margin_rad"] > 0.15


def test_path_plot(tmp_path, capsys):
    png = tmp_path / "path.png"
    assert main(["path", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "path length" in capsys.readouterr().out


def test_bad_config_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("arm: {base_separation: -1}\npath: {waypoints: [[0, 0.5], [0.1, 0.5]]}\n")
    out = subprocess.run([sys.executable, "-m", "toc_ros.cli.main", "path", "--config", str(bad)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "Traceback" not in out.stderr
    assert "arm.base_separation: expected a number >= 0.0, got -1" in out.stderr


def test_version_and_help(capsys):
    import pytest

    from toc_ros import __version__

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and __version__ in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "path" in capsys.readouterr().out
