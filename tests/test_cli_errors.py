"""Bad input, faults and untrusted files on the command lines (issue 15): each ends with one clear line on
stderr and exit code 2 (130 when interrupted), never a traceback; a local Ray sweep listens on 127.0.0.1
only and leaves no process behind when its driver is killed.

Every test runs the command in a subprocess, as a user would. The fast ones (an unwritable ``--out``,
a bad ``--vehicle``, a refused ``--episodes``, a file that is not a model zip, the watcher that ends a
killed driver's processes) run by default; the ones that train, start Ray or wait for a signal are
``slow``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from collections.abc import Sequence
from pathlib import Path

import pytest
import yaml

from overtake_env.paths import OutputDirError, check_writable_dir

ROOT = Path(__file__).resolve().parents[1]
#: A folder no one can create anything in (Linux: mkdir in /proc fails, even for root).
UNWRITABLE = "/proc/nope"
TIMEOUT = 600  # [s] generous: the machine may be busy with trainings
#: A training that stops at once: the meta config's batched env, no validation, no bar.
QUICK_TRAIN = ["--config", "configs/train/ppo_rural_meta.yaml", "--set", "eval_freq=0",
               "--set", "progress_bar=false"]

needs_proc = pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")


def run(args: Sequence[str], **kwargs: object) -> subprocess.CompletedProcess[str]:
    """``python <args>`` in the repository root, output captured as text."""
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=TIMEOUT, **kwargs)


def one_line(stderr: str) -> str:
    """The only line of ``stderr`` (Python warnings aside), which must not be a traceback."""
    lines = [ln for ln in stderr.splitlines() if ln.strip() and "Warning" not in ln
             and not ln.startswith(("  warnings.warn", "We recommend", "Info: ("))]
    assert "Traceback" not in stderr, stderr
    assert len(lines) == 1, stderr
    return lines[0]


# ------------------------------------------------------------------------------- unwritable --out
def test_check_writable_dir_creates_nothing_and_names_path_and_reason(tmp_path: Path) -> None:
    """A folder to be created passes without being created; a file, a path under a file and a folder
    that cannot be created fail naming the flag, the path and the reason."""
    target = tmp_path / "a" / "b"
    assert check_writable_dir(target) == target
    assert not (tmp_path / "a").exists() and list(tmp_path.iterdir()) == []  # no probe left behind
    assert check_writable_dir(tmp_path) == tmp_path
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputDirError, match=r"--out: cannot write to .*file: it is a file, not a folder"):
        check_writable_dir(tmp_path / "file")
    with pytest.raises(OutputDirError, match=r"--video: cannot write to .*file/sub: .*file is a file"):
        check_writable_dir(tmp_path / "file" / "sub", flag="--video")
    if Path("/proc/self").is_dir():
        with pytest.raises(OutputDirError, match=r"cannot write to /proc/nope: .*creating a folder in /proc"):
            check_writable_dir(UNWRITABLE)


@needs_proc
@pytest.mark.parametrize("command", [
    ["train.py", *QUICK_TRAIN, "--out", UNWRITABLE],
    ["-m", "agents.sweep", "--config", "configs/sweep/smoke.yaml", "--out", UNWRITABLE],
    ["-m", "agents.sweep", "--config", "configs/sweep/smoke.yaml", "--out", "{tmp}/sweep",
     "--report-dir", UNWRITABLE],
    ["-m", "agents.evaluate", "--agent", "baseline", "--episodes", "1", "--out", UNWRITABLE],
    ["-m", "agents.evaluate", "--agent", "baseline", "--episodes", "1", "--out", "{tmp}/eval",
     "--video", UNWRITABLE],
    ["-m", "overtake_env.validate", "--out", UNWRITABLE, "--no-progress"],
], ids=["train", "sweep", "sweep-report-dir", "evaluate", "evaluate-video", "validate"])
def test_unwritable_output_is_one_line_and_exit_2_before_any_work(command: list[str], tmp_path: Path) -> None:
    """An output folder that cannot be created fails at once (no episode, manoeuvre or training runs,
    nothing is created), in one line naming the path and the reason."""
    proc = run([arg.replace("{tmp}", str(tmp_path)) for arg in command])
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    assert f"cannot write to {UNWRITABLE}: " in line and "No such file or directory" in line, line
    assert "[evaluate]" not in proc.stdout and "[train]" not in proc.stdout  # no work was done
    assert list(tmp_path.iterdir()) == []  # the other --out was not created either


# ------------------------------------------------------------------------------------- validate
@pytest.mark.parametrize(("args", "expected"), [
    (["--vehicle", "nope"], ["'nope'", "unknown vehicles config", "compact_ev", "commonroad_ford_escort"]),
    (["--vehicle", "configs/train/base.yaml"], ["configs/train/base.yaml", "unknown key"]),
])
def test_validate_bad_vehicle_is_one_line_and_exit_2(args: list[str], expected: list[str]) -> None:
    """A vehicle that is not known (or a file that is not a vehicle) is named with what was expected."""
    proc = run(["-m", "overtake_env.validate", *args, "--out", "/tmp/never-written", "--no-progress"])
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    for text in expected:
        assert text in line, line
    assert not Path("/tmp/never-written").exists()


@pytest.mark.parametrize("dpi", ["0", "-3", "x"])
def test_validate_bad_dpi_is_refused_by_argparse(dpi: str) -> None:
    """``--dpi`` must be an integer >= 1 (argparse: usage and one error line, exit 2, no traceback)."""
    proc = run(["-m", "overtake_env.validate", "--dpi", dpi, "--out", "/tmp/never-written"])
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert "argument --dpi: expected an integer >= 1, got " in proc.stderr.strip().splitlines()[-1]


# ------------------------------------------------------------------------------------- evaluate
@pytest.mark.parametrize("episodes", ["0", "-1"])
def test_evaluate_refuses_fewer_than_one_episode(episodes: str) -> None:
    """``--episodes 0`` / ``-1``: one line naming the option, the value and what is expected."""
    proc = run(["-m", "agents.evaluate", "--agent", "baseline", "--episodes", episodes])
    assert proc.returncode == 2
    line = one_line(proc.stderr)
    assert line.startswith(("agents.evaluate: ", "python -m agents.evaluate: ")), line
    expected = f": --episodes = {int(episodes)}: at least one episode is needed (expected an integer >= 1)"
    assert line.endswith(expected), line


# ----------------------------------------------------------------------------- corrupt model files
def _not_a_zip(path: Path) -> None:
    path.write_bytes(os.urandom(4096))


def _truncated_zip(path: Path) -> None:
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("data", "{}" * 2000)
    path.write_bytes(path.read_bytes()[:1500])  # the central directory is gone


@pytest.mark.parametrize("damage", [_not_a_zip, _truncated_zip], ids=["random-bytes", "truncated"])
@pytest.mark.parametrize("command", ["evaluate", "resume"])
def test_corrupt_model_zip_is_one_line_and_exit_2(command: str, damage: object, tmp_path: Path) -> None:
    """A model.zip that is not a zip (or lost its end) is refused by ``agents.evaluate --agent`` and
    ``train.py --resume`` in one line naming the file."""
    model = tmp_path / "run" / "model.zip"
    model.parent.mkdir()
    damage(model)  # type: ignore[operator]
    if command == "evaluate":
        proc = run(["-m", "agents.evaluate", "--agent", str(model), "--episodes", "1", "--out",
                    str(tmp_path / "eval")])
    else:
        proc = run(["train.py", "--resume", str(model), "--config", "configs/train/ppo_rural_meta.yaml"])
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    assert f"{model}: not a zip file (expected an SB3 model .zip)" in line, line


def tiny_config(folder: Path) -> Path:
    """A train config of a PPO run of 64 steps (one env, 5 s episodes), written into ``folder``."""
    config = folder / "tiny.yaml"
    config.write_text(yaml.safe_dump({
        "algo": "ppo", "env_id": "overtake/Rural-v0", "n_envs": 1, "vec_env": "dummy",
        "total_timesteps": 64, "eval_freq": 0, "checkpoint_freq": 0, "progress_bar": False,
        "env_config": {"episode": {"duration": 5.0}}, "policy_kwargs": {"net_arch": [16]},
        "algo_kwargs": {"n_steps": 64, "batch_size": 32, "n_epochs": 1}}))
    return config


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The model.zip of a run of :func:`tiny_config`, with its config.yaml."""
    out = tmp_path_factory.mktemp("tiny")
    proc = run(["train.py", "--config", str(tiny_config(out)), "--out", str(out), "--name", "run"])
    assert proc.returncode == 0, proc.stderr
    return out / "run" / "model.zip"


