"""Sensitivity sweeps: agents trained over a grid of config values (and seeds) with Ray Tune.

    python -m agents.sweep --config configs/sweep/default.yaml            # local, this machine's cores
    python -m agents.sweep --config smoke                                  # 2 x 2 x 1 grid, tiny budgets
    python -m agents.sweep --config default --resume                       # finish an interrupted sweep
    python -m agents.sweep --config default --report-only                  # report the cells done so far
    python -m agents.sweep --config default --address ray://head:10001     # on an existing Ray cluster
    python -m agents.sweep --config default --set seeds=[0,1,2] --set train_overrides.total_timesteps=100000

A *cell* is one combination of the grid values and one seed. Every cell is trained with the training
library (:func:`agents.training.train`, what ``train.py`` runs) on the train config ``train_config``
plus ``train_overrides`` plus the cell's grid values and ``seed``, then its final model is evaluated with
``agents.evaluate.evaluate_agent`` on the same held-out episodes ``eval_seed .. eval_seed +
eval_episodes − 1`` as every other cell (the same traffic for every cell).

Order of work (the driver):

1. the sweep config is validated (:class:`SweepConfig`, errors name file, key and value); then the
   resolved train config of EVERY cell is validated (``agents.factory.resolve_train_config``) before
   anything is launched. A cell whose config is invalid (``K_overtake: "abc"``, a misspelt grid key)
   gets ``status = invalid`` with the message, and the rest of the grid still runs;
2. the valid cells without a finished result are run as one Ray Tune experiment: a ``grid_search``
   over the cell ids, ``tune.with_resources(trainable, {"cpu": cpus_per_trial})``, failed trials
   retried up to ``max_failures`` times (``tune.FailureConfig``). Locally by default
   (``ray.init(num_cpus=os.cpu_count())``, nothing to start by hand); ``--address`` joins an existing
   cluster (from a checkout, the repository is shipped as the job's ``working_dir`` and the nodes need
   the dependencies; from an installed wheel, the nodes need ``overtake_env`` installed);
3. every finished cell writes ``<sweep dir>/cells/<cell id>/result.json`` (written by the trial
   and, should the trial run on a node without the shared folder, again by the driver from the
   reported row). ``--resume`` skips the cells whose result has ``status = ok`` and re-runs the others
   (interrupted, failed), so an interrupted sweep completes every cell exactly once. Each training
   attempt is logged in ``cells/<cell id>/attempts.jsonl`` (``start`` / ``done`` / ``error``), and on
   Ray what the cell prints in ``cells/<cell id>/train.log``: the driver's log has one line per cell
   when it starts, fails or ends and one per running cell every ``--progress-interval`` seconds
   (its steps and training statistics, from that log), not the trials' output;
4. a cell that still fails after its retries gets ``status = error`` with the exception's message;
   it does not stop the other cells;
5. the report (``<sweep dir>/report/`` or ``--report-dir``): ``table.csv`` / ``table.parquet``
   (one row per cell and seed: the swept values, seed, every metric of ``agents.evaluate`` — the
   mean over the evaluation episodes —, training steps, wall times, status, message),
   ``aggregate.csv`` / ``.parquet`` (per combination of grid values: mean over the seeds and a 95 %
   interval, for the rates a hierarchical bootstrap over seeds and their evaluation episodes, which
   stays inside [0, 1]; see :func:`aggregate`), and the figures of :mod:`agents.sweep_plots`.

The cells run seed-major (every grid point's first seed before any second seed), so a sweep stopped
part-way covers the whole grid; ``--report-only`` rebuilds the report from the finished cells.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import itertools
import json
import math
import os
import re
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from overtake_env.cli import startup_done
from overtake_env.config import (
    ConfigError,
    build,
    config_to_dict,
    find_config,
    load_yaml,
    read_layered,
    safe_load,
    spec,
    with_base,
)
from overtake_env.paths import OutputDirError, check_writable_dir

__all__ = ["METRIC_COLUMNS", "Cell", "SweepConfig", "aggregate", "load_sweep_config", "main", "make_cells",
           "run_cell", "run_sweep", "t_quantile"]

ROOT = Path(__file__).resolve().parents[1]
#: the source checkout (``pyproject.toml`` beside ``agents/``), None when installed from the wheel: a
#: checkout's sweeps write under its ``runs/`` and ship it to a cluster as the job's ``working_dir``; an
#: installed package writes under the current directory's ``runs/`` and the nodes need it installed.
CHECKOUT = ROOT if (ROOT / "pyproject.toml").is_file() else None
#: Per-episode metrics of ``agents.evaluate`` (kept in sync by importing lazily; listed for the config check).
METRIC_COLUMNS = ("success", "collision", "collision_rear_end", "collision_head_on", "collision_side",
                  "offroad", "lost_control", "overtakes", "returns_home", "manoeuvres", "passes_per_km",
                  "went_back",
                  "pass_time", "time_in_oncoming", "time_out_of_home", "mean_speed", "peak_lateral_accel",
                  "peak_jerk", "min_ttc", "return", "distance", "duration", "steps")
#: Per-cell columns besides the metrics.
RUN_COLUMNS = ("training_steps", "train_wall_s", "eval_wall_s", "wall_s", "steps_per_s", "eval_episodes",
               "went_back_n", "attempts", "train_return", "train_success", "train_collision")
#: Columns that are rates in [0, 1] (their intervals are clipped to it).
RATE_COLUMNS = ("success", "collision", "collision_rear_end", "collision_head_on", "collision_side",
                "offroad", "lost_control", "went_back", "train_success", "train_collision")
#: Test hook: cells whose id contains one of these comma-separated strings raise in their trial.
FAIL_ENV = "OVERTAKE_SWEEP_FAIL_CELLS"
#: What a cell's training and evaluation print on Ray, in ``cells/<cell id>/`` (not sent to the driver).
CELL_LOG = "train.log"
#: Seconds between two progress lines of a running cell (``--progress-interval``).
PROGRESS_INTERVAL = 60.0
DEFAULT_METRICS = ("success", "went_back", "collision", "time_in_oncoming", "offroad", "passes_per_km",
                   "mean_speed", "return")


# ------------------------------------------------------------------------------------------- config
@dataclass(frozen=True, kw_only=True)
class SweepConfig:
    """Everything ``python -m agents.sweep`` reads (``configs/sweep/<name>.yaml``)."""

    train_config: str = spec(doc="train config: a name under configs/train/ or a YAML path")
    grid: dict = spec(
                      doc="dotted train-config key -> list of values; the cells are their product")
    seeds: tuple[int, ...] = spec(lo=0, hi=2**31 - 1,
                                  doc="training seeds (train key `seed`) per cell")
    train_overrides: dict = spec(doc="dotted train-config key -> value, applied to every cell")
    eval_episodes: int = spec(lo=1, hi=100_000, doc="held-out evaluation episodes per cell")
    eval_seed: int = spec(lo=0, hi=2**31 - 1,
                          doc="first evaluation seed (held out from training 0.. and train.py's 1000000..)")
    eval_model: Literal["final", "best"] = spec(
        doc="evaluate model.zip (final) or best_model.zip (best on train.py's periodic evaluation)")
    max_failures: int = spec(lo=0, hi=100, doc="retries of a failed trial before it is reported as error")
    cpus_per_trial: float = spec(lo=0.0, hi=1024, lo_open=True, doc="Ray CPUs reserved per cell")
    metrics: tuple[str, ...] = spec(doc="metrics drawn in the figures")

    def _check(self) -> None:
        if not self.grid:
            raise ConfigError("the grid is empty", key="grid", value=self.grid,
                              expected="a mapping of dotted keys to non-empty lists")
        for key, values in self.grid.items():
            if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
                raise ConfigError("not a dotted config key", key="grid", value=key,
                                  expected="e.g. env_config.reward.K_overtake")
            if key == "seed":
                raise ConfigError("seeds are swept by the `seeds` key", key=f"grid.{key}", value=values,
                                  expected="a key other than seed")
            if not isinstance(values, list | tuple) or not values:
                raise ConfigError("grid values must be a non-empty list", key=f"grid.{key}", value=values,
                                  expected="a list such as [0.5, 2.0, 5.0]")
            if len({json.dumps(v, sort_keys=True, default=str) for v in values}) != len(values):
                raise ConfigError("repeated grid value", key=f"grid.{key}", value=values,
                                  expected="distinct values")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ConfigError("seeds must be a non-empty list of distinct integers", key="seeds",
                              value=self.seeds)
        for m in self.metrics:
            if m not in METRIC_COLUMNS + RUN_COLUMNS:
                raise ConfigError("unknown metric", key="metrics", value=m,
                                  expected="one of " + ", ".join(METRIC_COLUMNS + RUN_COLUMNS))


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": [1]}}`` -> ``{"a.b": [1]}`` (lists are leaves)."""
    if not isinstance(data, Mapping):
        return {prefix: data}
    out: dict[str, Any] = {}
    for key, value in data.items():
        full = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping) and value:
            out.update(_flatten(value, full))
        else:
            out[full] = value
    return out


