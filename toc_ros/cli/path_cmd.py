"""`toc-ros path`: summary of the arm and the path, and a drawing of both."""

from __future__ import annotations

import numpy as np

from ..core.model.model import load_model
from .main import add_common, print_json


def register(sub):
    p = sub.add_parser("path", help="arm and path summary; draw them with --plot")
    add_common(p)
    p.add_argument("--plot", metavar="OUT.png", help="draw the arm and the path")
    p.set_defaults(func=run)


def summary(model) -> dict:
    arm, path = model.arm, model.path
    s = np.linspace(0.0, path.length, 2001)
    curv = path.curvature(s)
    return {
        "path_length_m": path.length,
        "waypoints": len(path.waypoints),
        "workspace_margin_m": path.min_workspace_margin,
        "singularity_margin_rad": path.min_singularity_margin,
        "singularity_margin_at_s_m": path.s_min_singularity_margin,
        "max_abs_curvature_1_m": float(np.abs(curv).max()),
        "start_joint_rad": path.joint([0.0])[0].tolist(),
        "end_joint_rad": path.joint([path.length])[0].tolist(),
        "base_separation_m": arm.config.base_separation,
        "link_lengths_m": [lk.length for lk in arm.config.links],
        "mass_matrix_start_kg_m2": arm.mass_matrix(path.joint([0.0])[0]).tolist(),
    }


def run(args) -> int:
    model = load_model(args.config)
    info = summary(model)
    if args.plot:
        from ..plots.path_plot import plot_path

        plot_path(model, args.plot)
        info["plot"] = args.plot
    if args.json:
        print_json(info)
    else:
        print(f"path length           {info['path_length_m']:.4f} m  ({info['waypoints']} waypoints)")
        print(f"workspace margin      {info['workspace_margin_m']:.4f} m (closest to the reach limit)")
        print(f"singularity margin    {info['singularity_margin_rad']:.3f} rad at s = "
              f"{info['singularity_margin_at_s_m']:.3f} m")
        print(f"max |curvature|       {info['max_abs_curvature_1_m']:.3f} 1/m")
        print(f"start / end joints    {np.round(info['start_joint_rad'], 4).tolist()} / "
              f"{np.round(info['end_joint_rad'], 4).tolist()} rad")
        if args.plot:
            print(f"plot                  {args.plot}")
    return 0