def test_a_run_directory_in_use_is_refused_unless_overwrite(tmp_path: Path) -> None:
    """``--name`` of a folder that already holds a run: one line naming it and ``--overwrite``, exit 2,
    the old run untouched; with ``--overwrite`` the new run replaces it, the old files gone."""
    config = tiny_config(tmp_path)
    train = ["train.py", "--config", str(config), "--out", str(tmp_path / "runs"), "--name", "run"]
    first = run(train)
    assert first.returncode == 0, first.stderr
    run_dir = tmp_path / "runs" / "run"
    model = (run_dir / "model.zip").read_bytes()
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    (run_dir / "checkpoints" / "ppo_999_steps.zip").write_bytes(b"from the old run")

    refused = run(train)
    assert refused.returncode == 2, refused.stderr
    line = one_line(refused.stderr)
    assert f"{run_dir} already holds a run (config.yaml, model.zip, checkpoints)" in line, line
    assert "--overwrite" in line and "[train]" not in refused.stdout, line
    assert (run_dir / "model.zip").read_bytes() == model
    assert (run_dir / "checkpoints" / "ppo_999_steps.zip").exists()

    replaced = run([*train, "--overwrite"])
    assert replaced.returncode == 0, replaced.stderr
    assert (run_dir / "model.zip").is_file() and (run_dir / "config.yaml").is_file()
    assert not (run_dir / "checkpoints" / "ppo_999_steps.zip").exists()  # nothing of the old run is left


