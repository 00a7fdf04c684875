"""agents.safe_load: a model.zip or statistics file is loaded without running code stored in it (issue 15).

A crafted ``model.zip`` carries pickles (``":serialized:"`` entries of its ``data`` JSON) whose
``__reduce__`` would create a marker file when unpickled; the safe path replaces every such entry by an
object rebuilt from the run config (or refuses the ones it cannot rebuild), so the marker never exists,
and the model predicts exactly what the original does.
"""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from agents import training
from agents.base import load_normalization, normalization_file
from agents.factory import LinearSchedule, env_config_of, load_train_config, make_vec_env, policy_kwargs_of
from agents.learned import SB3Agent
from agents.safe_load import UntrustedFileError, load_sb3_model

ROOT = Path(__file__).resolve().parents[1]
TINY = {"algo": "ppo", "env_id": "overtake/Rural-v0", "env_config": {"episode": {"duration": 5.0}},
        "total_timesteps": 64, "n_envs": 1, "vec_env": "dummy", "eval_freq": 0, "checkpoint_freq": 32,
        "progress_bar": False, "normalize_observation": True, "normalize_reward": True,
        "lr_schedule": "linear", "policy_kwargs": {"net_arch": [16]},
        "algo_kwargs": {"n_steps": 32, "batch_size": 32, "n_epochs": 1, "learning_rate": 1e-3}}


class _WritesMarker:
    """Unpickling this creates ``path`` (a harmless stand-in for arbitrary code)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        return (Path.touch, (self.path,))


def payload(marker: Path) -> dict[str, str]:
    """A ``data`` entry as SB3 stores a pickled object, whose pickle creates ``marker``."""
    return {":type:": "<class 'stable_baselines3.common.utils.FloatSchedule'>",
            ":serialized:": base64.b64encode(pickle.dumps(_WritesMarker(marker))).decode()}


def craft(src: Path, dst: Path, entries: dict[str, Any]) -> Path:
    """Copy the model zip ``src`` to ``dst`` with ``entries`` set in its ``data`` JSON."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            content = zin.read(name)
            if name == "data":
                data = json.loads(content)
                data.update(entries)
                content = json.dumps(data).encode()
            zout.writestr(name, content)
    return dst


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """A tiny PPO run (64 steps, n_steps 32, observation and reward normalisation, linear rate)."""
    return training.train(TINY, source="<test>", out=tmp_path_factory.mktemp("runs"), run_name="tiny")


@pytest.fixture
def run_copy(run, tmp_path) -> Path:
    """A copy of the run directory to plant crafted files in."""
    return Path(shutil.copytree(run, tmp_path / "run"))


def observations(n: int = 16, dim: int | None = None, seed: int = 0) -> np.ndarray:
    dim = dim or 71
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (n, dim)).astype(np.float32)


def test_the_crafted_payload_runs_code_when_unpickled(tmp_path):
    """The test is meaningful: SB3's cloudpickle.loads of such an entry would create the marker."""
    import cloudpickle

    control = tmp_path / "control"
    cloudpickle.loads(base64.b64decode(payload(control)[":serialized:"]))
    assert control.is_file()


def test_evaluation_ignores_crafted_pickles_and_predicts_as_the_original(run, run_copy, tmp_path):
    marker = tmp_path / "marker"
    entries = {key: payload(marker) for key in ("lr_schedule", "learning_rate", "clip_range", "policy_class",
                                                 "observation_space", "policy_kwargs", "ep_info_buffer")}
    craft(run / "model.zip", run_copy / "model.zip", entries)
    agent = SB3Agent.load(run_copy / "model.zip")
    original = SB3Agent.load(run / "model.zip", trust=True)  # our own clean file
    obs = observations()
    np.testing.assert_array_equal(agent.act(obs), original.act(obs))
    np.testing.assert_array_equal(agent.normalization["mean"], original.normalization["mean"])
    assert agent.model.learning_rate == LinearSchedule(1e-3)  # rebuilt from the run config
    assert not marker.exists()