def _apply_sweep_overrides(data: Mapping[str, Any], items: Sequence[str]) -> dict[str, Any]:
    """``--set`` on a sweep config: ``grid.<dotted key>=[...]`` and ``train_overrides.<dotted key>=v``
    address one (dotted) entry of those mappings; any other ``key=value`` sets a top-level key."""
    out = dict(data)
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError("an override must read key=value", source="--set", key=key or item, value=item,
                              expected="key=value, e.g. eval_episodes=20 or "
                                       "grid.env_config.reward.K_goback=[0,1]")
        try:
            value = safe_load(raw) if raw.strip() else ""
        except yaml.YAMLError:
            value = raw
        head, _, rest = key.partition(".")
        if head in ("grid", "train_overrides") and rest:
            sub = _flatten(out.get(head) or {}) if isinstance(out.get(head) or {}, Mapping) else {}
            sub[rest] = value
            out[head] = sub
        elif rest:
            raise ConfigError("only grid.<key> and train_overrides.<key> take a dotted key", source="--set",
                              key=key, value=value, expected="a top-level sweep key")
        else:
            out[key] = value
    return out


def resolve_sweep_config(data: Mapping[str, Any], overrides: Sequence[str] | None = None,
                         source: str = "<dict>") -> SweepConfig:
    """Validate a sweep config mapping (plus ``--set`` items); nested ``grid`` / ``train_overrides``
    mappings are flattened to dotted keys. The mapping is merged over its base (``extends``, by
    default ``configs/sweep/base.yaml``) first; ``train_config``, ``grid`` and ``seeds`` are its own."""
    data = with_base("sweep", data)
    if overrides:
        data = _apply_sweep_overrides(data, overrides)
        source = f"{source} + --set"
    for key in ("grid", "train_overrides"):
        if isinstance(data.get(key), Mapping):
            data[key] = _flatten(data[key])
    return build(SweepConfig, data, source=source)


def load_sweep_config(path: str | os.PathLike[str], overrides: Sequence[str] | None = None
                      ) -> tuple[SweepConfig, Path]:
    """Read ``configs/sweep/<name>.yaml`` (a path or a bare name) and validate it."""
    data, source = read_layered("sweep", path)
    return resolve_sweep_config({**data, "extends": None}, overrides, source=source), Path(source)


def _train_config_path(cfg: SweepConfig, sweep_source: Path | None) -> Path:
    name = cfg.train_config
    candidates = [Path(name)]
    if sweep_source is not None and not Path(name).is_absolute():
        candidates.append(sweep_source.parent / name)
    if CHECKOUT is not None:
        candidates.append(CHECKOUT / name)
    for candidate in candidates:
        if candidate.suffix in (".yaml", ".yml") and candidate.is_file():
            return candidate.resolve()
    try:
        return find_config("train", name).resolve()
    except ConfigError as err:
        raise ConfigError(err.message, source=str(sweep_source or "<dict>"), key="train_config", value=name,
                          expected=err.expected) from None


# -------------------------------------------------------------------------------------------- cells
@dataclass(frozen=True)
class Cell:
    """One combination of grid values and one seed.

    :param cell_id: folder name, e.g. ``003_K_overtake=2_K_goback=1_seed=0``.
    :param values: dotted grid key -> value.
    :param seed: training seed.
    :param overrides: ``key=value`` strings given to :func:`agents.training.train` (train_overrides, grid,
        seed).
    :param status: ``pending`` or ``invalid`` (its resolved train config failed validation).
    :param message: the validation error of an invalid cell.
    """

    cell_id: str
    index: int
    values: dict[str, Any]
    seed: int
    overrides: tuple[str, ...]
    status: str = "pending"
    message: str = ""


def short_names(keys: Sequence[str]) -> dict[str, str]:
    """Column name of each grid key: its last component, or the whole key when that is ambiguous."""
    last = [k.split(".")[-1] for k in keys]
    return {k: (s if last.count(s) == 1 and s not in METRIC_COLUMNS + RUN_COLUMNS + ("seed",) else k)
            for k, s in zip(keys, last, strict=True)}


def _fmt(value: Any) -> str:
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "-", text)[:40]


def make_cells(cfg: SweepConfig, train_data: Mapping[str, Any], train_source: str = "<dict>") -> list[Cell]:
    """The cells of ``cfg`` in grid order (last key fastest, seeds innermost), each with its resolved
    train config (``train_data`` + overrides) validated; a cell that fails validation is returned with
    ``status = invalid``."""
    from .factory import resolve_train_config

    keys = list(cfg.grid)
    names = short_names(keys)
    base = [f"{k}={json.dumps(v)}" for k, v in cfg.train_overrides.items()]
    cells = []
    combos = itertools.product(itertools.product(*cfg.grid.values()), cfg.seeds)
    for index, (combo, seed) in enumerate(combos):
        values = dict(zip(keys, combo, strict=True))
        named = "_".join(f"{names[k]}={_fmt(v)}" for k, v in values.items())
        cell_id = f"{index:03d}_{named}_seed={seed}"
        overrides = (*base, "progress_bar=false", *(f"{k}={json.dumps(v)}" for k, v in values.items()),
                     f"seed={seed}")
        status, message = "pending", ""
        try:
            resolve_train_config(train_data, list(overrides), source=f"{train_source} (sweep cell {cell_id})")
        except ConfigError as err:
            status, message = "invalid", str(err)
        cells.append(Cell(cell_id, index, values, int(seed), overrides, status, message))
    return cells


