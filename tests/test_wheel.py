"""The wheel works outside the checkout: one top-level package, ``overtake_env``, holding the agents
(``overtake_env.agents``, from the repository's ``agents/``) and the YAML configs (package data,
byte-identical to ``configs/``), and the console scripts ``overtake-train``, ``-evaluate``, ``-sweep``,
``-validate``.

The wheel is built offline from a copy of the sources (nothing is written into the checkout). The
installed test (slow: Numba compiles the env's kernels afresh for the new copy, about 80 s of CPU)
installs it into a new venv without its dependencies, which it sees through a ``.pth`` file naming
this venv's site-packages: ``.pth`` files inside a directory added that way are not processed, so
the editable install of the checkout is not, and ``overtake_env`` is the wheel's.
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
#: What the build reads (pyproject.toml names README.md and LICENSE).
BUILD_INPUTS = ("pyproject.toml", "README.md", "LICENSE", "overtake_env", "agents", "configs")
SCRIPTS = ("overtake-train", "overtake-evaluate", "overtake-sweep", "overtake-validate")


def _env() -> dict[str, str]:
    """The environment without what would point a child process back at the checkout."""
    return {k: v for k, v in os.environ.items()
            if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "OVERTAKE_ENV_CONFIGS", "VIRTUAL_ENV")}


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess[str]:
    out = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=900, **kwargs)
    assert out.returncode == 0, f"{cmd} failed ({out.returncode}):\n{out.stdout}\n{out.stderr}"
    return out


def _sources(folder: str, pattern: str) -> dict[str, Path]:
    """Files of the checkout's ``folder`` matching ``pattern``, by path relative to it."""
    return {p.relative_to(ROOT / folder).as_posix(): p for p in sorted((ROOT / folder).rglob(pattern))
            if "__pycache__" not in p.parts}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in BUILD_INPUTS:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
        else:
            shutil.copy2(ROOT / name, src / name)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
          "--disable-pip-version-check", "-q", "-w", str(tmp / "dist"), str(src)], cwd=tmp)
    (whl,) = (tmp / "dist").glob("overtake_env-*.whl")
    return whl


def _absolute_agents_imports(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text())):  # docstrings showing `from agents.x import y` aside
        if isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module or ""]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found += [f"line {node.lineno}: {n}" for n in names if n == "agents" or n.startswith("agents.")]
    return found


def test_agents_import_each_other_relatively():
    """Inside agents/ the modules import each other relatively (the wheel names them
    overtake_env.agents.*, lazy imports in functions included); overtake_env never imports them."""
    for folder in ("agents", "overtake_env"):
        for rel, path in _sources(folder, "*.py").items():
            assert _absolute_agents_imports(path) == [], f"{folder}/{rel}"