@pytest.mark.slow
@pytest.mark.parametrize(("member", "how", "trust"), [
    ("policy.pth", "garbage", False), ("policy.pth", "truncated", False),
    ("policy.optimizer.pth", "garbage", False), ("policy.pth", "garbage", True),
])
def test_damaged_weights_are_one_line_and_exit_2(tiny_model: Path, member: str, how: str, trust: bool,
                                                 tmp_path: Path) -> None:
    """A model zip whose weights are damaged (random bytes or cut in half) is one line, exit 2, with
    the safe loader and with ``--trust-model`` (SB3's own load) alike."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_bytes((tiny_model.parent / "config.yaml").read_bytes())
    model = run_dir / "model.zip"
    with zipfile.ZipFile(tiny_model) as src, zipfile.ZipFile(model, "w") as dst:
        for name in src.namelist():
            raw = src.read(name)
            if name == member:
                raw = os.urandom(len(raw)) if how == "garbage" else raw[: len(raw) // 2]
            dst.writestr(name, raw)
    proc = run(["-m", "agents.evaluate", "--agent", str(model), "--episodes", "1",
                "--out", str(tmp_path / "e"), *(["--trust-model"] if trust else [])])
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    assert str(model) in line and ("damaged" in line), line


# ------------------------------------------------------------------------------------------ SIGINT
def _interrupt_after(proc: subprocess.Popen[str], marker: str, delay: float) -> list[str]:
    """Read ``proc``'s stdout until a line starting with ``marker``, wait ``delay`` s, send SIGINT."""
    assert proc.stdout is not None
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if line.startswith(marker):
            time.sleep(delay)
            proc.send_signal(signal.SIGINT)
            return seen
    stderr = proc.stderr.read() if proc.stderr else ""
    raise AssertionError(f"no line starting with {marker!r} came: " + "".join(seen) + stderr)


