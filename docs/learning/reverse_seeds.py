"""The validation curves of the `ppo_rural_reverse` seeds, resumed runs joined: one CSV and one figure.

    python docs/learning/reverse_seeds.py --seed 0=RUN,RUN2,... --seed 1=... [--heldout FILE]
    python docs/learning/reverse_seeds.py --from-csv docs/learning/reverse_seeds.csv

Each ``--seed`` lists a seed's run directories in the order they were resumed (each holds the
``learning_curve.csv`` and ``curriculum.json`` of its own part). The joined curves (validation on
the full task, 40 episodes on seeds 1 000 000.., every 2.5·10⁵ steps) and the curriculum level at
each validation go to ``reverse_seeds.csv`` beside this file; the figure ``reverse_seeds.png`` shows
success, collisions and the level against env steps, one line per seed. ``--heldout`` (JSON: seed ->
[[steps, success, collisions], ...]) adds the 200-episode held-out results as markers; ``--compare``
(another joined CSV) draws that config's seeds underneath in grey, ``--title`` names the config.

    python docs/learning/reverse_seeds.py --seed 0=RUN ... --out docs/learning/short_episodes.csv \
        --compare docs/learning/reverse_seeds.csv --title "..."
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIELDS = ("seed", "steps", "success", "collision", "offroad", "return", "passes_per_km", "level")
TITLE = "PPO, continuous [steer, pedal], from scratch: configs/train/ppo_rural_reverse.yaml"


def join(seed: int, runs: list[Path]) -> list[dict[str, float]]:
    """The validation rows of a seed's runs in step order (a later run's rows replace an earlier
    one's from its first step on), each with the curriculum level it was validated on."""
    rows: list[dict[str, float]] = []
    history: list[tuple[int, int]] = [(0, 0)]
    for run in runs:
        with open(run / "learning_curve.csv") as f:
            part = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
        if part:
            rows = [r for r in rows if r["steps"] < part[0]["steps"]] + part
        cur = run / "curriculum.json"
        if cur.is_file():
            history = [(int(t), int(lv)) for t, lv in json.loads(cur.read_text())["history"]]
    out = []
    for r in rows:
        level = max((lv for t, lv in history if t <= r["steps"]), default=0)
        out.append({"seed": seed, **{k: r[k] for k in FIELDS[2:-1]}, "steps": r["steps"], "level": level})
    return out


def read_csv(path: Path) -> list[dict[str, float]]:
    """Rows of a joined CSV (:data:`FIELDS`) as floats."""
    with open(path) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def plot(rows: list[dict[str, float]], heldout: dict[str, list[list[float]]], path: Path,
         title: str = TITLE, compare: list[dict[str, float]] | None = None,
         compare_label: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seeds = sorted({int(r["seed"]) for r in rows})
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.4), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, seed in enumerate(sorted({int(r["seed"]) for r in compare or []})):
        mine = [r for r in compare or [] if int(r["seed"]) == seed]
        steps = [r["steps"] / 1e6 for r in mine]
        for ax, key in zip(axes, ("success", "collision", "level"), strict=True):
            ax.plot(steps, [r[key] for r in mine], color="0.65", lw=0.9, ls="--",
                    label=compare_label if k == 0 else None)
    for seed, colour in zip(seeds, colours, strict=False):
        mine = [r for r in rows if int(r["seed"]) == seed]
        steps = [r["steps"] / 1e6 for r in mine]
        for ax, key in zip(axes, ("success", "collision", "level"), strict=True):
            ax.plot(steps, [r[key] for r in mine], color=colour, lw=1.3, label=f"seed {seed}")
        for steps_h, success, collision in heldout.get(str(seed), []):
            axes[0].plot(steps_h / 1e6, success, "o", color=colour, ms=7, mec="k")
            axes[1].plot(steps_h / 1e6, collision, "o", color=colour, ms=7, mec="k")
    titles = ("success on the full task (lines: validation, 40 episodes; dots: held out, 200)",
              "collisions on the full task", "curriculum level (16: the full task)")
    for ax, panel in zip(axes, titles, strict=True):
        ax.set_title(panel, fontsize=9)
        ax.set_xlabel("env steps [10⁶]")
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-0.02, 1.02)
    axes[1].set_ylim(-0.02, 1.02)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{title}, one line per training seed", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", action="append", default=[], metavar="SEED=RUN[,RUN...]",
                        help="a seed and its run directories in the order they were resumed")
    parser.add_argument("--from-csv", type=Path, default=None, help="redraw the figure from a joined CSV")
    parser.add_argument("--heldout", type=Path, default=None, help="JSON of held-out results per seed")
    parser.add_argument("--out", type=Path, default=HERE / "reverse_seeds.csv", help="joined CSV")
    parser.add_argument("--title", default=TITLE, help="the figure's title (the config)")
    parser.add_argument("--compare", type=Path, default=None,
                        help="a joined CSV of another config, drawn underneath in grey")
    parser.add_argument("--compare-label", default="", help="legend entry of --compare")
    args = parser.parse_args(argv)
    if args.from_csv:
        rows = read_csv(args.from_csv)
    else:
        if not args.seed:
            parser.error("give --seed SEED=RUN[,RUN...] at least once, or --from-csv")
        rows = []
        for spec in args.seed:
            seed, _, runs = spec.partition("=")
            rows += join(int(seed), [Path(r) for r in runs.split(",")])
        with open(args.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=FIELDS)
            w.writeheader()
            w.writerows(rows)
        print(f"wrote {args.out}")
    heldout = json.loads(args.heldout.read_text()) if args.heldout else {}
    png = args.out.with_suffix(".png") if not args.from_csv else args.from_csv.with_suffix(".png")
    compare = read_csv(args.compare) if args.compare else None
    plot(rows, heldout, png, args.title, compare, args.compare_label or str(args.compare))
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
