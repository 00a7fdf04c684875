"""docs/learning/full_task_weights.py: pooled rates, Wilson intervals and the table of evaluations."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from agents.evaluate import wilson

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("full_task_weights",
                                                  ROOT / "docs" / "learning" / "full_task_weights.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _evaluation(folder: Path, n: int, **means: float) -> Path:
    """An ``agents.evaluate`` output folder with one agent's summary (the keys the script reads)."""
    keys = {"success": 0.0, "collision": 0.0, "collision_head_on": 0.0, "collision_rear_end": 0.0,
            "collision_side": 0.0, "passes_per_km": 0.0, "went_back": float("nan"), **means}
    summary = {k: {"mean": v, "n": n} for k, v in keys.items()}
    (folder / "agent").mkdir(parents=True)
    (folder / "agent" / "summary.json").write_text(json.dumps({"summary": summary}))
    return folder


def test_rates_are_pooled_over_episodes_and_seeds_with_a_wilson_interval(tmp_path, capsys):
    script = _script()
    a = _evaluation(tmp_path / "a", 200, success=0.9, collision=0.01, passes_per_km=1.5, went_back=0.99)
    b = _evaluation(tmp_path / "b", 100, success=0.3, collision=0.04, passes_per_km=0.5)  # no manoeuvre
    arm = script.aggregate([script.read_eval(a), script.read_eval(b)])
    assert arm["episodes"] == 300
    assert arm["success"]["pooled"] == pytest.approx((180 + 30) / 300)  # episodes, not seeds, weigh
    assert arm["success"]["mean"] == pytest.approx(0.6) and arm["success"]["min"] == 0.3
    assert arm["success"]["wilson"] == pytest.approx(list(wilson(210, 300)))
    assert arm["collision"]["pooled"] == pytest.approx(6 / 300)
    assert arm["went_back"]["mean"] == pytest.approx(0.99)  # the seed without a manoeuvre is left out
    one = script.aggregate([script.read_eval(a)])
    text = script.table({"two seeds": arm, "one seed": one})
    rows = text.splitlines()
    assert len({row.count("|") for row in rows}) == 1  # aligned, the shorter arm padded
    assert "| two seeds | 90.0 / 1.0 % | 30.0 / 4.0 % |" in text
    out = tmp_path / "out.json"
    assert script.main(["--arm", f"x={a},{b}", "--json", str(out), "--png", str(tmp_path / "f.png")]) == 0
    assert json.loads(out.read_text())["arms"]["x"]["episodes"] == 300 and (tmp_path / "f.png").is_file()


def test_a_folder_that_is_not_an_evaluation_is_named(tmp_path):
    script = _script()
    folder = tmp_path / "e"
    (folder / "agent").mkdir(parents=True)
    (folder / "agent" / "summary.json").write_text(json.dumps({"summary": {"success": {"mean": 1.0}}}))
    with pytest.raises(SystemExit, match=re.escape("not an agents.evaluate summary")):
        script.read_eval(folder)
    with pytest.raises(SystemExit, match=re.escape("expected one <agent>/summary.json, found 0")):
        script.read_eval(tmp_path)