def test_trusted_load_takes_the_policy_class_from_the_run_config(run, run_copy):
    """--trust-model of a file whose policy class is named by a module this install does not have (a
    checkout's ``agents.policies`` from the wheel, where it is ``overtake_env.agents.policies``): the
    run config's class is used, the rest is SB3's own load."""
    pickled = b"cnot_installed_here.policies\nBoundedMeanPolicy\n."  # a GLOBAL opcode: import and look up
    missing = {":type:": "<class 'abc.ABCMeta'>", ":serialized:": base64.b64encode(pickled).decode()}
    crafted = craft(run / "model.zip", run_copy / "model.zip", {"policy_class": missing})
    agent = SB3Agent.load(crafted, trust=True)
    original = SB3Agent.load(run / "model.zip", trust=True)
    obs = observations()
    np.testing.assert_array_equal(agent.act(obs), original.act(obs))


def test_an_unknown_pickled_entry_is_refused_naming_the_file_and_key(run, run_copy, tmp_path, capsys):
    marker = tmp_path / "marker"
    crafted = craft(run / "model.zip", run_copy / "model.zip", {"evil": payload(marker)})
    with pytest.raises(UntrustedFileError) as err:
        SB3Agent.load(crafted)
    assert err.value.key == "evil" and str(crafted) in str(err.value) and "--trust-model" in str(err.value)
    assert "\n" not in str(err.value)
    checkpoint = run_copy / "checkpoints" / "ppo_32_steps.zip"
    craft(run / "checkpoints" / "ppo_32_steps.zip", checkpoint, {"evil": payload(marker)})
    config = run_copy / "config.yaml"
    before = config.read_text()
    with pytest.raises(UntrustedFileError) as err:  # --resume: refused before anything is built or written
        training.train(yaml.safe_load(before), source=str(config), resume=checkpoint)
    assert err.value.key == "evil" and config.read_text() == before
    import train

    assert train.main(["--resume", str(checkpoint)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "cannot resume" in lines[0] and "evil" in lines[0]
    assert config.read_text() == before and not marker.exists()


def test_resume_ignores_crafted_pickles_and_continues(run, run_copy, tmp_path):
    marker = tmp_path / "marker"
    checkpoint = run_copy / "checkpoints" / "ppo_32_steps.zip"
    craft(run / "checkpoints" / "ppo_32_steps.zip", checkpoint,
          {key: payload(marker) for key in ("lr_schedule", "learning_rate", "clip_range", "_last_obs")})
    cfg = load_train_config(run_copy / "config.yaml")
    venv = make_vec_env(cfg)
    try:
        import stable_baselines3 as sb3

        model = load_sb3_model(checkpoint, sb3.PPO, run_config=cfg, env=venv)
        original = sb3.PPO.load(run / "checkpoints" / "ppo_32_steps.zip", device="cpu")
        obs = observations()
        np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0],
                                      original.predict(obs, deterministic=True)[0])
        assert model.learning_rate == LinearSchedule(1e-3) and model.clip_range(1.0) == 0.2
        assert model.num_timesteps == 32
    finally:
        venv.close()
    data = yaml.safe_load((run_copy / "config.yaml").read_text())
    training.train(data, source=str(run_copy / "config.yaml"), overrides=["total_timesteps=96"],
                   resume=checkpoint)
    metrics = json.loads((run_copy / "metrics.json").read_text())
    assert metrics["num_timesteps"] == 96 and metrics["resumed_from"] == str(checkpoint)
    assert not marker.exists()