def test_wheel_contents(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        info = next(n.split("/")[0] for n in names if n.split("/")[0].endswith(".dist-info"))
        assert {n.split("/")[0] for n in names} == {"overtake_env", info}, "a top-level name besides ours"
        for rel in _sources("overtake_env", "*.py"):
            assert f"overtake_env/{rel}" in names, f"overtake_env/{rel} is not in the wheel"
        for rel in _sources("agents", "*.py"):
            assert f"overtake_env/agents/{rel}" in names, f"agents/{rel} is not in the wheel"
        configs = _sources("configs", "*.yaml")
        packaged = {n.removeprefix("overtake_env/configs/") for n in names
                    if n.startswith("overtake_env/configs/")}
        assert packaged == set(configs)
        for rel, path in configs.items():
            assert zf.read(f"overtake_env/configs/{rel}") == path.read_bytes(), rel
        entry_points = zf.read(f"{info}/entry_points.txt").decode()
    for script in SCRIPTS:
        assert re.search(rf"^{script} = overtake_env\.", entry_points, re.MULTILINE), script


@pytest.mark.slow
def test_wheel_works_outside_the_checkout(wheel, tmp_path):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index",
          "--disable-pip-version-check", "-q", str(wheel)])
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]
                     ).stdout.strip())
    installed = {p.name for p in site.iterdir()}
    assert {n for n in installed if not n.startswith("overtake_env")} == set(), installed
    # the dependencies, from this venv's site-packages (its .pth files, the editable finder among them,
    # are not processed when the directory is added by a .pth line)
    deps = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    (site / "_overtake_test_deps.pth").write_text("\n".join(deps) + "\n")

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    data = {"extends": "base", **yaml.safe_load((ROOT / "configs" / "env" / "rural.yaml").read_text())}
    data.setdefault("reward", {})["K_overtake"] = 2.5
    scenario = elsewhere / "my.yaml"
    scenario.write_text(yaml.safe_dump(data))
    probe = """if True:
        import importlib.util, json, sys
        import overtake_env
        heavy = [m for m in ("torch", "pygame", "matplotlib") if m in sys.modules]
        import gymnasium as gym
        from overtake_env.config import CONFIG_DIR
        env = gym.make("overtake/Rural-v0")
        env.reset(seed=0)
        reward = env.step(env.action_space.sample())[1]
        mine = gym.make("overtake/Rural-v0", scenario=sys.argv[1])
        mine.reset(seed=0)
        mine.step(mine.action_space.sample())
        cfg = mine.unwrapped.config
        print(json.dumps({"file": overtake_env.__file__, "config_dir": str(CONFIG_DIR), "heavy": heavy,
                          "reward": float(reward), "agents": importlib.util.find_spec("agents") is not None,
                          "path": sys.path, "scenario": cfg.scenario, "K_overtake": cfg.reward.K_overtake,
                          "vehicle": cfg.vehicle}))
    """
    out = json.loads(_run([str(python), "-c", probe, str(scenario)], cwd=elsewhere).stdout.splitlines()[-1])
    assert Path(out["file"]).is_relative_to(site), out["file"]
    assert Path(out["config_dir"]) == site / "overtake_env" / "configs"
    assert not [p for p in out["path"] if p and p not in deps and Path(p).resolve().is_relative_to(ROOT)]
    assert out["agents"] is False, "a top-level `agents` is importable"
    assert out["heavy"] == []
    assert out["reward"] == out["reward"]  # not NaN
    assert (out["scenario"], out["K_overtake"], out["vehicle"]) == ("my", 2.5, "compact_ev")

    helps = {"overtake-train": "usage: overtake-train", "overtake-evaluate": "usage: overtake-evaluate",
             "overtake-sweep": "--config", "overtake-validate": "--vehicle"}
    for script, expected in helps.items():
        assert expected in _run([str(venv / "bin" / script), "--help"], cwd=elsewhere).stdout, script
    shown = _run([str(python), "-m", "overtake_env.agents.evaluate", "--help"], cwd=elsewhere).stdout
    assert "usage: python -m overtake_env.agents.evaluate" in shown

    # videos from the fast path: gymnasium's vector RecordVideo of the batched env, and PPO through
    # OvertakeSB3VecEnv with VecNormalize and SB3's VecVideoRecorder
    videos = """if True:
        import gymnasium as gym, numpy as np
        from gymnasium.wrappers.vector import RecordVideo
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import VecNormalize, VecVideoRecorder
        import overtake_env
        from overtake_env.envs.sb3 import OvertakeSB3VecEnv
        env = gym.make_vec("overtake/Rural-v0", num_envs=2, render_mode="rgb_array")
        env = RecordVideo(env, "videos_gym", episode_trigger=lambda e: e == 0, video_length=8)
        env.reset(seed=0)
        for _ in range(8):
            env.step(np.tile([0.0, 0.2], (2, 1)))
        env.close()
        venv = VecNormalize(OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=2, seed=0, render_mode="rgb_array"))
        venv = VecVideoRecorder(venv, "videos_sb3", record_video_trigger=lambda s: s == 0, video_length=8)
        PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu").learn(32)
        venv.close()
    """
    _run([str(python), "-c", videos], cwd=elsewhere)
    for folder in ("videos_gym", "videos_sb3"):  # (a folder named gym in the cwd would shadow gym)
        (video,) = (elsewhere / folder).glob("*.mp4")
        assert video.stat().st_size > 1000, video

    # a smoke sweep on a local Ray from the installed package: its default folder is under the current
    # directory (not site-packages), and the trials import the installed copy
    tiny = ["--set", "train_overrides.total_timesteps=512",
            "--set", "train_overrides.algo_kwargs.n_steps=128",
            "--set", "train_overrides.env_config.episode.duration=5.0",
            "--set", "eval_episodes=2", "--verbose", "0", "--no-plots"]
    _run([str(venv / "bin" / "overtake-sweep"), "--smoke", *tiny], cwd=elsewhere)
    table = (elsewhere / "runs" / "sweep" / "smoke" / "report" / "table.csv").read_text().splitlines()
    assert len(table) == 5 and all(",ok," in row for row in table[1:]), table
    log = next((elsewhere / "runs" / "sweep" / "smoke" / "cells").iterdir()) / "train.log"
    assert "[sweep] cell" in log.read_text()
    assert not (site / "overtake_env" / "runs").exists()

    assert {p.name for p in site.iterdir() if not p.name.startswith("overtake_env")} == {
        "_overtake_test_deps.pth"}
    for rel, path in _sources("configs", "*.yaml").items():
        assert (site / "overtake_env" / "configs" / rel).read_bytes() == path.read_bytes(), rel

