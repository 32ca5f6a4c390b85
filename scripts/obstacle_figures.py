"""Figures of docs/obstacles.md.

Usage: python scripts/obstacle_figures.py OUT_DIR
Writes OUT_DIR/layouts.png (the three obstacle scenarios' layouts, from their
configs) and OUT_DIR/<scenario>/<figure>.png: every registered figure of seed 0
(trajectories with the obstacles, clearance, radius and scaling events, the
distance plots of the single-circle case).
"""

import sys
from pathlib import Path

from flockform.plots import new_figure, save_figure, write_figures
from flockform.plots.obstacles import OBSTACLE_SCENARIOS, plot_layout
from flockform.scenario.runner import run_scenario
from flockform.scenario.builtin import get_config


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    fig, _ = new_figure((9.0, 10.0))
    fig.clear()
    for i, name in enumerate(OBSTACLE_SCENARIOS):
        plot_layout(fig.add_subplot(len(OBSTACLE_SCENARIOS), 1, i + 1), get_config(name))
    save_figure(fig, out / "layouts", ("png",))
    for name in OBSTACLE_SCENARIOS:
        res = run_scenario(name, seeds=[0])
        write_figures(out / name, res.trajectory, res.config, seeds=[0], formats=("png",))
    return 0


if __name__ == "__main__":
    sys.exit(main())