def evaluate(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "agents.evaluate", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


def test_cli_refuses_a_crafted_model_with_one_line_and_exit_2(run, run_copy, tmp_path):
    marker = tmp_path / "marker"
    crafted = craft(run / "model.zip", run_copy / "model.zip", {"evil": payload(marker)})
    done = evaluate("--agent", str(crafted), "--episodes", "1", "--out", str(tmp_path / "eval"))
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "evil" in lines[0] and str(crafted) in lines[0], done.stderr
    assert not marker.exists()


def test_cli_ignores_crafted_schedules_and_accepts_trust_model(run, run_copy, tmp_path, capsys):
    from agents.evaluate import main

    marker = tmp_path / "marker"
    crafted = craft(run / "model.zip", run_copy / "model.zip", {"lr_schedule": payload(marker)})
    args = ["--episodes", "1", "--plots", "0", "--batch", "1"]
    assert main(["--agent", str(crafted), *args, "--out", str(tmp_path / "a")]) == 0
    assert not marker.exists()
    clean = str(run / "model.zip")
    assert main(["--agent", clean, *args, "--out", str(tmp_path / "b"), "--trust-model"]) == 0
    first = json.loads((tmp_path / "a" / "run" / "summary.json").read_text())
    second = json.loads((tmp_path / "b" / "tiny" / "summary.json").read_text())
    assert first["summary"]["return"]["mean"] == second["summary"]["return"]["mean"]
    import train

    for cli in (main, train.main):
        with pytest.raises(SystemExit):
            cli(["--help"])
        shown = " ".join(capsys.readouterr().out.split())
        assert "--trust-model" in shown and "runs code stored in the file: only for files you made" in shown


def test_a_model_without_run_config_needs_the_env_config_or_trust(run, tmp_path):
    lone = tmp_path / "lone" / "model.zip"
    lone.parent.mkdir()
    shutil.copy(run / "model.zip", lone)
    with pytest.raises(UntrustedFileError, match="--trust-model") as err:
        SB3Agent.load(lone)
    assert str(lone) in str(err.value)
    cfg = load_train_config(run / "config.yaml")
    agent = SB3Agent.load(lone, env_config=env_config_of(cfg))
    original = SB3Agent.load(run / "model.zip", trust=True)
    obs = observations()
    np.testing.assert_array_equal(agent.model.predict(obs, deterministic=True)[0],
                                  original.model.predict(obs, deterministic=True)[0])
    assert agent.model.learning_rate == LinearSchedule(1e-3)  # the readable copy of the stored schedule
    other = env_config_of(cfg, {"observation": {"vehicles_count": 3}})
    with pytest.raises(UntrustedFileError, match="observation_space") as err:
        SB3Agent.load(lone, env_config=other)
    assert err.value.key == "observation_space.shape"
    with zipfile.ZipFile(lone) as z:  # without the readable shape, the weights do not fit: one line too
        stored = json.loads(z.read("data"))["observation_space"]
    craft(run / "model.zip", lone, {"observation_space": {k: v for k, v in stored.items() if k != "_shape"}})
    with pytest.raises(UntrustedFileError, match="do not fit") as err:
        SB3Agent.load(lone, env_config=other)
    assert "\n" not in str(err.value) and err.value.key.endswith(".weight")


def test_a_normal_model_loads_and_acts_identically_through_the_safe_path(run):
    for path in (run / "model.zip", run / "checkpoints" / "ppo_32_steps.zip"):
        safe, trusted = SB3Agent.load(path), SB3Agent.load(path, trust=True)
        obs = observations(seed=1)
        np.testing.assert_array_equal(safe.act(obs), trusted.act(obs))
        for key in ("mean", "var", "clip", "epsilon"):
            np.testing.assert_array_equal(safe.normalization[key], trusted.normalization[key])
        assert safe.model.policy_kwargs == trusted.model.policy_kwargs  # as make_model built them
    cfg = load_train_config(run / "config.yaml")
    assert policy_kwargs_of(cfg) == SB3Agent.load(run / "model.zip", trust=True).model.policy_kwargs
    assert normalization_file(run / "checkpoints" / "ppo_32_steps.zip").suffix == ".npz"


def test_vecnormalize_npz_roundtrip_for_resume(run, run_copy):
    from stable_baselines3.common.vec_env import VecNormalize

    cfg = load_train_config(run / "config.yaml")
    venv = make_vec_env(cfg)
    try:
        for stem in ("vecnormalize", "checkpoints/ppo_vecnormalize_32_steps"):
            fresh = training.load_vecnormalize(run / f"{stem}.npz", venv)
            pickled = VecNormalize.load(str(run / f"{stem}.pkl"), venv)  # our own file: trusted
            for a, b in ((fresh.obs_rms, pickled.obs_rms), (fresh.ret_rms, pickled.ret_rms)):
                np.testing.assert_array_equal(a.mean, b.mean)
                np.testing.assert_array_equal(a.var, b.var)
                assert a.count == b.count
            for attr in ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon",
                         "training"):
                assert getattr(fresh, attr) == getattr(pickled, attr), attr
            assert np.any(fresh.obs_rms.var != 1.0)
    finally:
        venv.close()
    checkpoint = run_copy / "checkpoints" / "ppo_32_steps.zip"
    own = run_copy / "checkpoints" / "ppo_vecnormalize_32_steps.npz"
    assert training.resume_vecnormalize_file(checkpoint, run_copy) == own
    own.unlink()
    assert training.resume_vecnormalize_file(checkpoint, run_copy) == run_copy / "vecnormalize.npz"
    (run_copy / "vecnormalize.npz").unlink()
    with pytest.raises(UntrustedFileError, match="--trust-model"):
        training.resume_vecnormalize_file(checkpoint, run_copy)
    assert training.resume_vecnormalize_file(checkpoint, run_copy, trust=True).suffix == ".pkl"
    pkl = run_copy / "checkpoints" / "ppo_vecnormalize_32_steps.pkl"
    with pytest.raises(UntrustedFileError, match="pickle"):
        load_normalization(pkl)
    from_npz = load_normalization(run / "checkpoints" / "ppo_vecnormalize_32_steps.npz")
    from_pkl = load_normalization(pkl, trust=True)
    for key in ("mean", "var", "clip", "epsilon"):
        np.testing.assert_array_equal(from_npz[key], from_pkl[key])


