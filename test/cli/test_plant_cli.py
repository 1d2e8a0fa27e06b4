"""`toc-ros identify-friction` and `toc-ros open-loop`."""

import json

from toc_ros.cli.main import main
from toc_ros.core.model.friction import LinearFriction


def test_identify_friction_json_loads_as_linear_friction(capsys, tmp_path):
    png = tmp_path / "friction.png"
    assert main(["identify-friction", "--plant", "friction", "--json", "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)
    lines = LinearFriction.from_dict(d)
    paper = LinearFriction.paper()
    assert abs(lines.offset_pos[0] / paper.offset_pos[0] - 1) < 0.02
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_identify_friction_table(capsys):
    assert main(["identify-friction", "--plant", "ideal"]) == 0
    out = capsys.readouterr().out
    assert "eq.19-20" in out and out.count("\n") == 6


def test_open_loop_json_and_plot(capsys, tmp_path):
    png = tmp_path / "ol.png"
    assert main(["open-loop", "--json", "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d["levels"]) == {"ideal", "friction", "full"}
    assert set(d["models_vs_full"]) == {"rigid", "motor", "motor_stiction", "friction_lines"}
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