def work_order(cells: Sequence[Cell], seeds: Sequence[int]) -> list[Cell]:
    """``cells`` in the order they are run: seed-major (every grid point's first seed before any grid
    point's second), so a sweep stopped part-way, read with ``--report-only``, covers the whole grid
    with fewer seeds instead of part of the grid with all of them."""
    return sorted(cells, key=lambda c: (list(seeds).index(c.seed), c.index))


# ------------------------------------------------------------------------------------------- trials
def _log_attempt(cell_dir: Path, event: str, **extra: Any) -> None:
    cell_dir.mkdir(parents=True, exist_ok=True)
    with open(cell_dir / "attempts.jsonl", "a") as f:
        f.write(json.dumps({"event": event, "time": time.time(), "pid": os.getpid(), **extra}) + "\n")


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Write atomically (a result either exists completely or not at all)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2, default=str))
    tmp.replace(path)


def _base_row(cell: Cell, names: Mapping[str, str]) -> dict[str, Any]:
    row: dict[str, Any] = {"cell_id": cell.cell_id}
    row.update({names[k]: v for k, v in cell.values.items()})
    row["seed"] = cell.seed
    return row


def run_cell(cell: Cell, *, train_data: Mapping[str, Any], train_source: str, sweep_dir: Path,
             cfg: SweepConfig) -> dict[str, Any]:
    """Train and evaluate one cell in this process; writes and returns its result row.

    :param train_data: the train config mapping (the sweep's snapshot, the same for every cell).
    :param train_source: where it came from (named in errors and in the run's config.yaml).
    """
    import torch

    torch.set_num_threads(1)
    from .evaluate import evaluate_agent

    names = short_names(list(cfg.grid))
    cell_dir = sweep_dir / "cells" / cell.cell_id
    attempts = 1
    if (cell_dir / "attempts.jsonl").exists():
        attempts += sum('"start"' in line for line in (cell_dir / "attempts.jsonl").read_text().splitlines())
    _log_attempt(cell_dir, "start", attempt=attempts)
    try:
        for token in filter(None, os.environ.get(FAIL_ENV, "").split(",")):
            if token in cell.cell_id:
                raise RuntimeError(f"injected failure ({FAIL_ENV} contains {token!r})")
        from .training import train

        t0 = time.perf_counter()
        run_dir = train(dict(train_data), source=train_source, overrides=list(cell.overrides), out=cell_dir,
                        run_name="train", verbose=0, overwrite=True)  # a retried cell starts afresh
        train_wall = time.perf_counter() - t0
        train_metrics = json.loads((run_dir / "metrics.json").read_text())
        model = run_dir / ("best_model.zip" if cfg.eval_model == "best" else "model.zip")
        if not model.exists():
            model = run_dir / "model.zip"
        t1 = time.perf_counter()
        evaluation = evaluate_agent(str(model), episodes=cfg.eval_episodes, seed=cfg.eval_seed,
                                    out=cell_dir / "eval", plots=0, name=cell.cell_id, verbose=False)
        eval_wall = time.perf_counter() - t1
    except BaseException as err:
        _log_attempt(cell_dir, "error", attempt=attempts, message=f"{type(err).__name__}: {err}")
        raise
    summary = evaluation["summary"]
    row = _base_row(cell, names)
    row.update({m: summary[m]["mean"] for m in METRIC_COLUMNS if m in summary})
    row.update({"training_steps": int(train_metrics["trained_steps"]), "train_wall_s": train_wall,
                "eval_wall_s": eval_wall, "wall_s": train_wall + eval_wall,
                "steps_per_s": float(train_metrics["steps_per_s"]), "eval_episodes": cfg.eval_episodes,
                "went_back_n": summary.get("went_back", {}).get("n", 0), "attempts": attempts,
                "status": "ok", "message": ""})
    _write_json(cell_dir / "result.json", row)
    _log_attempt(cell_dir, "done", attempt=attempts)
    return row


def _trainable(config: dict[str, Any], *, cells: dict[str, dict[str, Any]], train_data: dict[str, Any],
               train_source: str, sweep_dir: str, sweep_cfg: dict[str, Any]) -> None:
    """Ray Tune function trainable: one cell (``config["cell"]`` is its id)."""
    import torch
    from ray import tune

    torch.set_num_threads(1)
    cfg = resolve_sweep_config(sweep_cfg)
    cell = Cell(**cells[config["cell"]])
    # What the training prints (a progress line every 5 %, ...) goes to the cell's log, not through Ray
    # to the driver, which prints one line per cell per interval from it (_progress_callback).
    log_path = Path(sweep_dir) / "cells" / cell.cell_id / CELL_LOG
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "a", buffering=1) as log, contextlib.redirect_stdout(log), \
            contextlib.redirect_stderr(log):
        import ray

        print(f"[sweep] cell {cell.cell_id} on Ray node {ray.get_runtime_context().get_node_id()} "
              f"({socket.gethostname()}, pid {os.getpid()})", flush=True)
        try:
            row = run_cell(cell, train_data=train_data, train_source=train_source, sweep_dir=Path(sweep_dir),
                           cfg=cfg)
        except BaseException:
            traceback.print_exc(file=log)
            raise
    numbers = {k: v for k, v in row.items() if isinstance(v, int | float) and not isinstance(v, bool)}
    tune.report({**numbers, "row_json": json.dumps(row, default=str)})


def _ray_init(address: str | None) -> None:
    import ray

    env_vars = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    if os.environ.get(FAIL_ENV):
        env_vars[FAIL_ENV] = os.environ[FAIL_ENV]
    if address:
        runtime_env: dict[str, Any] = {"env_vars": env_vars}
        if CHECKOUT is not None:  # installed: the nodes import their own installed copy
            runtime_env.update(working_dir=str(CHECKOUT),
                               excludes=[".git", ".venv", "runs", "docs", "*.zip", "*.mp4", "*.parquet"])
        ray.init(address=address, runtime_env=runtime_env, log_to_driver=True)
    else:
        if CHECKOUT is not None:
            path = [str(CHECKOUT), os.environ.get("PYTHONPATH")]
            env_vars["PYTHONPATH"] = os.pathsep.join(filter(None, path))
        _init_local_ray(num_cpus=os.cpu_count(), include_dashboard=False, runtime_env={"env_vars": env_vars},
                        log_to_driver=True, configure_logging=True, logging_level="WARNING")


def _init_local_ray(**kwargs: Any) -> None:
    """``ray.init`` of a new Ray on this machine only: every server it starts (GCS, raylet, object
    manager, agents, workers, the dashboard's head) listens on 127.0.0.1, none on the network.

    ``_node_ip_address="127.0.0.1"`` alone does not do it in Ray 2.60 (it is "resolved" to the
    machine's network address again, and the servers listen on every interface); Ray's single-machine
    mode (its default on macOS and Windows, ``ray_constants.ENABLE_RAY_CLUSTER = False``) keeps the
    loopback address. It is switched on only for this ``ray.init`` (a later ``--address`` in the same
    process detects its node address as usual), and the node address Ray took is checked.

    :raises ConfigError: Ray came up on another address (then it is shut down again).
    """
    import ray
    from ray._private import ray_constants
    from ray._private.worker import RayContext

    cluster_mode = ray_constants.ENABLE_RAY_CLUSTER
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        context = ray.init(address="local", _node_ip_address="127.0.0.1", dashboard_host="127.0.0.1",
                           **kwargs)
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = cluster_mode
    assert isinstance(context, RayContext)  # address="local": a driver of its own (not a Ray client)
    node_ip = context.address_info.get("node_ip_address")
    if node_ip != "127.0.0.1":
        ray.shutdown()
        raise ConfigError("the local Ray came up on an address reachable from the network, not the "
                          "loopback", key="node_ip_address", value=node_ip,
                          expected="127.0.0.1; use --no-ray, or --address for a cluster you set up")


