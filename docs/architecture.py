"""Draw docs/architecture.png: the layers of the code and where each part of the task lives.

    python docs/architecture.py
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

LAYERS = [  # bottom to top: (folder, colour, [(file, what), ...])
    ("overtake_env/vehicle/", "#dbe9f6", [
        ("dstp.py", "DSTP, 3 DOF"), ("full.py", "full 10-DOF"), ("tyres.py", "Pacejka"),
        ("powertrain.py", "motor, brakes, steering"), ("params.py", "VehicleParams, P"),
        ("base.py", "VehicleModel, a_y")]),
    ("overtake_env/traffic/", "#e3f1dc", [
        ("road.py", "Road"), ("geometry.py", "Frenet kernels"), ("kernels.py", "IDM / MOBIL step"),
        ("simulation.py", "TrafficState, placement"), ("collision.py", "rectangles, kinds"),
        ("params.py", "TrafficConfig, TK")]),
    ("overtake_env/envs/", "#fbe9d0", [
        ("core.py", "OvertakeSim: a step"), ("state.py", "tables EF, EI, EB, V*"),
        ("kernels.py", "a traffic interval"), ("reward.py", "reward terms, RW"),
        ("observation.py", "layout, decode"), ("controllers.py", "lane, manoeuvres"),
        ("overtake.py", "the Env"), ("vector.py, sb3.py", "batched envs")]),
    ("agents/  ·  train.py", "#eadcf4", [
        ("training.py", "train()"), ("factory.py", "TrainConfig, envs, models"),
        ("evaluate.py", "batched rollouts, metrics"), ("sweep.py", "grids on Ray"),
        ("baseline.py", "rule-based driver"), ("pretrain.py", "cloning, BC term")]),
]


def main() -> Path:
    fig, ax = plt.subplots(figsize=(13, 7.2))
    ax.set_xlim(0, 13)
    ax.set_ylim(0, 9.4)
    ax.axis("off")
    for level, (folder, colour, files) in enumerate(LAYERS):
        y = 0.3 + level * 2.2
        ax.add_patch(FancyBboxPatch((0.2, y), 12.6, 1.8, boxstyle="round,pad=0.02", fc=colour, ec="#555"))
        ax.text(0.35, y + 1.55, folder, fontsize=11, weight="bold", va="center")
        width = 12.2 / len(files)
        for k, (name, what) in enumerate(files):
            x = 0.4 + k * width
            ax.add_patch(FancyBboxPatch((x, y + 0.2), width - 0.15, 1.0, boxstyle="round,pad=0.02",
                                        fc="white", ec="#888"))
            small = len(files) > 6
            ax.text(x + (width - 0.15) / 2, y + 0.85, name, ha="center", va="center",
                    fontsize=7.5 if small else 8.5, family="monospace")
            ax.text(x + (width - 0.15) / 2, y + 0.45, what, ha="center", va="center",
                    fontsize=7 if small else 8)
        if level:
            ax.add_patch(FancyArrowPatch((12.4, y + 0.1), (12.4, y - 0.3), arrowstyle="-|>",
                                         mutation_scale=14, color="#555"))
    ax.text(6.5, 9.25, "each layer imports only the layers below it; configs/ holds every value (env, train, "
            "sweep, vehicles, baseline)", ha="center", fontsize=9.5, style="italic")
    out = Path(__file__).with_name("architecture.png")
    fig.savefig(out, dpi=110, bbox_inches="tight")
    return out


if __name__ == "__main__":
    print(main())