def test_sb3_reads_the_weights_without_unpickling_code():
    """The ``.pth`` entries are read by SB3 with ``torch.load(..., weights_only=True)`` (kept so: a newer
    SB3 that drops it would unpickle the weights too)."""
    import inspect

    from stable_baselines3.common import save_util

    source = inspect.getsource(save_util.load_from_zip_file)
    assert source.count("th.load(") == 1 and "weights_only=True" in source


def test_evaluation_reads_the_runs_vecnormalize_statistics_and_refuses_a_run_without_any(
        run, run_copy, tmp_path, capsys):
    """Issue 14, item 7: without obs_normalization.npz the run's VecNormalize state is used
    (vecnormalize.npz, else SB3's vecnormalize.pkl when trusted); a run that normalised its
    observations and has no statistics at all is refused, not evaluated on raw observations."""
    from agents.evaluate import main
    from overtake_env.config import ConfigError

    original = SB3Agent.load(run / "model.zip")
    model = run_copy / "model.zip"
    (run_copy / "obs_normalization.npz").unlink()
    assert normalization_file(model) == run_copy / "vecnormalize.npz"
    from_npz = SB3Agent.load(model)
    obs = observations(seed=2)
    for key in ("mean", "var", "clip", "epsilon"):
        np.testing.assert_array_equal(from_npz.normalization[key], original.normalization[key])
    np.testing.assert_array_equal(from_npz.act(obs), original.act(obs))
    (run_copy / "vecnormalize.npz").unlink()
    assert normalization_file(model) == run_copy / "vecnormalize.pkl"
    with pytest.raises(UntrustedFileError, match="--trust-model"):
        SB3Agent.load(model)
    np.testing.assert_array_equal(SB3Agent.load(model, trust=True).normalization["mean"],
                                  original.normalization["mean"])
    (run_copy / "vecnormalize.pkl").unlink()
    with pytest.raises(ConfigError, match=r"normalize_observation = True.*no statistics") as err:
        SB3Agent.load(model)
    assert "obs_normalization.npz" in str(err.value)
    assert main(["--agent", str(model), "--episodes", "1", "--out", str(tmp_path / "eval")]) == 2
    assert "no statistics" in capsys.readouterr().err