def _start_reaper() -> Any:
    """The watcher of :mod:`agents.ray_reaper` (Linux): it ends this driver's Ray processes should the
    driver die without ``ray.shutdown()`` (SIGKILL). None elsewhere, or if it cannot be started."""
    import subprocess

    if not sys.platform.startswith("linux"):
        return None
    script = Path(__file__).with_name("ray_reaper.py")
    try:
        return subprocess.Popen([sys.executable, "-I", str(script), str(os.getpid())],
                                start_new_session=True, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    except OSError as err:
        print(f"[sweep] warning: cannot start {script.name} ({err}): should this driver be killed, Ray's "
              "processes may outlive it (`ray stop` ends them)", file=sys.stderr, flush=True)
        return None


def _stop_reaper(reaper: Any) -> None:
    if reaper is not None and reaper.poll() is None:
        reaper.kill()
        reaper.wait()


def _run_with_ray(todo: Sequence[Cell], cfg: SweepConfig, train: tuple[dict[str, Any], str], sweep_dir: Path,
                  address: str | None, verbose: int, progress_interval: float = PROGRESS_INTERVAL
                  ) -> dict[str, dict[str, Any]]:
    """Run ``todo`` as one Tune experiment; returns cell id -> error/interrupted rows for cells that did
    not finish (finished cells have their result.json). The driver prints one line per cell when it
    starts, fails or ends and one per running cell every ``progress_interval`` s
    (:func:`_progress_callback`); what the cells print goes to their ``train.log``."""
    import ray
    from ray import tune

    started_here = not ray.is_initialized()
    reaper = None
    if started_here:
        if not address:
            reaper = _start_reaper()  # before ray.init: Ray's processes are recorded from their start
        try:
            _ray_init(address)
        except BaseException:
            _stop_reaper(reaper)
            raise
    # ray.init replaces the SIGTERM handler by its own (a stack dump and abort, without ray.shutdown())
    previous_term = None
    if threading.current_thread() is threading.main_thread():
        previous_term = signal.signal(signal.SIGTERM, _sigterm_as_sigint)
    try:
        cells = {c.cell_id: dataclasses.asdict(c) for c in todo}
        trainable = tune.with_parameters(_trainable, cells=cells, train_data=train[0], train_source=train[1],
                                         sweep_dir=str(sweep_dir.resolve()), sweep_cfg=config_to_dict(cfg))
        trainable = tune.with_resources(trainable, {"cpu": cfg.cpus_per_trial})
        tuner = tune.Tuner(
            trainable,
            param_space={"cell": tune.grid_search([c.cell_id for c in todo])},
            tune_config=tune.TuneConfig(num_samples=1, reuse_actors=False),
            run_config=tune.RunConfig(
                name=f"tune_{time.strftime('%Y%m%d-%H%M%S')}",
                storage_path=str((sweep_dir / "ray").resolve()),
                failure_config=tune.FailureConfig(max_failures=cfg.max_failures), verbose=verbose,
                callbacks=[_progress_callback(sweep_dir, len(todo), cfg.max_failures, progress_interval)]),
        )
        results = tuner.fit()
        failed: dict[str, dict[str, Any]] = {}
        for i in range(len(results)):  # a ResultGrid is indexed, not iterable (to type checkers)
            result = results[i]
            cell_id = (result.config or {}).get("cell")
            if cell_id is None:  # a trial that never started (the sweep was interrupted): "not run"
                continue
            result_file = sweep_dir / "cells" / cell_id / "result.json"
            if result.error is None and result.metrics and "row_json" in result.metrics:
                if not result_file.exists():  # the trial ran on a node without this folder
                    _write_json(result_file, json.loads(result.metrics["row_json"]))
                continue
            if result_file.exists() and json.loads(result_file.read_text()).get("status") == "ok":
                continue
            message = "interrupted before it finished" if result.error is None else _error_text(result.error)
            failed[cell_id] = {"status": "error" if result.error is not None else "interrupted",
                               "message": message}
        _record_failures(failed, todo, cfg, sweep_dir)
        return failed
    finally:
        if started_here:
            ray.shutdown()
        _stop_reaper(reaper)
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous_term if previous_term is not None else signal.SIG_DFL)


