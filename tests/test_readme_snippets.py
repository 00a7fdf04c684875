"""The README's snippets for plain SB3 (with VecNormalize), a CleanRL-style loop over ``gym.make_vec``
(NEXT_STEP autoreset masking) and rl-zoo3 run as written, with the budgets in capitals cut down
(issue 14, item 6), so the README cannot rot."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SECTION = "## With Stable-Baselines3, a CleanRL-style loop, rl-zoo3"


def blocks(kind: str) -> list[str]:
    """The ``kind`` code blocks of the README's section of snippets, in order."""
    readme = (ROOT / "README.md").read_text()
    assert SECTION in readme
    section = readme.split(SECTION, 1)[1].split("\n## ", 1)[0]
    return re.findall(rf"```{kind}\n(.*?)```", section, re.S)


def with_budgets(code: str, **values: object) -> str:
    """``code`` with its line of budgets (``A, B = 1, 2``) set to ``values`` (which must name them all)."""
    match = re.search(r"^((?:[A-Z_]+, )*[A-Z_]+) = .*$", code, re.M)
    assert match, "no line of budgets in capitals"
    names = match.group(1).split(", ")
    assert set(names) == set(values), (names, sorted(values))
    line = f"{match.group(1)} = {', '.join(repr(values[n]) for n in names)}"
    return code[:match.start()] + line + code[match.end():]


def test_the_sb3_snippet_trains_saves_and_evaluates_with_vecnormalize(tmp_path, monkeypatch):
    code = next(b for b in blocks("python") if "VecNormalize" in b)
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    code = with_budgets(code, N_ENVS=2, N_STEPS=256, TIMESTEPS=512)  # one rollout of batch_size 512
    exec(compile(code, "README.md (SB3)", "exec"), namespace)
    assert (tmp_path / "ppo_overtake.zip").is_file() and (tmp_path / "vecnormalize.pkl").is_file()
    assert namespace["model"].num_timesteps >= 512
    venv = namespace["venv"]
    assert not venv.training and venv.norm_reward is False and venv.ret_rms.count > 1
    info = namespace["infos"][0]
    assert {"rewards", "overtakes", "collision"} <= set(info)


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"])
def test_the_cleanrl_loop_masks_the_autoreset_steps(mode):
    code = next(b for b in blocks("python") if "make_vec" in b)
    assert 'vectorization_mode="vector_entry_point"' in code
    code = code.replace('vectorization_mode="vector_entry_point"', f'vectorization_mode="{mode}"')
    namespace: dict = {}
    code = with_budgets(code, NUM_ENVS=4, STEPS=40, DURATION=1.0)
    exec(compile(code, "README.md (loop)", "exec"), namespace)
    rows = sum(len(transition[0]) for transition in namespace["batch"])
    masked = 4 * 40 - rows
    # one masked step per episode that ended before the last step: its sub-env's reset step
    assert namespace["episodes"] >= 4 * 3  # 1 s episodes (10 steps) in 40 steps: at least 3 per env
    assert masked == namespace["episodes"] - int(namespace["ended"].sum())
    for obs, actions, rewards, next_obs, terminations in namespace["batch"]:
        assert len(obs) == len(actions) == len(rewards) == len(next_obs) == len(terminations)


def test_the_rl_zoo3_snippet_trains(tmp_path):
    pytest.importorskip("rl_zoo3")
    (hyper,) = blocks("yaml")
    for key, value in (("n_timesteps", "256"), ("n_envs", "2"), ("n_steps", "64"), ("batch_size", "64")):
        hyper, n = re.subn(rf"^(  {key}:) .*$", rf"\1 {value}", hyper, flags=re.M)
        assert n == 1, key
    (tmp_path / "overtake_ppo.yml").write_text(hyper)
    (command,) = blocks("bash")
    argv = shlex.split(command.replace("\\\n", " "))
    assert argv[:3] == ["python", "-m", "rl_zoo3.train"] and "--gym-packages" in argv
    done = subprocess.run([sys.executable, *argv[1:], "--eval-freq", "-1"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    models = list((tmp_path / "logs" / "ppo").glob("overtake-Rural-v0_*/overtake-Rural-v0.zip"))
    assert models, done.stdout[-2000:]
