"""Bit-for-bit fingerprints of the simulation: hashes of rollouts and of the model derivatives.

    python benchmarks/fingerprint.py [--steps 800] [--out benchmarks/results/fingerprint.json]
    python benchmarks/fingerprint.py --check benchmarks/results/fingerprint.json

A refactoring of the simulation core must leave every number the same. Each fingerprint is the
SHA-256 (first 16 hex digits) of the raw bytes of everything an episode produces (observations,
rewards, the reward terms, terminated / truncated flags and the info values that are numbers), for:

- the single env (``gymnasium.make``) and the batched vector env (``gymnasium.make_vec``, 8 envs,
  NEXT_STEP autoresets included) on both scenarios (rural, highway) and the three action types
  (continuous, lateral targets, discrete meta-actions, manoeuvre decisions), with seeded random actions;
- the derivatives of the DSTP and of the full model at seeded random states and inputs, and a
  20-step integration of each.

``--check FILE`` recomputes and compares with a file written before: exit 1 and the names of the
fingerprints that changed, if any did. A new info key (e.g. a new reward term, 0 unless its weight is
set) changes every hash by its mere presence; ``--check FILE --exclude-key NAME`` leaves the keys
``NAME`` and ``_NAME`` of every info dict out of the hashes, which shows that everything else is
unchanged, bit for bit.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, write_json

SCENARIOS = ("overtake/Rural-v0", "overtake/Highway-v0")
ACTION_TYPES = ("continuous", "lateral", "discrete", "manoeuvre")


class _Hash:
    """SHA-256 over arrays and info dicts; ``exclude``: info keys (at any depth of the dict, with their
    gymnasium ``_key`` masks) left out."""

    def __init__(self, exclude: frozenset[str] = frozenset()) -> None:
        self.h = hashlib.sha256()
        self.exclude = exclude

    def add(self, *arrays: Any) -> None:
        for a in arrays:
            self.h.update(np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes())

    def add_info(self, info: dict[str, Any]) -> None:
        for key in sorted(info):
            if key in self.exclude or (key.startswith("_") and key[1:] in self.exclude):
                continue
            value = info[key]
            if isinstance(value, dict):
                self.add_info(value)
            elif isinstance(value, (bool, int, float, np.number, np.bool_)):
                self.add(float(value))
            elif isinstance(value, np.ndarray) and value.dtype != object:
                self.add(value)
            elif isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) for v in value):
                self.add(np.asarray(value, dtype=np.float64))

    def hex(self) -> str:
        return self.h.hexdigest()[:16]


def _actions(space: Any, rng: np.random.Generator, n: int, batch: int | None = None) -> np.ndarray:
    shape = (n,) if batch is None else (n, batch)
    if hasattr(space, "n"):
        return rng.integers(0, int(space.n), size=shape)
    return rng.uniform(-1.0, 1.0, size=(*shape, *space.shape)).astype(np.float32)


def single_rollout(env_id: str, action_type: str, steps: int, exclude: frozenset[str] = frozenset()) -> str:
    """Hash of ``steps`` steps of the single env from seed 0, resetting (unseeded) at episode ends."""
    import gymnasium as gym

    env = gym.make(env_id, config={"action": {"type": action_type}})
    rng = np.random.default_rng(1)
    h = _Hash(exclude)
    obs, info = env.reset(seed=0)
    h.add(obs)
    h.add_info(info)
    for a in _actions(env.action_space, rng, steps):
        obs, reward, terminated, truncated, info = env.step(a)
        h.add(obs, reward, terminated, truncated)
        h.add_info(info)
        if terminated or truncated:
            obs, info = env.reset()
            h.add(obs)
    env.close()
    return h.hex()


def vector_rollout(env_id: str, action_type: str, steps: int, n_envs: int = 8,
                   exclude: frozenset[str] = frozenset()) -> str:
    """Hash of ``steps`` steps of the batched env (NEXT_STEP autoresets) from seed 0."""
    import gymnasium as gym

    env = gym.make_vec(env_id, num_envs=n_envs, config={"action": {"type": action_type}})
    rng = np.random.default_rng(2)
    h = _Hash(exclude)
    obs, info = env.reset(seed=0)
    h.add(obs)
    for a in _actions(env.single_action_space, rng, steps, n_envs):
        obs, reward, terminated, truncated, info = env.step(a)
        h.add(obs, reward, terminated, truncated)
        h.add_info(info)
    env.close()
    return h.hex()


def model_fingerprints() -> dict[str, str]:
    """Hashes of the derivatives at random states and of a 20-step integration, both models."""
    from overtake_env.vehicle import get_model, load_vehicle

    out = {}
    params = load_vehicle("compact_ev")
    p = params.to_array()
    for name in ("dstp", "full"):
        model = get_model(name)
        rng = np.random.default_rng(3)
        n = 64
        x = model.initial_state(params, rng.uniform(0.5, 40.0, n), rng.uniform(-np.pi, np.pi, n))
        x[:, 4] += rng.normal(0.0, 1.0, n)  # lateral velocity [m/s]
        x[:, 5] += rng.normal(0.0, 0.3, n)  # yaw rate [rad/s]
        commands = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-1.0, 1.0, n)])
        deriv = np.zeros_like(x)
        h_d, h_s = _Hash(), _Hash()
        model.step(x.copy(), commands, p, 1e-3, 1, deriv)
        h_d.add(deriv)
        for _ in range(20):
            model.step(x, commands, p, 0.01, None, deriv)
            h_s.add(x, deriv)
        out[f"{name}/derivative"] = h_d.hex()
        out[f"{name}/integration"] = h_s.hex()
    return out


def fingerprints(steps: int, exclude: frozenset[str] = frozenset()) -> dict[str, str]:
    import overtake_env  # noqa: F401  (registers the ids)

    out = model_fingerprints()
    for env_id in SCENARIOS:
        for action_type in ACTION_TYPES:
            name = f"{env_id}/{action_type}"
            out[f"{name}/single"] = single_rollout(env_id, action_type, steps, exclude=exclude)
            out[f"{name}/vector"] = vector_rollout(env_id, action_type, steps, exclude=exclude)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=800,
                    help="policy steps per rollout (default 800: every kind includes episode ends)")
    ap.add_argument("--out", default=str(RESULTS / "fingerprint.json"), help="JSON written")
    ap.add_argument("--check", metavar="FILE", help="compare with the fingerprints of FILE instead")
    ap.add_argument("--exclude-key", action="append", default=[], metavar="NAME",
                    help="with --check: leave the info key NAME (and _NAME) out of the hashes, at every "
                         "depth of the info dict (e.g. a reward term added since FILE was written: `ttc` "
                         "drops info['rewards']['ttc']; `collision` would drop info['collision'] too); "
                         "repeatable")
    args = ap.parse_args(argv)
    if args.exclude_key and not args.check:
        ap.error("--exclude-key only applies to --check (a written fingerprint hashes every key)")
    if args.check:
        ref = json.loads(Path(args.check).read_text())
        got = fingerprints(int(ref["steps"]), exclude=frozenset(args.exclude_key))
        changed = [k for k, v in ref["fingerprints"].items() if got.get(k) != v]
        for k in sorted(ref["fingerprints"]):
            print(f"{'CHANGED' if k in changed else 'same   '}  {k}: {got.get(k)}")
        print(f"{len(changed)} of {len(ref['fingerprints'])} fingerprints changed")
        return 1 if changed else 0
    got = fingerprints(args.steps)
    for k, v in got.items():
        print(f"{k}: {v}")
    write_json(args.out, {"steps": args.steps, "fingerprints": got})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
