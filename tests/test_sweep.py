"""agents.sweep: the smoke grid end to end on Ray, kill and resume, invalid and failing cells, config errors.

The Ray tests run ``python -m agents.sweep`` in a subprocess on the smoke config with budgets cut down
further (512 steps, 5 s episodes, 2 evaluation episodes); each takes well under a minute on 2 cores.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from agents import sweep
from overtake_env.config import ConfigError, load_yaml, read_layered

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--set", "train_overrides.total_timesteps=512", "--set", "train_overrides.algo_kwargs.n_steps=128",
        "--set", "train_overrides.env_config.episode.duration=5.0", "--set", "eval_episodes=2",
        "--verbose", "0", "--no-plots"]


def run_cli(*args: str, env: dict[str, str] | None = None, timeout: float = 900
            ) -> subprocess.CompletedProcess:
    """``python -m agents.sweep *args`` from the repository root (no injected failures unless ``env``).
    The timeout only guards against a hang: the smoke sweep takes about 2.5 min beside one training on
    this 2-core machine and went past 5 min with the whole suite and a training beside it."""
    full_env = {k: v for k, v in os.environ.items() if k != sweep.FAIL_ENV}
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "agents.sweep", *args], cwd=ROOT, env=full_env,
                          capture_output=True, text=True, timeout=timeout)


def attempts(cell_dir: Path) -> list[str]:
    path = cell_dir / "attempts.jsonl"
    return [json.loads(line)["event"] for line in path.read_text().splitlines()] if path.exists() else []


def kill_session(sid: int) -> None:
    """SIGKILL every process of session ``sid`` (Ray's workers have their own process groups)."""
    for _ in range(3):
        pids = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid:  # field 6 of /proc/<pid>/stat: the session id
                pids.append(int(stat.parent.name))
        if not pids:
            return
        for pid in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        time.sleep(0.5)


@pytest.fixture(scope="module")
def smoke_sweep(tmp_path_factory) -> Path:
    """The smoke grid (2 x 2 x 1), run once on a local Ray for the tests below."""
    out = tmp_path_factory.mktemp("sweep") / "smoke"
    proc = run_cli("--smoke", "--out", str(out), "--progress-interval", "4", *TINY[:-1])  # with the figures
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (out.parent / "driver.log").write_text(proc.stdout + proc.stderr)  # for the test of the log
    return out


# --------------------------------------------------------------------------------------- end to end
def test_smoke_grid_writes_table_aggregate_and_figures(smoke_sweep):
    table = pd.read_csv(smoke_sweep / "report" / "table.csv")
    assert len(table) == 4
    assert sorted(zip(table["K_overtake"], table["K_goback"], strict=True)) == [
        (0.5, 0.0), (0.5, 3.0), (5.0, 0.0), (5.0, 3.0)]
    expected = {"cell_id", "K_overtake", "K_goback", "seed", *sweep.METRIC_COLUMNS, "training_steps",
                "train_wall_s", "eval_wall_s", "wall_s", "status", "message"}
    assert expected <= set(table.columns)
    assert (table["status"] == "ok").all()
    assert (table["training_steps"] >= 512).all()
    assert (table["eval_episodes"] == 2).all()
    assert table[["success", "collision", "time_in_oncoming", "mean_speed", "return"]].notna().all().all()
    parquet = pd.read_parquet(smoke_sweep / "report" / "table.parquet")
    assert list(parquet.columns) == list(table.columns) and len(parquet) == 4
    agg = pd.read_csv(smoke_sweep / "report" / "aggregate.csv")
    assert len(agg) == 4 and (agg["n_seeds"] == 1).all()
    assert {"success_mean", "success_lo", "success_hi", "went_back_mean", "time_in_oncoming_hi"} <= set(agg)
    # one seed: the interval is the bootstrap over its episodes, inside [0, 1]
    assert ((agg["success_lo"] >= 0) & (agg["success_lo"] <= agg["success_mean"])
            & (agg["success_mean"] <= agg["success_hi"]) & (agg["success_hi"] <= 1)).all()
    for name in ("vs_K_overtake.png", "vs_K_goback.png", "heatmaps.png"):
        assert (smoke_sweep / "report" / "figures" / name).stat().st_size > 5000
    for cell in (smoke_sweep / "cells").iterdir():
        assert attempts(cell) == ["start", "done"]
        assert (cell / "train" / "model.zip").is_file() and (cell / "eval" / "episodes.csv").is_file()


def test_the_driver_log_has_one_line_per_cell_per_interval_and_the_cells_keep_their_own(smoke_sweep):
    """Issue 14, item 8: nothing the trials print comes through Ray (before: the training's progress
    line 20 times per cell, Ray's "[repeated Nx across cluster]", Tune's flush warnings and tables,
    355 lines for the smoke sweep); the driver prints a cell's start and end and, every interval, one
    line per running cell; each cell's training log is in its folder."""
    log = (smoke_sweep.parent / "driver.log").read_text().splitlines()
    cells = sorted(p.name for p in (smoke_sweep / "cells").iterdir())
    assert not [ln for ln in log if "_trainable pid=" in ln or "repeated" in ln or "'flush'" in ln
                or "steps {" in ln]
    for cell in cells:
        mine = [ln for ln in log if ln.startswith(f"[sweep] {cell}: ")]
        assert sum(ln.endswith(": started") for ln in mine) == 1
        assert sum(": done in " in ln for ln in mine) == 1
        # between two interval headers ("k/4 cells done, ..."), a cell has at most one line
        block: list[str] = []
        for ln in log:
            if " cells done, " in ln:
                assert sum(f"[sweep] {cell}: " in b and "started" not in b and "done in" not in b
                           for b in block) <= 1, block
                block = []
            else:
                block.append(ln)
        own = (smoke_sweep / "cells" / cell / sweep.CELL_LOG).read_text()
        assert own.count("/512 steps {") >= 10 and "[train] run directory:" in own
    progress = [ln for ln in log if " steps, ep " in ln]
    assert progress, log  # 4 s intervals: some cell was caught training
    intervals = sum(" cells done, " in ln for ln in log)
    for cell in cells:  # started, done, and at most one line per interval
        assert sum(ln.startswith(f"[sweep] {cell}: ") for ln in log) <= 2 + intervals


@pytest.mark.slow
def test_smoke_sweep_through_address_runs_on_the_other_node_of_a_two_node_cluster(tmp_path):
    """Issue 14, item 9: a two-node local Ray cluster (``ray.cluster_utils.Cluster``) whose head has no
    CPU, so that every cell has to run on the second node; the sweep joins it through ``--address``
    (the repository shipped as the job's working_dir) and every cell trains, is evaluated and is
    reported as on the local Ray."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    try:
        worker = cluster.add_node(num_cpus=2)
        cluster.wait_for_nodes()
        out = tmp_path / "smoke"
        proc = run_cli("--smoke", "--out", str(out), "--address", cluster.address, *TINY, timeout=900)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        table = pd.read_csv(out / "report" / "table.csv")
        assert len(table) == 4 and (table["status"] == "ok").all()
        assert table[["success", "collision", "return"]].notna().all().all()
        for cell in (out / "cells").iterdir():
            assert attempts(cell) == ["start", "done"]
            log = (cell / sweep.CELL_LOG).read_text()
            assert f"on Ray node {worker.node_id}" in log, log[:500]
            assert cluster.head_node.node_id not in log
    finally:
        cluster.shutdown()


def test_cell_progress_reads_the_last_training_line(tmp_path):
    assert sweep.cell_progress(tmp_path) == "running (no log on this machine yet)"
    (tmp_path / sweep.CELL_LOG).write_text("")
    assert sweep.cell_progress(tmp_path) == "starting"
    (tmp_path / sweep.CELL_LOG).write_text(
        "[train] PPO on overtake/Rural-v0, 1 env(s), 2048 steps -> x\n"
        "[train] 1020/2048 steps {'ep': '14', 'return': '-129.57', 'success': '0%', 'collision': '43%'}\n"
        "some warning\n")
    assert sweep.cell_progress(tmp_path) == ("1020/2048 steps, ep 14, return -129.57, success 0%, "
                                             "collision 43%")
    with open(tmp_path / sweep.CELL_LOG, "a") as f:
        f.write("[train] done: 2048 steps in 8 s\n")
    assert sweep.cell_progress(tmp_path) == "trained, evaluating"


def test_existing_sweep_folder_without_resume_is_refused(smoke_sweep):
    proc = run_cli("--smoke", "--out", str(smoke_sweep), *TINY)
    assert proc.returncode == 2
    assert "--resume" in proc.stderr


def test_resume_reruns_only_the_unfinished_cells(smoke_sweep):
    """A sweep interrupted after two of four cells (simulated: their results removed) is resumed: the two
    finished cells are not trained again, the two others are trained once more."""
    cells = sorted((smoke_sweep / "cells").iterdir())
    unfinished = {cells[1].name, cells[3].name}
    for name in unfinished:
        (smoke_sweep / "cells" / name / "result.json").unlink()
    proc = run_cli("--smoke", "--out", str(smoke_sweep), "--resume", *TINY)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "2 already done, 0 invalid, 2 to run" in proc.stdout
    for cell in cells:
        expected = ["start", "done", "start", "done"] if cell.name in unfinished else ["start", "done"]
        assert attempts(cell) == expected, cell.name
    table = pd.read_csv(smoke_sweep / "report" / "table.csv")
    assert len(table) == 4 and (table["status"] == "ok").all()
    again = run_cli("--smoke", "--out", str(smoke_sweep), "--resume", *TINY)  # nothing left: no Ray at all
    assert again.returncode == 0 and "4 already done" in again.stdout and "0 to run" in again.stdout


def test_resume_with_a_different_sweep_config_is_refused(smoke_sweep):
    proc = run_cli("--smoke", "--out", str(smoke_sweep), "--resume", *TINY, "--set", "eval_episodes=3")
    assert proc.returncode == 2
    assert "different sweep config" in proc.stderr and "eval_episodes" in proc.stderr


def test_cells_train_from_a_snapshot_of_the_train_config(tmp_path):
    """An edit of the train config file after the sweep started does not reach a resumed cell."""
    train_file = tmp_path / "train.yaml"
    train_file.write_text((ROOT / "configs" / "train" / "ppo_rural_bc.yaml").read_text())
    data = {**load_yaml(ROOT / "configs" / "sweep" / "smoke.yaml"), "train_config": str(train_file),
            "grid": {"env_config.reward.K_overtake": [1.0]}, "eval_episodes": 1}
    cfg = sweep.resolve_sweep_config(data, ["train_overrides.total_timesteps=256",
                                            "train_overrides.algo_kwargs.n_steps=128",
                                            "train_overrides.env_config.episode.duration=3.0"])
    out = tmp_path / "sweep"
    first = sweep.run_sweep(cfg, out=out, use_ray=False, plots=False, verbose=0)
    assert first["counts"] == {"ok": 1}
    snapshot = load_yaml(out / sweep.SNAPSHOT)
    original, _ = read_layered("train", train_file)  # the file over configs/train/base.yaml: every key
    assert {k: v for k, v in snapshot.items() if k not in ("env_config", "extends")} == {
        k: v for k, v in original.items() if k != "env_config"}
    assert snapshot["extends"] is None and "stats_window" in snapshot  # later base edits do not reach it
    assert {"road", "traffic", "reward", "action"} <= set(snapshot["env_config"])  # the scenario, frozen
    cell = next((out / "cells").iterdir())
    (cell / "result.json").unlink()
    train_file.write_text(train_file.read_text().replace("algo: ppo", "algo: nonsense"))
    again = sweep.run_sweep(cfg, out=out, resume=True, use_ray=False, plots=False, verbose=0)
    assert again["counts"] == {"ok": 1}  # trained from the snapshot, not from the edited (broken) file
    assert "algo: ppo" in (cell / "train" / "config.yaml").read_text()
    assert attempts(cell) == ["start", "done", "start", "done"]


@pytest.mark.slow
def test_killed_sweep_resumes_and_trains_every_cell_exactly_once(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "agents.sweep", "--smoke", "--out", str(out), *TINY],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 240
    try:
        while not list(out.glob("cells/*/result.json")):
            assert proc.poll() is None, "the sweep ended before the first result"
            assert time.monotonic() < deadline, "no cell finished in time"
            time.sleep(0.2)
    finally:
        kill_session(proc.pid)  # the driver and every Ray process it started (one session)
        proc.wait(timeout=60)
    finished = {p.parent.name for p in out.glob("cells/*/result.json")}
    assert 1 <= len(finished) < 4
    # --report-only trains nothing and reports the finished cells, the others as not run
    report = run_cli("--smoke", "--out", str(out), "--report-only", *TINY)
    assert report.returncode == 1, report.stdout[-3000:] + report.stderr[-3000:]
    table = pd.read_csv(out / "report" / "table.csv")
    assert sorted(table.loc[table["status"] == "ok", "cell_id"]) == sorted(finished)
    assert set(table.loc[table["status"] != "ok", "status"]) <= {"not run", "interrupted"}
    assert table.loc[table["status"] == "ok", "success"].notna().all()
    assert all(attempts(out / "cells" / name)[-1] == "done" for name in finished)
    resumed = run_cli("--smoke", "--out", str(out), "--resume", *TINY)
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
    assert f"{len(finished)} already done" in resumed.stdout
    cells = sorted((out / "cells").iterdir())
    assert len(cells) == 4
    for cell in cells:
        events = attempts(cell)
        assert events.count("done") == 1, (cell.name, events)  # trained to the end exactly once
        if cell.name in finished:
            assert events == ["start", "done"]  # not touched by the resume
    table = pd.read_csv(out / "report" / "table.csv")
    assert len(table) == 4 and (table["status"] == "ok").all()


def test_invalid_cell_is_reported_before_training_and_a_failing_cell_does_not_stop_the_others(tmp_path):
    out = tmp_path / "bad"
    proc = run_cli("--smoke", "--out", str(out),
                   "--set", "grid={env_config.reward.K_overtake: [0.5, abc, 5.0]}",
                   "--set", "max_failures=1", *TINY, env={sweep.FAIL_ENV: "K_overtake=5"})
    assert proc.returncode == 1, proc.stdout[-3000:] + proc.stderr[-3000:]
    # the invalid cell is named, with key and value, before Ray starts anything
    first_line = proc.stderr.splitlines()[0]
    assert "invalid cell 001_K_overtake=abc_seed=0" in first_line
    assert "env_config.reward.K_overtake = 'abc'" in first_line and "a number" in first_line
    assert "1 invalid, 2 to run" in proc.stdout
    assert not (out / "cells" / "001_K_overtake=abc_seed=0").exists()  # never trained
    table = pd.read_csv(out / "report" / "table.csv").set_index("cell_id")
    assert list(table.index) == ["000_K_overtake=0.5_seed=0", "001_K_overtake=abc_seed=0",
                                 "002_K_overtake=5_seed=0"]
    assert table.loc["000_K_overtake=0.5_seed=0", "status"] == "ok"
    assert table.loc["001_K_overtake=abc_seed=0", "status"] == "invalid"
    assert "K_overtake" in table.loc["001_K_overtake=abc_seed=0", "message"]
    failing = table.loc["002_K_overtake=5_seed=0"]
    assert failing["status"] == "error" and "injected failure" in failing["message"]
    assert failing["attempts"] == 2  # retried once (max_failures = 1), then reported
    assert attempts(out / "cells" / "002_K_overtake=5_seed=0") == ["start", "error", "start", "error"]


# ------------------------------------------------------------------------------------ config, no Ray
def test_sweep_config_errors_name_file_key_and_value(tmp_path):
    bad = tmp_path / "bad.yaml"

    def write(**change: str) -> None:
        lines = {"train_config": "ppo_rural_meta", "grid": "{env_config.reward.K_goback: [0, 1]}",
                 "seeds": "[0]", **change}
        bad.write_text("".join(f"{k}: {v}\n" for k, v in lines.items() if v is not None))

    write(seeds=None, seedz="[0]")
    with pytest.raises(ConfigError, match=r"bad.yaml.*seedz.*did you mean 'seeds'"):
        sweep.load_sweep_config(bad)
    write(grid="{env_config.reward.K_goback: 3}")
    with pytest.raises(ConfigError, match=r"grid.env_config.reward.K_goback = 3.*non-empty list"):
        sweep.load_sweep_config(bad)
    write(metrics="[succes]")
    with pytest.raises(ConfigError, match=r"metrics = 'succes'.*unknown metric"):
        sweep.load_sweep_config(bad)
    write(train_config="no_such_config")
    cfg, path = sweep.load_sweep_config(bad)
    with pytest.raises(ConfigError, match=r"train_config = 'no_such_config'"):
        sweep.run_sweep(cfg, source=path, out=tmp_path / "never")
    assert not (tmp_path / "never").exists()
    # an empty file is no sweep (it used to run the whole default grid): the three keys are its own
    bad.write_text("# empty\n")
    with pytest.raises(ConfigError, match="missing required key") as err:
        sweep.load_sweep_config(bad)
    assert err.value.key == "train_config"


def test_cells_run_seed_major_so_a_partial_sweep_covers_the_grid():
    cfg = sweep.resolve_sweep_config(load_yaml(ROOT / "configs" / "sweep" / "smoke.yaml"), ["seeds=[3,1]"])
    cells = sweep.make_cells(cfg, load_yaml(ROOT / "configs" / "train" / "ppo_rural_bc.yaml"))
    assert [c.seed for c in cells] == [3, 1, 3, 1, 3, 1, 3, 1]  # ids: grid-major, seeds innermost
    order = sweep.work_order(cells, cfg.seeds)
    assert [c.seed for c in order] == [3, 3, 3, 3, 1, 1, 1, 1]
    assert [c.index for c in order] == [0, 2, 4, 6, 1, 3, 5, 7]
    assert len({tuple(c.values.items()) for c in order[:4]}) == 4  # the first four: the whole grid


def test_cells_are_validated_up_front_and_overrides_nest(tmp_path):
    cfg, _ = sweep.load_sweep_config("smoke", ["grid.env_config.reward.K_goback=[0, 1, 2]", "seeds=[3, 4]",
                                               "grid.env_config.reward.K_overtak=[1]"])
    assert cfg.grid["env_config.reward.K_goback"] == [0, 1, 2]
    cells = sweep.make_cells(cfg, load_yaml(sweep._train_config_path(cfg, None)))
    assert len(cells) == 2 * 3 * 1 * 2
    assert {c.seed for c in cells} == {3, 4}
    assert all(c.status == "invalid" and "K_overtak" in c.message and "did you mean" in c.message
               for c in cells)  # a misspelt grid key: every cell invalid, nothing trained


def test_aggregate_uses_a_student_t_interval_over_seeds():
    table = pd.DataFrame({"K_overtake": [1.0] * 3 + [2.0], "seed": [0, 1, 2, 0],
                          "mean_speed": [10.0, 12.0, 14.0, 15.0], "success": [0.0, 0.0, 0.3, 0.5],
                          "status": ["ok", "ok", "ok", "ok"]})
    agg = sweep.aggregate(table, ["K_overtake"], ["mean_speed", "success"]).set_index("K_overtake")
    half = 4.303 * 2.0 / math.sqrt(3)  # t(0.975, 2) * sd / sqrt(n)
    assert agg.loc[1.0, "mean_speed_mean"] == pytest.approx(12.0)
    assert agg.loc[1.0, "mean_speed_lo"] == pytest.approx(12.0 - half)
    assert agg.loc[1.0, "mean_speed_hi"] == pytest.approx(12.0 + half)
    assert agg.loc[1.0, "success_lo"] == 0.0  # a rate's interval is clipped to [0, 1]
    assert agg.loc[1.0, "success_hi"] == pytest.approx(0.1 + 4.303 * math.sqrt(0.03) / math.sqrt(3))
    assert math.isnan(agg.loc[2.0, "mean_speed_lo"]) and agg.loc[2.0, "n_seeds"] == 1
    assert sweep.t_quantile(1) == pytest.approx(12.706)
    assert sweep.t_quantile(100) == pytest.approx(1.984, abs=2e-3)


def test_aggregate_pools_episodes_with_a_bootstrap_over_seeds_and_episodes():
    """With the cells' episodes, rates are pooled over every episode of every seed and their interval
    (seeds, then episodes resampled) stays inside [0, 1]; the go-back rate pools manoeuvres."""
    rng = np.random.default_rng(0)
    table = pd.DataFrame({"cell_id": ["a0", "a1", "a2", "b0"], "K_overtake": [1.0, 1.0, 1.0, 2.0],
                          "seed": [0, 1, 2, 0], "success": [0.0] * 4, "status": ["ok"] * 4})
    episodes = {
        "a0": pd.DataFrame({"success": np.zeros(50), "returns_home": np.zeros(50),
                            "manoeuvres": np.zeros(50)}),
        "a1": pd.DataFrame({"success": (rng.random(50) < 0.1).astype(float), "returns_home": np.ones(50),
                            "manoeuvres": np.ones(50)}),
        "a2": pd.DataFrame({"success": np.zeros(50), "returns_home": np.ones(50),
                            "manoeuvres": 2 * np.ones(50)}),
        "b0": pd.DataFrame({"success": np.ones(20), "returns_home": np.ones(20), "manoeuvres": np.ones(20)}),
    }
    agg = sweep.aggregate(table, ["K_overtake"], ["success", "went_back"], episodes).set_index("K_overtake")
    k = episodes["a1"]["success"].sum()
    assert agg.loc[1.0, "success_mean"] == pytest.approx(k / 150)
    assert agg.loc[1.0, "success_n"] == 150
    lo, mean, hi = agg.loc[1.0, ["success_lo", "success_mean", "success_hi"]]
    assert 0.0 <= lo < mean < hi <= 1.0
    assert agg.loc[1.0, "went_back_mean"] == pytest.approx(100 / 150)  # 100 returns of 150 manoeuvres
    assert agg.loc[1.0, "went_back_n"] == 150
    assert agg.loc[2.0, "success_mean"] == 1.0 and agg.loc[2.0, "success_hi"] == 1.0  # never above 1


SWEEP_CONFIGS = sorted(p for p in (ROOT / "configs" / "sweep").glob("*.yaml") if p.stem != "base")


@pytest.mark.parametrize("path", SWEEP_CONFIGS, ids=lambda p: p.stem)
def test_every_committed_sweep_config_resolves_every_cell(path):
    """Each sweep config of configs/sweep/ loads, finds its train config, and every cell's train config
    (train config + train_overrides + grid values + seed) validates: a bad grid value or a renamed train
    config fails here, not hours into a sweep."""
    cfg, source = sweep.load_sweep_config(path)
    train_path = sweep._train_config_path(cfg, source)
    cells = sweep.make_cells(cfg, sweep._layered_train(train_path), str(train_path))
    assert len(cells) == math.prod(len(v) for v in cfg.grid.values()) * len(cfg.seeds)
    assert [c.message for c in cells if c.status != "pending"] == []
