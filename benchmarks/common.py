"""Helpers shared by the benchmark scripts: timing by medians, tables, JSON output."""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from overtake_env.cli import count

RESULTS = Path(__file__).resolve().parent / "results"
#: traffic vehicles per env of ``env.py``'s batched and PPO sections (issue 13's batched figures)
BATCHED_VEHICLES = 20


def add_vehicles_argument(parser: argparse.ArgumentParser) -> None:
    """``--vehicles``: traffic vehicles per environment (``traffic_vehicles``; 0, the default, keeps
    the scenario's own traffic)."""
    parser.add_argument("--vehicles", type=count(0), default=0,
                        help="traffic vehicles per environment (traffic_vehicles; default 0: the rural "
                             f"scenario's own traffic; benchmarks/env.py's batched section uses "
                             f"{BATCHED_VEHICLES})")


def median_time(fn: Callable[[], Any], repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``repeats`` runs after ``warmup`` runs [s]."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    return {"python": platform.python_version(), "machine": platform.machine(),
            "cpus": os.cpu_count(), "date": time.strftime("%Y-%m-%d %H:%M")}


def table(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    """A Markdown table of ``rows`` restricted to ``columns``."""

    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:,.3g}" if abs(v) < 1000 else f"{v:,.0f}"
        return str(v)

    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in columns) + " |" for r in rows]
    return "\n".join(lines)


def write_json(path: str | Path, payload: dict[str, Any]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"machine": machine(), **payload}, indent=2))
    return path