def _last_line(path: Path, prefix: str) -> str | None:
    """The last line of the text file ``path`` that starts with ``prefix`` (None: none, or no file)."""
    try:
        with open(path, "rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - 8192))
            lines = f.read().decode("utf-8", "replace").splitlines()
    except OSError:
        return None
    return next((ln for ln in reversed(lines) if ln.startswith(prefix)), None)


def cell_progress(cell_dir: Path) -> str:
    """Where a running cell is, from the last ``[train]`` line of its ``train.log``: e.g. ``1020/2048
    steps, ep 14, return -129.57, success 0%, collision 43%``; ``trained, evaluating`` once the training
    is done; ``starting`` before its first line."""
    if not (cell_dir / CELL_LOG).is_file():  # not yet, or on a cluster node without this folder
        return "running (no log on this machine yet)"
    line = _last_line(cell_dir / CELL_LOG, "[train] ")
    if line is None:
        return "starting"
    text = line.removeprefix("[train] ")
    if text.startswith(("done:", "run directory:")):
        return "trained, evaluating"
    match = re.fullmatch(r"(\d+/\d+ steps) \{(.*)\}", text)
    if match:  # LiveStats' progress line: "N/T steps {'ep': '14', 'return': '-1.2', ...}"
        pairs = re.findall(r"'([^']*)': '([^']*)'", match.group(2))
        return ", ".join([match.group(1), *(f"{k} {v}" for k, v in pairs)])
    return text


def _progress_callback(sweep_dir: Path, total: int, max_failures: int, interval: float) -> Any:
    """A Ray Tune callback on the driver: one line per cell when it starts, fails (and is retried) or
    ends, and every ``interval`` seconds a count of the cells and one line per running cell
    (:func:`cell_progress`, read from its log; on a cluster node without this folder: its run time)."""
    from ray import tune

    def cell_of(trial: Any) -> str:
        return str((trial.config or {}).get("cell", trial))

    class CellProgress(tune.Callback):
        def __init__(self) -> None:
            self.t0 = time.monotonic()
            self.last = self.t0
            self.started: dict[str, float] = {}
            self.done = 0

        def _say(self, text: str) -> None:
            print(f"[sweep] {text}", flush=True)

        def on_trial_start(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            cell = cell_of(trial)
            self.started[cell] = time.monotonic()
            attempt = trial.num_failures + 1
            self._say(f"{cell}: started" + (f" (attempt {attempt} of {max_failures + 1})" if attempt > 1
                                            else ""))

        def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            cell = cell_of(trial)
            self.done += 1
            r = trial.last_result or {}
            rates = ", ".join(f"{k} {r[k]:.0%}" for k in ("success", "collision")
                              if isinstance(r.get(k), int | float) and math.isfinite(r[k]))
            took = time.monotonic() - self.started.get(cell, self.t0)
            self._say(f"{cell}: done in {took:.0f} s" + (f": {rates}" if rates else "")
                      + f" ({self.done}/{total})")

        def _failed(self, trial: Any, what: str) -> None:
            cell = cell_of(trial)
            message = ""
            with contextlib.suppress(OSError, ValueError):
                events = (sweep_dir / "cells" / cell / "attempts.jsonl").read_text().splitlines()
                message = json.loads(events[-1]).get("message", "") if events else ""
            self._say(f"{cell}: {what}" + (f": {message}" if message else "")
                      + f" (log: {sweep_dir / 'cells' / cell / CELL_LOG})")

        def on_trial_recover(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            self._failed(trial, f"failed, retried (attempt {trial.num_failures} of {max_failures + 1})")

        def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            self._failed(trial, f"failed after {trial.num_failures} attempt(s)")

        def on_step_end(self, iteration: int, trials: list, **info: Any) -> None:
            now = time.monotonic()
            if now - self.last < interval:
                return
            self.last = now
            running = [t for t in trials if t.status == "RUNNING"]
            pending = sum(t.status == "PENDING" for t in trials)
            self._say(f"{self.done}/{total} cells done, {len(running)} running, {pending} pending "
                      f"({now - self.t0:.0f} s)")
            for trial in running:
                cell = cell_of(trial)
                took = now - self.started.get(cell, now)
                self._say(f"{cell}: {cell_progress(sweep_dir / 'cells' / cell)} ({took:.0f} s)")

    return CellProgress()


def _error_text(error: BaseException) -> str:
    """The last meaningful line of a (possibly wrapped Ray) exception."""
    text = str(error).strip()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for line in reversed(lines):
        if re.match(r"^[A-Za-z_.]*(Error|Exception|Interrupt)\b", line):
            return line[:500]
    return (lines[-1] if lines else type(error).__name__)[:500]


def _run_in_process(todo: Sequence[Cell], cfg: SweepConfig, train: tuple[dict[str, Any], str], sweep_dir: Path
                    ) -> dict[str, dict[str, Any]]:
    """The same sweep without Ray, one cell after the other (``--no-ray``: debugging, no cluster)."""
    failed = {}
    for cell in todo:
        last = None
        for _ in range(cfg.max_failures + 1):
            try:
                run_cell(cell, train_data=train[0], train_source=train[1], sweep_dir=sweep_dir, cfg=cfg)
                last = None
                break
            except Exception as err:
                last = f"{type(err).__name__}: {err}"
                traceback.print_exc()
        if last is not None:
            failed[cell.cell_id] = {"status": "error", "message": last}
    _record_failures(failed, todo, cfg, sweep_dir)
    return failed


def _record_failures(failed: Mapping[str, Mapping[str, Any]], todo: Sequence[Cell], cfg: SweepConfig,
                     sweep_dir: Path) -> None:
    """result.json of the cells that did not finish (status error / interrupted; re-run by --resume)."""
    names = short_names(list(cfg.grid))
    for cell in todo:
        if cell.cell_id in failed:
            _write_json(sweep_dir / "cells" / cell.cell_id / "result.json",
                        {**_base_row(cell, names), **failed[cell.cell_id]})


# ------------------------------------------------------------------------------------------- report
#: Two-sided 95 % quantiles t(0.975, df) of Student's t, df = 1 .. 30.
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
         2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
         2.045, 2.042)


def t_quantile(df: int) -> float:
    """t(0.975, df): tabulated up to 30 degrees of freedom, then 1.96 + 2.4 / df (error < 0.002)."""
    if df < 1:
        return float("nan")
    return _T975[df - 1] if df <= len(_T975) else 1.959964 + 2.4 / df


#: Resamples of the hierarchical bootstrap of :func:`aggregate`.
BOOTSTRAP_RESAMPLES = 1000


def _ratio_bootstrap(groups: Sequence[tuple[np.ndarray, np.ndarray]], rng: np.random.Generator,
                     resamples: int = BOOTSTRAP_RESAMPLES) -> tuple[float, float, float]:
    """Σ num / Σ den over the episodes of every seed, with a 95 % percentile interval from a two-level
    bootstrap: resample the seeds, then the episodes within each resampled seed. ``groups`` holds one
    (num, den) pair of per-episode arrays per seed (den = 1 for a plain mean; for the go-back rate
    num = returns, den = manoeuvres). The interval of a rate stays inside [0, 1]."""
    groups = [(n, d) for n, d in groups if d.sum() > 0]
    if not groups:
        return float("nan"), float("nan"), float("nan")
    mean = sum(n.sum() for n, _ in groups) / sum(d.sum() for _, d in groups)
    if len(groups) == 1 and groups[0][0].size == 1:
        return float(mean), float("nan"), float("nan")
    totals = np.empty((resamples, 2))
    picks = rng.integers(0, len(groups), size=(resamples, len(groups)))
    sums = np.zeros((resamples, len(groups), 2))
    for g, (num, den) in enumerate(groups):
        draws = rng.integers(0, num.size, size=(resamples, num.size))
        sums[:, g, 0] = num[draws].sum(axis=1)
        sums[:, g, 1] = den[draws].sum(axis=1)
    totals = np.take_along_axis(sums, picks[:, :, None], axis=1).sum(axis=1)
    ratios = totals[:, 0] / np.where(totals[:, 1] > 0, totals[:, 1], np.nan)
    lo, hi = np.nanpercentile(ratios, [2.5, 97.5])
    return float(mean), float(lo), float(hi)


def _episode_arrays(episodes: Any, metric: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(num, den) per episode of ``metric`` from an ``episodes.csv`` frame (None if it has no column)."""
    if metric == "went_back" and {"returns_home", "manoeuvres"} <= set(episodes):
        den = episodes["manoeuvres"].to_numpy(dtype=float)
        num = np.minimum(episodes["returns_home"].to_numpy(dtype=float), den)
        return num, den
    if metric not in episodes:
        return None
    values = episodes[metric].to_numpy(dtype=float)
    ok = np.isfinite(values)
    return values[ok], np.ones(int(ok.sum()))


def aggregate(table: Any, keys: Sequence[str], metrics: Sequence[str],
              episodes: Mapping[str, Any] | None = None, seed: int = 0) -> Any:
    """Per combination of ``keys``: the number of seeds with status ok and, per metric, ``<m>_mean``,
    ``<m>_lo``, ``<m>_hi``, ``<m>_n``.

    With ``episodes`` (cell id -> its ``episodes.csv`` as a DataFrame) the metrics of the evaluation are
    pooled over all episodes of all seeds (the go-back rate as returns / manoeuvres with a pass) and
    their 95 % interval is a two-level percentile bootstrap over seeds and episodes (which keeps a rate
    inside [0, 1] and counts both the seed-to-seed and the episode-to-episode spread); ``n`` is then
    the number of episodes (manoeuvres for the go-back rate). Metrics without episodes (training
    throughput, ...) and tables without ``episodes`` get the mean over the seeds and a 95 % Student-t
    interval over them (NaN with one seed; clipped to [0, 1] for :data:`RATE_COLUMNS`).
    """
    import pandas as pd

    rng = np.random.default_rng(seed)
    ok = table[table["status"] == "ok"]
    rows = []
    for combo, group in table.groupby(list(keys), sort=False, dropna=False):
        combo = combo if isinstance(combo, tuple) else (combo,)
        good = ok.loc[ok.index.intersection(group.index)]
        row: dict[str, Any] = dict(zip(keys, combo, strict=True))
        row.update({"n_seeds": len(good), "n_failed": int((group["status"] != "ok").sum())})
        cell_episodes = [episodes[c] for c in good["cell_id"] if c in episodes] if episodes else []
        for m in metrics:
            pairs = [p for p in (_episode_arrays(e, m) for e in cell_episodes) if p is not None]
            if pairs and len(pairs) == len(good):
                mean, lo, hi = _ratio_bootstrap(pairs, rng)
                row.update({f"{m}_mean": mean, f"{m}_lo": lo, f"{m}_hi": hi,
                            f"{m}_n": int(sum(d.sum() for _, d in pairs))})
                continue
            values = (pd.to_numeric(good[m], errors="coerce").to_numpy(dtype=float) if m in good
                      else np.array([]))
            values = values[np.isfinite(values)]
            n = values.size
            mean = float(values.mean()) if n else float("nan")
            half = t_quantile(n - 1) * float(values.std(ddof=1)) / math.sqrt(n) if n > 1 else float("nan")
            lo, hi = mean - half, mean + half
            if m in RATE_COLUMNS and n > 1:  # a rate's interval is clipped to [0, 1]
                lo, hi = max(lo, 0.0), min(hi, 1.0)
            row.update({f"{m}_mean": mean, f"{m}_lo": lo, f"{m}_hi": hi, f"{m}_n": n})
        rows.append(row)
    return pd.DataFrame(rows)


def read_episodes(table: Any, sweep_dir: Path) -> dict[str, Any]:
    """cell id -> the evaluation's ``episodes.csv`` (DataFrame) of every cell that has one."""
    import pandas as pd

    out = {}
    for cell_id in table["cell_id"]:
        path = sweep_dir / "cells" / str(cell_id) / "eval" / "episodes.csv"
        if path.is_file():
            out[str(cell_id)] = pd.read_csv(path)
    return out


def build_table(cells: Sequence[Cell], cfg: SweepConfig, sweep_dir: Path,
                failed: Mapping[str, Mapping[str, Any]] | None = None) -> Any:
    """One row per cell (and seed): its result.json, or its status (invalid, error, ...) and message."""
    import pandas as pd

    names = short_names(list(cfg.grid))
    failed = failed or {}
    rows = []
    for cell in cells:
        result_file = sweep_dir / "cells" / cell.cell_id / "result.json"
        row = _base_row(cell, names)
        data = json.loads(result_file.read_text()) if result_file.exists() else None
        if cell.status == "invalid":
            row.update({"status": "invalid", "message": cell.message})
        elif cell.cell_id in failed:
            row.update(failed[cell.cell_id])
        elif data is not None:
            row.update(data)
        else:
            row.update({"status": "not run", "message": ""})
        row.update(_training_window(sweep_dir / "cells" / cell.cell_id / "train" / "metrics.json"))
        attempts_file = sweep_dir / "cells" / cell.cell_id / "attempts.jsonl"
        if attempts_file.exists() and cell.status != "invalid":
            row["attempts"] = sum('"start"' in ln for ln in attempts_file.read_text().splitlines())
        rows.append(row)
    columns = ["cell_id", *names.values(), "seed", *METRIC_COLUMNS, *RUN_COLUMNS, "status", "message"]
    table = pd.DataFrame(rows)
    for col in columns:
        if col not in table:
            table[col] = float("nan") if col not in ("status", "message") else ""
    table = table[columns]
    for key in names.values():  # mixed types (an invalid value) are written as text
        if table[key].map(type).nunique() > 1:
            table[key] = table[key].astype(str)
    return table


def _training_window(path: Path) -> dict[str, float]:
    """Return, overtake success and collision rate of the last training episodes (train.py's metrics.json:
    the stochastic policy at the end of training; rates as fractions)."""
    if not path.exists():
        return {}
    window = json.loads(path.read_text()).get("train_window", {})

    def number(text: Any) -> float:
        try:
            return float(str(text).rstrip("%")) / (100.0 if str(text).endswith("%") else 1.0)
        except ValueError:
            return float("nan")

    return {"train_return": number(window.get("return")), "train_success": number(window.get("success")),
            "train_collision": number(window.get("collision"))}


def write_report(table: Any, cfg: SweepConfig, report_dir: Path, plots: bool = True,
                 episodes: Mapping[str, Any] | None = None) -> dict[str, Path]:
    """table.csv/.parquet, aggregate.csv/.parquet and the figures under ``report_dir`` (intervals over
    seeds and episodes when the cells' ``episodes`` are given, see :func:`aggregate`)."""
    report_dir.mkdir(parents=True, exist_ok=True)
    keys = list(short_names(list(cfg.grid)).values())
    table.to_csv(report_dir / "table.csv", index=False)
    table.to_parquet(report_dir / "table.parquet", index=False)
    metrics = [m for m in METRIC_COLUMNS + RUN_COLUMNS if m in table]
    agg = aggregate(table, keys, metrics, episodes)
    agg.to_csv(report_dir / "aggregate.csv", index=False, float_format="%.6g")
    agg.to_parquet(report_dir / "aggregate.parquet", index=False)
    shown = [m for m in MARKDOWN_METRICS if m in table]
    (report_dir / "aggregate.md").write_text(format_markdown(agg, keys, shown, len(cfg.seeds),
                                                             bootstrap=bool(episodes)))
    out = {"table": report_dir / "table.csv", "aggregate": report_dir / "aggregate.csv"}
    if plots and (agg["n_seeds"] > 0).any():
        from .sweep_plots import plot_sweep

        interval = ("95 % bootstrap interval over seeds and episodes" if episodes
                    else "95 % t-interval over seeds")
        out.update(plot_sweep(agg, keys, list(cfg.metrics), report_dir / "figures", interval))
    return out


#: Columns of ``aggregate.md``.
MARKDOWN_METRICS = ("success", "went_back", "collision", "offroad", "time_in_oncoming", "passes_per_km",
                    "mean_speed", "return")


def format_markdown(agg: Any, keys: Sequence[str], metrics: Sequence[str], n_seeds: int,
                    bootstrap: bool = False) -> str:
    """Markdown table of the aggregate: per cell, ``mean [lo, hi]`` (95 % interval, see :func:`aggregate`)."""
    how = ("pooled over the episodes of all seeds [95 % bootstrap interval over seeds and episodes]"
           if bootstrap else f"mean over the seeds [95 % Student-t interval over the {n_seeds} seed(s)]")
    lines = [f"{how[0].upper() + how[1:]}; n = seeds with status ok.\n",
             "| " + " | ".join([*keys, "n", *metrics]) + " |",
             "|" + "---|" * (len(keys) + 1 + len(metrics))]
    for _, r in agg.iterrows():
        cells = [str(r[k]) for k in keys] + [str(int(r["n_seeds"]))]
        for m in metrics:
            mean, lo, hi = r[f"{m}_mean"], r[f"{m}_lo"], r[f"{m}_hi"]
            text = "–" if not math.isfinite(mean) else f"{mean:.2f}"
            if math.isfinite(mean) and math.isfinite(lo):
                text += f" [{lo:.2f}, {hi:.2f}]"
            cells.append(text)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def format_summary(agg: Any, keys: Sequence[str], metrics: Sequence[str], n_seeds: int) -> str:
    """Plain-text table: per cell, mean [95 % t-interval over seeds] of ``metrics``."""
    head = [*keys, "n", *metrics]
    lines = ["  ".join(f"{h:>22}" if i >= len(keys) + 1 else f"{h:>12}" for i, h in enumerate(head))]
    for _, r in agg.iterrows():
        cells = [f"{r[k]!s:>12}" for k in keys] + [f"{int(r['n_seeds']):>12}"]
        for m in metrics:
            mean, lo, hi = r.get(f"{m}_mean"), r.get(f"{m}_lo"), r.get(f"{m}_hi")
            text = "–" if mean is None or not math.isfinite(mean) else (
                f"{mean:.3g}" + (f" [{lo:.3g}, {hi:.3g}]" if math.isfinite(lo) else ""))
            cells.append(f"{text:>22}")
        lines.append("  ".join(cells))
    return (f"mean over seeds [95 % Student-t interval over the {n_seeds} seed(s)]\n") + "\n".join(lines)


# ------------------------------------------------------------------------------------------- driver
#: The train config as it was when the sweep started (in the sweep folder).
SNAPSHOT = "train_config.yaml"


def _snapshot(cfg: SweepConfig, train_path: Path, sweep_dir: Path, resume: bool
              ) -> tuple[dict[str, Any], str]:
    """The train config every cell trains from: for a new sweep, ``train_path`` with its env config
    resolved completely (:func:`_freeze_env_config`); on ``resume``, the snapshot in the sweep folder
    (an edit of the train or env config files since then does not mix two configs in one sweep). A
    resume with a different sweep config is refused."""
    snapshot = sweep_dir / SNAPSHOT
    if resume and (sweep_dir / "sweep.yaml").exists():
        stored = yaml.safe_load((sweep_dir / "sweep.yaml").read_text()) or {}
        current = yaml.safe_load(yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
        differ = sorted(k for k in set(stored) | set(current)
                        if k not in ("metrics",) and stored.get(k) != current.get(k))
        if differ:
            raise ConfigError("--resume with a different sweep config than the one this sweep was started "
                              "with (differing keys: " + ", ".join(differ) + "); use a new --out",
                              source=str(sweep_dir / "sweep.yaml"))
    if resume and snapshot.exists():
        data = load_yaml(snapshot)
        if _freeze_env_config(_layered_train(train_path)) != data:
            print(f"[sweep] note: {train_path} changed since the sweep started; resuming from the snapshot "
                  f"{snapshot}", file=sys.stderr, flush=True)
        return data, f"{train_path} (snapshot {snapshot})"
    return _freeze_env_config(_layered_train(train_path)), str(train_path)


def _layered_train(train_path: Path) -> dict[str, Any]:
    """The train config of ``train_path`` with its base merged in (every key: a later edit of the base
    does not reach the later cells)."""
    data, _ = read_layered("train", train_path)
    return {**data, "extends": None}


def _freeze_env_config(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with its ``env_config`` replaced by the complete env config it resolves to now (the
    scenario files' values included), so that an edit of configs/env/*.yaml during the sweep does not
    reach the later cells either. Left as is when it does not resolve (the cells report why)."""
    from .factory import env_config_of, resolve_train_config

    try:
        full = config_to_dict(env_config_of(resolve_train_config(data)))
    except ConfigError:
        return data
    return {**data, "env_config": full}


def run_sweep(cfg: SweepConfig, *, source: Path | None = None, out: str | Path | None = None,
              address: str | None = None, resume: bool = False, use_ray: bool = True,
              report_dir: str | Path | None = None, plots: bool = True, verbose: int = 0,
              run: bool = True, progress_interval: float = PROGRESS_INTERVAL) -> dict[str, Any]:
    """Run (or resume) a sweep; see the module docstring.

    :param cfg: the validated sweep config.
    :param source: the sweep config file (relative ``train_config`` paths are looked up beside it).
    :param out: the sweep folder (default ``runs/sweep/<config name>``).
    :param address: a Ray cluster address (default: start Ray locally on this machine's cores).
    :param resume: reuse an existing sweep folder, skipping the cells whose result is ok.
    :param use_ray: False runs the cells one after the other in this process (no Ray).
    :param report_dir: where the table, aggregate and figures go (default ``<sweep dir>/report``).
    :param plots: draw the figures.
    :param verbose: Ray Tune's own output (0: none, the driver's lines of :func:`_progress_callback`
        only; 1: its status table and each trial's result; 2: every reported result).
    :param progress_interval: seconds between two progress lines of a running cell (on Ray).
    :param run: False trains nothing: the report is rebuilt from the cells finished so far (the others
        are ``not run``); implies ``resume``.
    :returns: ``{"sweep_dir", "table" (DataFrame), "aggregate" (DataFrame), "report" (paths), "counts",
        "interrupted"}`` (``interrupted``: Ray Tune was stopped by SIGINT / SIGTERM while cells ran).
    :raises ConfigError: for a bad train config reference, or an existing sweep folder without ``resume``.
    """
    train_path = _train_config_path(cfg, source)
    default_dir = (CHECKOUT or Path()) / "runs" / "sweep" / (source.stem if source else "sweep")
    sweep_dir = check_writable_dir(Path(out) if out is not None else default_dir, flag="--out")
    if report_dir is not None:
        check_writable_dir(report_dir, flag="--report-dir")
    t_start = time.perf_counter()
    resume = resume or not run
    if (sweep_dir / "cells").exists() and any((sweep_dir / "cells").iterdir()) and not resume:
        raise ConfigError("the sweep folder already holds results; pass --resume to finish it or --out to "
                          "start a new one", source=str(sweep_dir))
    train_data, train_source = _snapshot(cfg, train_path, sweep_dir, resume)
    cells = make_cells(cfg, train_data, train_source)  # every cell validated before anything runs
    invalid = [c for c in cells if c.status == "invalid"]
    for cell in invalid:
        print(f"[sweep] invalid cell {cell.cell_id}: {cell.message}", file=sys.stderr, flush=True)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    (sweep_dir / "sweep.yaml").write_text(
        f"# resolved sweep config (source: {source}; train config: {train_path})\n"
        + yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    if not (sweep_dir / SNAPSHOT).exists():
        (sweep_dir / SNAPSHOT).write_text(f"# snapshot of {train_path} taken when the sweep started, its "
                                          "env_config resolved completely; every cell (and --resume) "
                                          "trains from it\n"
                                          + yaml.safe_dump(train_data, sort_keys=False))
    done = set()
    for cell in cells:
        result_file = sweep_dir / "cells" / cell.cell_id / "result.json"
        if cell.status != "invalid" and result_file.exists() and \
                json.loads(result_file.read_text()).get("status") == "ok":
            done.add(cell.cell_id)
    todo = work_order([c for c in cells if c.status != "invalid" and c.cell_id not in done], cfg.seeds)
    if not run:
        todo = []
    print(f"[sweep] {len(cells)} cells ({' x '.join(str(len(v)) for v in cfg.grid.values())} grid x "
          f"{len(cfg.seeds)} seed(s)): {len(done)} already done, {len(invalid)} invalid, {len(todo)} to run "
          f"-> {sweep_dir}", flush=True)
    failed: dict[str, dict[str, Any]] = {}
    if todo:
        if use_ray:
            failed = _run_with_ray(todo, cfg, (train_data, train_source), sweep_dir, address, verbose,
                                   progress_interval)
        else:
            failed = _run_in_process(todo, cfg, (train_data, train_source), sweep_dir)
    table = build_table(cells, cfg, sweep_dir, failed)
    episodes = read_episodes(table[table["status"] == "ok"], sweep_dir)
    report = write_report(table, cfg, Path(report_dir) if report_dir else sweep_dir / "report", plots=plots,
                          episodes=episodes)
    keys = list(short_names(list(cfg.grid)).values())
    agg = aggregate(table, keys, [m for m in METRIC_COLUMNS + RUN_COLUMNS if m in table], episodes)
    counts = table["status"].value_counts().to_dict()
    shown = [m for m in ("success", "went_back", "collision", "time_in_oncoming") if m in table]
    print("\n" + format_summary(agg, keys, shown, len(cfg.seeds)))
    for _, r in table[~table["status"].isin(["ok", "not run"])].iterrows():
        print(f"[sweep] {r['cell_id']}: {r['status']}: {r['message']}")
    if counts.get("not run"):
        print(f"[sweep] {counts['not run']} cell(s) not run yet (--resume runs them)")
    print(f"\n[sweep] {counts} in {time.perf_counter() - t_start:.0f} s; table {report['table']}, aggregate "
          f"{report['aggregate']}" + (f", figures {report['aggregate'].parent / 'figures'}" if len(report) > 2
                                      else ""), flush=True)
    interrupted = any(f.get("status") == "interrupted" for f in failed.values())
    return {"sweep_dir": sweep_dir, "table": table, "aggregate": agg, "report": report, "counts": counts,
            "interrupted": interrupted}


def _sigterm_as_sigint(signum: int, frame: Any) -> None:
    """SIGTERM handled as SIGINT: during ``tuner.fit`` Ray Tune's graceful stop (the trials are stopped,
    a second signal stops at once), elsewhere ``KeyboardInterrupt``; either way the ``finally`` of
    :func:`_run_with_ray` shuts Ray down, which the default action of SIGTERM would skip."""
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler):
        handler(signal.SIGINT, frame)
    else:  # SIGINT ignored (a background job) or Ray's C handler: stop all the same
        raise KeyboardInterrupt


def _seconds(text: str) -> float:
    """argparse type: a number of seconds > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not value > 0 or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a number of seconds > 0, got {text}")
    return value


def main(argv: list[str] | None = None) -> int:
    startup_done()
    doc_keys = "\n".join(f"  {f.name:<16} {f.metadata.get('doc', '')}"
                         for f in dataclasses.fields(SweepConfig))
    parser = argparse.ArgumentParser(
        prog="python -m agents.sweep", formatter_class=argparse.RawDescriptionHelpFormatter,
        description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[1]
        + "\n\nKeys of a sweep config:\n" + doc_keys,
        epilog="Outputs: <sweep dir>/cells/<cell>/ (train/ run dir, eval/, result.json, attempts.jsonl, "
               f"{CELL_LOG}: what the cell printed, on Ray), "
               "<sweep dir>/report/ (table.csv/.parquet, aggregate.csv/.parquet, figures/*.png), "
               "<sweep dir>/ray/ (Ray Tune's experiment folders).\nExit status: 0 when every cell is ok, "
               "1 when some are invalid/failed/not run, 2 on a configuration error or an unwritable "
               "--out, 130 when interrupted (SIGINT/SIGTERM: Ray Tune stops the trials, Ray is shut "
               "down; a local Ray listens on 127.0.0.1 only, and a watcher ends its processes should "
               "the driver be killed).")
    parser.add_argument("--config", default=None,
                        help="sweep config: a YAML path or a name under configs/sweep/ (default: default)")
    parser.add_argument("--smoke", action="store_true",
                        help="shorthand for --config smoke (2 x 2 x 1, tiny budgets)")
    parser.add_argument("--address", default=None,
                        help="Ray cluster address (e.g. ray://head:10001 or auto); default: start Ray "
                             "locally on this machine's cores")
    parser.add_argument("--resume", action="store_true",
                        help="continue the sweep in --out: skip cells whose result is ok, re-run the others")
    parser.add_argument("--report-only", action="store_true",
                        help="train nothing: rebuild the report of the sweep in --out from the cells "
                             "finished so far (e.g. while it runs, or after stopping it part-way)")
    parser.add_argument("--out", default=None, help="sweep folder (default runs/sweep/<config name>)")
    parser.add_argument("--report-dir", default=None, help="folder of the table, aggregate and figures "
                                                          "(default <sweep dir>/report)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a sweep key: eval_episodes=20, seeds=[0,1,2], "
                             "grid.env_config.reward.K_goback=[0,2], train_overrides.total_timesteps=100000")
    parser.add_argument("--no-ray", action="store_true", help="run the cells one by one in this process")
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    parser.add_argument("--verbose", type=int, default=0,
                        help="Ray Tune's own output 0-2 (default 0: only the sweep's lines, one per cell "
                             "when it starts or ends and one per running cell every --progress-interval; "
                             "1: also Tune's status tables and trial results)")
    parser.add_argument("--progress-interval", type=_seconds, default=PROGRESS_INTERVAL, metavar="SECONDS",
                        help=f"seconds between two progress lines of a running cell (default "
                             f"{PROGRESS_INTERVAL:.0f}); each cell's own log is cells/<cell>/{CELL_LOG}")
    args = parser.parse_args(argv)
    previous_term = None
    if threading.current_thread() is threading.main_thread():
        previous_term = signal.signal(signal.SIGTERM, _sigterm_as_sigint)
    try:
        cfg, source = load_sweep_config("smoke" if args.smoke else (args.config or "default"), args.overrides)
        result = run_sweep(cfg, source=source, out=args.out, address=args.address, resume=args.resume,
                           use_ray=not args.no_ray, report_dir=args.report_dir, plots=not args.no_plots,
                           verbose=args.verbose, run=not args.report_only,
                           progress_interval=args.progress_interval)
    except OutputDirError as err:  # an unwritable --out or --report-dir, before anything runs
        print(f"{parser.prog}: {err}", file=sys.stderr)
        return 2
    except ConfigError as err:
        print(f"agents.sweep: configuration error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted; the cells finished so far are kept: --resume runs the others, "
              "--report-only reports them", file=sys.stderr)
        return 130
    finally:
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
    if result["interrupted"]:  # Ray Tune stopped gracefully on SIGINT / SIGTERM; the report is written
        done = result["counts"].get("ok", 0)
        print(f"{parser.prog}: interrupted with {done} of {sum(result['counts'].values())} cells done "
              f"(Ray shut down); --resume --out {result['sweep_dir']} runs the others", file=sys.stderr)
        return 130
    return 0 if set(result["counts"]) == {"ok"} else 1


if __name__ == "__main__":
    # Run the imported module, not __main__: Ray pickles the trainable by reference to agents.sweep.
    from .sweep import main as _main

    sys.exit(_main())
