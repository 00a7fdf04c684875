"""Start-up cost: a fresh Python process from ``import overtake_env`` to its first env step.

    python benchmarks/startup.py [--repeats 7] [--compare DIR ...] [--out benchmarks/results/startup.json]

Each repeat is a new interpreter (numba's on-disk cache warm: one untimed run first) that times
``import gymnasium, overtake_env``, ``gymnasium.make("overtake/Rural-v0")``, ``reset(seed=0)``, the
first ``step`` and the second one. ``--compare`` adds other checkouts (e.g. a ``git worktree`` of an
older revision), run in alternation with this one so that both see the same machine load; medians
per phase [ms]. The machine is shared: compare the ratios of one run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, table, write_json

ROOT = Path(__file__).resolve().parents[1]
PHASES = ("import", "make", "reset", "first step", "second step")

PROBE = """
import time, json
t0 = time.perf_counter()
import gymnasium as gym, overtake_env
t1 = time.perf_counter()
env = gym.make("overtake/Rural-v0")
t2 = time.perf_counter()
env.reset(seed=0)
t3 = time.perf_counter()
a = env.action_space.sample()
env.step(a)
t4 = time.perf_counter()
env.step(a)
t5 = time.perf_counter()
print(json.dumps([1e3 * (t1 - t0), 1e3 * (t2 - t1), 1e3 * (t3 - t2), 1e3 * (t4 - t3), 1e3 * (t5 - t4)]))
"""


def probe(checkout: Path) -> list[float]:
    """One fresh interpreter in ``checkout``: the phase times [ms]."""
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=checkout, capture_output=True, text=True,
                         check=True, env={"PYTHONPATH": str(checkout), "PATH": "/usr/bin:/bin"})
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--repeats", type=int, default=7, help="fresh processes per checkout (default 7)")
    parser.add_argument("--compare", nargs="*", default=[], metavar="DIR",
                        help="other checkouts to time in alternation with this one")
    parser.add_argument("--out", default=str(RESULTS / "startup.json"), help="JSON output path")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    checkouts = {"this": ROOT, **{str(Path(d)): Path(d).resolve() for d in args.compare}}
    for label, path in checkouts.items():  # warm numba's cache (compiles once after a change)
        print(f"[startup] warming {label} ...", flush=True)
        probe(path)
    samples: dict[str, list[list[float]]] = {label: [] for label in checkouts}
    for k in range(args.repeats):
        for label, path in checkouts.items():
            samples[label].append(probe(path))
        print(f"[startup] repeat {k + 1}/{args.repeats}", flush=True)
    rows = []
    for label, runs in samples.items():
        med = {ph: statistics.median(r[i] for r in runs) for i, ph in enumerate(PHASES)}
        rows.append({"checkout": label, **{f"{ph} [ms]": v for ph, v in med.items()},
                     "make to first step [ms]": med["make"] + med["reset"] + med["first step"]})
    columns = ["checkout", *(f"{ph} [ms]" for ph in PHASES), "make to first step [ms]"]
    print(f"\nmedians over {args.repeats} fresh processes each, alternating\n")
    print(table(rows, columns))
    path = write_json(args.out, {"repeats": args.repeats, "rows": rows, "samples": samples,
                                 "checkouts": {k: str(v) for k, v in checkouts.items()}})
    print(f"\n[startup] JSON: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
