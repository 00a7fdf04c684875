"""Figures of a sensitivity sweep (matplotlib, Agg backend, small PNGs).

From the aggregate table of :func:`agents.sweep.aggregate` (columns ``<metric>_mean``, ``_lo``, ``_hi``
per combination of the grid keys):

- ``vs_<key>.png`` for every grid key: one panel per metric, the metric against that key, one line
  per value of the other key(s); error bars are the aggregate's 95 % interval (named by
  ``interval``: the bootstrap over seeds and episodes of a sweep report, or a Student-t interval
  over the seeds);
- ``heatmaps.png`` when the grid has exactly two keys: one panel per metric, the mean over the seeds
  on the grid (first key across, second key up), each square labelled with its value ("–": the
  metric is undefined there, e.g. the go-back rate of agents that never left the home lane).

Rates are drawn on a fixed 0..1 scale.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["LABELS", "RATES", "plot_heatmaps", "plot_lines", "plot_sweep"]

#: Axis labels of the metrics.
LABELS = {"success": "overtake success rate", "went_back": "go-back rate", "collision": "collision rate",
          "collision_head_on": "head-on collision rate", "collision_rear_end": "rear-end collision rate",
          "collision_side": "side collision rate", "offroad": "off-road rate",
          "lost_control": "loss of control",
          "time_in_oncoming": "time in oncoming lane [s]", "time_out_of_home": "time out of home lane [s]",
          "passes_per_km": "passes per km", "pass_time": "pass time [s]", "mean_speed": "mean speed [m/s]",
          "peak_lateral_accel": "peak |a_y| [m/s²]", "peak_jerk": "peak jerk [m/s³]",
          "min_ttc": "min TTC [s]",
          "return": "episode return", "overtakes": "passes per episode"}
#: Metrics that are rates in [0, 1]: drawn on a fixed 0..1 scale so that panels compare.
RATES = ("success", "went_back", "collision", "collision_head_on", "collision_rear_end", "collision_side",
         "offroad", "lost_control")
DPI = 80


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def _panels(n: int, width: float = 3.4, height: float = 2.7) -> tuple[Any, Any, Any]:
    plt = _plt()
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return plt, fig, axes.flat


def plot_lines(agg: Any, x_key: str, keys: Sequence[str], metrics: Sequence[str], path: Path,
               interval: str = "95 % t-interval over seeds") -> Path:
    """Each metric against ``x_key``, one line per combination of the other ``keys``, with error bars."""
    others = [k for k in keys if k != x_key]
    ok = agg[agg["n_seeds"] > 0]
    xs = list(dict.fromkeys(ok[x_key]))
    numeric = _numeric(xs)
    positions = {x: (float(x) if numeric else i) for i, x in enumerate(xs)}
    groups = list(ok.groupby(others, sort=False)) if others else [((), ok)]
    span = (max(positions.values()) - min(positions.values())) or 1.0
    plt, fig, axes = _panels(len(metrics))
    for ax, metric in zip(axes, metrics, strict=False):
        for j, (combo, group) in enumerate(groups):
            combo = combo if isinstance(combo, tuple) else (combo,)
            label = ", ".join(f"{k}={v}" for k, v in zip(others, combo, strict=True)) or None
            shift = (j - (len(groups) - 1) / 2) * 0.012 * span  # keep the error bars apart
            group = group.sort_values(x_key, key=lambda s: s.map(positions))
            x = group[x_key].map(positions).to_numpy(dtype=float) + shift
            mean = group[f"{metric}_mean"].to_numpy(dtype=float)
            lo = group[f"{metric}_lo"].to_numpy(dtype=float)
            hi = group[f"{metric}_hi"].to_numpy(dtype=float)
            err = [[m - low if math.isfinite(low) else 0.0 for m, low in zip(mean, lo, strict=True)],
                   [high - m if math.isfinite(high) else 0.0 for m, high in zip(mean, hi, strict=True)]]
            ax.errorbar(x, mean, yerr=err, marker="o", ms=4, capsize=3, lw=1.3, label=label)
        if not ok[f"{metric}_mean"].notna().any():
            ax.text(0.5, 0.5, "undefined in every cell", ha="center", va="center", transform=ax.transAxes,
                    fontsize=8, color="0.4")
            ax.set_xlim(min(positions.values()) - 0.05 * span, max(positions.values()) + 0.05 * span)
        ax.set_xlabel(x_key)
        ax.set_ylabel(LABELS.get(metric, metric), fontsize=9)
        if metric in RATES:
            ax.set_ylim(-0.05, 1.05)
        if not numeric:
            ax.set_xticks(list(positions.values()), [str(x) for x in xs])
        ax.grid(alpha=0.3)
    if others and groups:
        axes[0].legend(fontsize=7, loc="best")
    n = int(ok["n_seeds"].max()) if len(ok) else 0
    fig.suptitle(f"Sensitivity to {x_key}: mean over {n} seed(s), bars = {interval}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_heatmaps(agg: Any, keys: Sequence[str], metrics: Sequence[str], path: Path) -> Path:
    """Mean of each metric over the two-key grid (``keys[0]`` across, ``keys[1]`` up)."""
    import numpy as np

    x_key, y_key = keys
    xs, ys = list(dict.fromkeys(agg[x_key])), list(dict.fromkeys(agg[y_key]))
    plt, fig, axes = _panels(len(metrics), width=3.3, height=2.9)
    for ax, metric in zip(axes, metrics, strict=False):
        grid = np.full((len(ys), len(xs)), np.nan)
        for _, r in agg.iterrows():
            grid[ys.index(r[y_key]), xs.index(r[x_key])] = r[f"{metric}_mean"]
        scale = {"vmin": 0.0, "vmax": 1.0} if metric in RATES else {}
        image = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto", **scale)
        finite = grid[np.isfinite(grid)]
        middle = 0.5 if metric in RATES else (finite.min() + finite.max()) / 2 if finite.size else 0.0
        for (i, j), value in np.ndenumerate(grid):
            if math.isfinite(value):
                ax.text(j, i, f"{value:.2g}", ha="center", va="center", fontsize=8,
                        color="k" if value > middle else "w")
            else:
                ax.text(j, i, "–", ha="center", va="center", fontsize=8, color="0.4")
        ax.set_xticks(range(len(xs)), [str(x) for x in xs])
        ax.set_yticks(range(len(ys)), [str(y) for y in ys])
        ax.set_xlabel(x_key)
        ax.set_ylabel(y_key)
        ax.set_title(LABELS.get(metric, metric), fontsize=9)
        fig.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
    fig.suptitle("Mean over seeds on the grid", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_sweep(agg: Any, keys: Sequence[str], metrics: Sequence[str], out_dir: Path,
               interval: str = "95 % t-interval over seeds") -> dict[str, Path]:
    """Every figure of the module docstring under ``out_dir``; returns name -> path."""
    metrics = [m for m in metrics if f"{m}_mean" in agg]
    out = {}
    for key in keys:
        out[f"vs_{key}"] = plot_lines(agg, key, keys, metrics, out_dir / f"vs_{key}.png", interval)
    if len(keys) == 2:
        out["heatmaps"] = plot_heatmaps(agg[agg["n_seeds"] > 0], keys, metrics, out_dir / "heatmaps.png")
    return out
