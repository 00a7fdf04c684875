"""docs/learning/following.py: the following-distance probe and the collision kinds it reads."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _probe():
    spec = importlib.util.spec_from_file_location("following", ROOT / "docs" / "learning" / "following.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_baseline_keeps_its_distance():
    """The rule-based driver follows at about a second and a half (IDM, T = 1.5 s): the probe must see
    that, not a tailgater."""
    row = _probe().following("baseline", 1, 3_000_000)
    assert row["following_steps"] > 100
    p5, p25, p50 = row["headway_p5_p25_p50"]
    assert p5 <= p25 <= p50 and 1.0 < p50 < 2.5
    assert 0.0 <= row["share_headway_below_0.5s"] < 0.2


def test_collision_kinds_of_an_evaluation_output(tmp_path: Path):
    """Rates over the episodes and the collisions that came before any completed pass."""
    folder = tmp_path / "agent"
    folder.mkdir()
    keys = ("success", "collision", "collision_rear_end", "collision_head_on", "collision_side", "overtakes")
    rows = [(1, 0, 0, 0, 0, 2), (0, 1, 1, 0, 0, 0), (0, 1, 0, 1, 0, 1), (0, 1, 1, 0, 0, 0)]
    with (folder / "episodes.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(keys)
        writer.writerows(rows)
    kinds = _probe().collision_kinds(tmp_path)
    assert kinds["episodes"] == 4 and kinds["collisions"] == 3 and kinds["collisions_before_a_pass"] == 2
    assert kinds["collision"] == pytest.approx(0.75) and kinds["collision_rear_end"] == pytest.approx(0.5)
    with pytest.raises(SystemExit, match=r"no \*/episodes.csv"):
        _probe().collision_kinds(tmp_path / "nothing")