@pytest.mark.slow
def test_sigint_during_training_saves_a_checkpoint_that_resumes(tmp_path: Path) -> None:
    """Ctrl-C while training: one line naming the step and the checkpoint, exit 130; the checkpoint and
    its VecNormalize state exist and ``--resume`` continues from that step."""
    proc = subprocess.Popen([sys.executable, "train.py", *QUICK_TRAIN, "--set", "total_timesteps=200000",
                             "--out", str(tmp_path), "--name", "run"], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _interrupt_after(proc, "[train] PPO on", 3.0)
    _, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130, stderr
    line = one_line(stderr)
    prefix, _, checkpoint = line.rpartition("; continue with --resume ")
    steps = int(prefix.split("interrupted at step ")[1].split(":")[0])
    assert prefix == f"[train] interrupted at step {steps}: checkpoint saved to {checkpoint}", line
    assert Path(checkpoint) == tmp_path / "run" / "checkpoints" / f"ppo_{steps}_steps.zip"
    assert Path(checkpoint).is_file() and steps > 0
    assert (tmp_path / "run" / "checkpoints" / f"ppo_vecnormalize_{steps}_steps.npz").is_file()
    assert not (tmp_path / "run" / "model.zip").exists()  # the training did not finish

    resumed = run(["train.py", "--resume", checkpoint, "--set", f"total_timesteps={steps + 300}"])
    assert resumed.returncode == 0, resumed.stderr
    assert f"[train] resumed {checkpoint} at step {steps}" in resumed.stdout
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["num_timesteps"] >= steps + 300 and metrics["resumed_from"] == checkpoint


@pytest.mark.slow
def test_sigint_to_the_process_group_with_subproc_workers(tmp_path: Path) -> None:
    """A terminal's Ctrl-C reaches the SubprocVecEnv workers too: they ignore it, so the training still
    stops at a step and saves its checkpoint (no EOFError traceback from a dead worker)."""
    proc = subprocess.Popen([sys.executable, "train.py", *QUICK_TRAIN, "--set", "total_timesteps=200000",
                             "--set", "vec_env=subproc", "--set", "n_envs=2", "--set", "curriculum.levels=[]",
                             "--out", str(tmp_path), "--name", "run"], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("[train] PPO on"):
            time.sleep(3.0)
            os.killpg(proc.pid, signal.SIGINT)
            break
    _, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130, stderr
    assert one_line(stderr).startswith("[train] interrupted at step ")


@pytest.mark.slow
def test_sigint_during_evaluation_is_one_line_and_exit_130(tmp_path: Path) -> None:
    """Ctrl-C while the second agent is evaluated: one line naming the agents done, exit 130."""
    proc = subprocess.Popen([sys.executable, "-m", "agents.evaluate", "--agent", "baseline",
                             "--agent", "random", "--episodes", "40", "--plots", "0", "--out", str(tmp_path)],
                            cwd=ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _interrupt_after(proc, "[evaluate] baseline", 0.5)
    _, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130, stderr
    assert one_line(stderr) == ("python -m agents.evaluate: interrupted; agents evaluated completely: "
                                f"baseline (their results are under {tmp_path}/<agent>/)")
    assert (tmp_path / "baseline" / "summary.json").is_file()


@pytest.mark.slow
@pytest.mark.parametrize(("command", "prefixes"), [
    (["train.py", *QUICK_TRAIN], ("[train] interrupted",)),
    (["-m", "agents.evaluate", "--agent", "baseline", "--episodes", "2", "--plots", "0"],
     ("[overtake_env] interrupted while starting", "python -m agents.evaluate: interrupted")),
])
def test_sigint_while_importing_is_one_line_and_exit_130(command: list[str], prefixes: tuple[str, ...],
                                                         tmp_path: Path) -> None:
    """Ctrl-C while the command's imports load (seconds: torch, SB3), found with ``-X importtime``
    (stderr names each module as its import ends): one line, exit 130, no traceback. Before, the
    first ~3 s gave an 18-83-line traceback of the import machinery."""
    proc = subprocess.Popen([sys.executable, "-X", "importtime", *command, "--out", str(tmp_path / "out")],
                            cwd=ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.split("|")[-1].strip() in ("gymnasium", "numba"):  # imported; the rest is still loading
            proc.send_signal(signal.SIGINT)
            break
    rest = proc.stderr.read()
    proc.wait(timeout=TIMEOUT)
    stderr = "\n".join(ln for ln in rest.splitlines() if not ln.startswith("import time:"))
    assert proc.returncode == 130, stderr
    assert one_line(stderr).startswith(prefixes)


# --------------------------------------------------------------------------------------------- Ray
def _wait_gone(pids: dict[int, int], seconds: float) -> list[int]:
    """The pids of ``pids`` (pid -> start time) still alive after up to ``seconds``."""
    from agents.ray_reaper import process_start

    deadline = time.monotonic() + seconds
    while True:
        alive = [pid for pid, start in pids.items() if process_start(pid) == start]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)


DRIVER = textwrap.dedent("""
    import subprocess, sys, time
    sys.path.insert(0, {root!r})
    from agents.sweep import _start_reaper
    reaper = _start_reaper()
    # a grandchild in its own session, as Ray's agents and workers are: a kill of our group misses it
    child = subprocess.Popen([sys.executable, "-c", "import subprocess, sys, time; "
                              "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'], "
                              "start_new_session=True); time.sleep(600)"])
    time.sleep(2.5)  # the reaper has seen them
    print(reaper.pid, flush=True)
    time.sleep(600)
""")


@needs_proc
def test_reaper_ends_the_descendants_of_a_killed_driver() -> None:
    """SIGKILL of a driver: the watcher of agents.ray_reaper ends every process below it (even one in
    another session, reparented to init) within a few seconds, then exits itself."""
    from agents.ray_reaper import descendants, process_start

    driver = subprocess.Popen([sys.executable, "-c", DRIVER.format(root=str(ROOT))], text=True,
                              stdout=subprocess.PIPE)
    assert driver.stdout is not None
    reaper_pid = int(driver.stdout.readline())
    below = {pid: process_start(pid) for pid in descendants(driver.pid) if pid != reaper_pid}
    assert len(below) >= 2, below  # the child and its grandchild
    driver.kill()
    driver.wait()
    assert _wait_gone(below, 10.0) == []
    assert _wait_gone({reaper_pid: process_start(reaper_pid) or -1}, 5.0) == []


RAY_DRIVER = textwrap.dedent("""
    import json, os, sys, time
    sys.path.insert(0, {root!r})
    import ray
    from agents.ray_reaper import descendants, process_start
    from agents.sweep import _init_local_ray, _start_reaper
    reaper = _start_reaper()
    _init_local_ray(num_cpus=1, include_dashboard=False, logging_level="ERROR", log_to_driver=False)

    @ray.remote
    def sleep():
        time.sleep(600)

    task = sleep.remote()
    time.sleep(8)  # the worker has started, the reaper has seen it
    pids = [os.getpid(), *[p for p in descendants(os.getpid()) if p != reaper.pid]]
    inodes = {{}}
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{{pid}}/fd"):
                link = os.readlink(f"/proc/{{pid}}/fd/{{fd}}")
                if link.startswith("socket:["):
                    inodes[link[8:-1]] = pid
        except OSError:
            pass
    listening = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for row in open(table).read().splitlines()[1:]:
            cols = row.split()
            if cols[3] == "0A" and cols[9] in inodes:  # LISTEN, a socket of Ray's processes
                listening.append(cols[1].split(":")[0])
    print(json.dumps({{"pids": {{p: process_start(p) for p in pids if process_start(p)}},
                       "listening": listening, "reaper": reaper.pid}}), flush=True)
    time.sleep(600)
""")
LOOPBACK = {"0100007F", "0000000000000000FFFF00000100007F", "00000000000000000000000001000000"}


@pytest.mark.slow
@needs_proc
def test_local_ray_listens_on_loopback_only_and_dies_with_its_driver() -> None:
    """A local Ray of the sweep: every socket its processes listen on is bound to 127.0.0.1 (not
    0.0.0.0 or the machine's address); after a SIGKILL of the driver none of its processes is left
    (Ray alone left its two agents for about 60 s)."""
    driver = subprocess.Popen([sys.executable, "-c", RAY_DRIVER.format(root=str(ROOT))], text=True,
                              stdout=subprocess.PIPE, cwd=ROOT)
    assert driver.stdout is not None
    info = json.loads(driver.stdout.readline())
    pids = {int(p): s for p, s in info["pids"].items() if int(p) != driver.pid}
    assert len(pids) >= 5, pids  # gcs_server, raylet, agents, a worker, ...
    assert info["listening"] and set(info["listening"]) <= LOOPBACK, info["listening"]
    driver.kill()
    driver.wait()
    assert _wait_gone(pids, 15.0) == []
