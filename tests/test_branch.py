"""``train.py --branch``: a new run from another run's checkpoint (weights, step count, VecNormalize state,
curriculum level), the source run untouched, and the same training as resuming a copy of the source run
(the way the full-task reward studies of docs/learning.md were run before the option existed)."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest
import torch

from agents import training
from agents.training import OutputDirError
from overtake_env.config import ConfigError

#: 2 batched envs, 1 s episodes, a curriculum that moves on after every episode (window 1, no threshold),
#: checkpoints every update of 32 steps; the last level pays K_goback 2 (a full-task reward weight).
TINY = {"algo": "ppo", "env_id": "overtake/Rural-v0", "env_config": {"episode": {"duration": 1.0}},
        "total_timesteps": 64, "n_envs": 2, "vec_env": "batched", "eval_freq": 0, "checkpoint_freq": 32,
        "progress_bar": False, "normalize_observation": True, "normalize_reward": True,
        "lr_schedule": "linear", "policy_kwargs": {"net_arch": [16]},
        "curriculum": {"levels": [{"traffic.oncoming_density": 0.0}, {"traffic.oncoming_density": 0.9}, {}],
                       "advance_at": 0.0, "max_failures": 1.0, "window": 1, "min_steps": 0},
        "algo_kwargs": {"n_steps": 16, "batch_size": 32, "n_epochs": 1, "learning_rate": 1e-3}}
CHECKPOINT = "checkpoints/ppo_32_steps.zip"


def digest(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder``, by relative path."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def weights(model_zip: Path) -> dict[str, torch.Tensor]:
    import zipfile

    with zipfile.ZipFile(model_zip) as z, z.open("policy.pth") as f:
        return torch.load(f, weights_only=True)


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    return training.train(TINY, source="<test>", out=tmp_path_factory.mktemp("runs"), run_name="source")


def test_a_branch_is_a_new_run_that_trains_as_a_resumed_copy_and_leaves_the_source(source, tmp_path):
    history = json.loads((source / "curriculum.json").read_text())["history"]
    assert len(history) >= 2 and history[-1][0] > 32, history  # the source moved on after the checkpoint
    before = digest(source)
    config = {**TINY, "total_timesteps": 96, "env_config": {"episode": {"duration": 1.0},
                                                              "reward": {"K_goback": 2.0}}}

    branched = training.train(config, source="<test>", out=tmp_path, run_name="branch",
                              branch=source / CHECKPOINT)
    assert digest(source) == before  # not one byte of the source run changed

    copy = tmp_path / "copy"  # the manual way: the files a resume reads, copied into a new run directory
    (copy / "checkpoints").mkdir(parents=True)
    for name in ("config.yaml", "curriculum.json", CHECKPOINT, "checkpoints/ppo_vecnormalize_32_steps.npz"):
        shutil.copyfile(source / name, copy / name)
    training.train(config, source="<test>", resume=copy / CHECKPOINT)

    metrics = json.loads((branched / "metrics.json").read_text())
    assert metrics["branched_from"] == str(source / CHECKPOINT) and metrics["resumed_from"] is None
    assert metrics["num_timesteps"] == 96 and metrics["trained_steps"] == 64
    start = [h for h in history if h[0] <= 32]  # the level the source was on at the checkpoint
    assert start[-1][1] > 0, history  # past level 0: a level is carried over
    assert metrics["curriculum"][:len(start)] == start
    assert metrics["curriculum"] == json.loads((copy / "metrics.json").read_text())["curriculum"]
    a, b = weights(branched / "model.zip"), weights(copy / "model.zip")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    c = weights(source / "model.zip")  # and the branch did train: its weights are not the source's
    assert any(not torch.equal(a[k], c[k]) for k in a)
    assert "reward:\n    K_goback: 2.0" in (branched / "config.yaml").read_text()


def test_a_branch_into_its_source_run_or_with_resume_is_refused_before_anything_is_written(source):
    before = digest(source)
    with pytest.raises(OutputDirError, match="--branch starts a new run"):
        training.train(TINY, source="<test>", out=source.parent, run_name=source.name,
                       branch=source / CHECKPOINT, overwrite=True)
    with pytest.raises(ConfigError, match="exclude each other"):
        training.train(TINY, source="<test>", branch=source / CHECKPOINT, resume=source / CHECKPOINT)
    with pytest.raises(ConfigError, match="no such checkpoint") as err:
        training.train(TINY, source="<test>", out=source.parent, branch=source / "checkpoints/nope.zip")
    assert err.value.key == "branch"
    assert digest(source) == before


def test_a_branch_from_a_folder_without_config_lands_beside_it_on_its_level(source, tmp_path):
    """A source of checkpoints alone (no config.yaml: e.g. copied from elsewhere) is the folder above
    ``checkpoints/``: its curriculum.json gives the level, and a branch named like it is refused."""
    bare = tmp_path / "bare"
    (bare / "checkpoints").mkdir(parents=True)
    for name in ("curriculum.json", CHECKPOINT, "checkpoints/ppo_vecnormalize_32_steps.npz"):
        shutil.copyfile(source / name, bare / name)
    before = digest(bare)
    with pytest.raises(OutputDirError, match="--branch starts a new run"):
        training.train(TINY, source="<test>", out=tmp_path, run_name="bare", branch=bare / CHECKPOINT)
    run = training.train(TINY, source="<test>", out=tmp_path, branch=bare / CHECKPOINT)
    assert run.name == "bare_ppo_32_steps" and digest(bare) == before
    start = [h for h in json.loads((source / "curriculum.json").read_text())["history"] if h[0] <= 32]
    assert json.loads((run / "metrics.json").read_text())["curriculum"][:len(start)] == start


def test_a_branch_that_would_not_train_as_configured_is_refused(source, tmp_path):
    """Hyperparameters SB3 loads from the file (here n_epochs) cannot change on a branch (or resume):
    the config would record a value the run does not train with. Statistics that are not the
    checkpoint's own (best_model.zip has none beside it) are refused too. Nothing is written."""
    changed = {**TINY, "algo_kwargs": {**TINY["algo_kwargs"], "n_epochs": 3}}
    with pytest.raises(ConfigError, match="keeps the hyperparameters") as err:
        training.train(changed, source="<test>", out=tmp_path, run_name="b", branch=source / CHECKPOINT)
    assert err.value.key == "algo_kwargs.n_epochs" and err.value.value == 3
    shutil.copyfile(source / CHECKPOINT, tmp_path / "lonely.zip")
    with pytest.raises(ConfigError, match="no VecNormalize state of its own"):
        training.train(TINY, source="<test>", out=tmp_path, run_name="c", branch=tmp_path / "lonely.zip")
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()
    around = tmp_path / "around"  # --overwrite onto a run that holds the source inside it
    shutil.copytree(source, around / "inner")
    (around / "config.yaml").write_text("# a run\n")
    with pytest.raises(OutputDirError, match="nor in a folder that holds it"):
        training.train(TINY, source="<test>", out=tmp_path, run_name="around", overwrite=True,
                       branch=around / "inner" / CHECKPOINT)
    assert (around / "inner" / CHECKPOINT).is_file()


def test_the_command_line_branches_with_the_source_config(source, tmp_path, capsys):
    """``train.py --branch ZIP --name NEW`` reads the source run's config.yaml when --config is not
    given, and says where it branched from."""
    code = training.main(["--branch", str(source / CHECKPOINT), "--name", "cli", "--out", str(tmp_path),
                          "--set", "total_timesteps=64"])
    assert code == 0, capsys.readouterr().err
    assert f"[train] branched from {source / CHECKPOINT} at step 32" in capsys.readouterr().out
    assert json.loads((tmp_path / "cli" / "metrics.json").read_text())["num_timesteps"] == 64


def test_the_command_line_names_the_clash(source, capsys):
    assert training.main(["--branch", str(source / CHECKPOINT), "--resume", str(source / CHECKPOINT)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume and --branch exclude each other" in err[0]
