"""Train a Stable-Baselines3 agent on an overtaking environment from a config file.

    python train.py --config configs/train/ppo_rural.yaml [--set key=value ...] [--out runs/]
    python train.py --resume runs/<run>/checkpoints/<file>.zip [--set total_timesteps=200000]
    python train.py --branch runs/<run>/checkpoints/<file>.zip --name <new run> [--set key=value ...]

The config is validated completely (train keys, the env config it carries, the SB3 keyword
arguments) before anything is built; a bad key fails at once with a ``ConfigError`` naming it.
The training itself is :func:`agents.training.train`; its run directory ``<out>/<name>/`` holds
``config.yaml``, ``model.zip`` (final), ``best_model.zip`` (best on the validation seeds),
``obs_normalization.npz`` (with ``normalize_observation``), ``checkpoints/``, ``logs/progress.csv``
and TensorBoard events (``tensorboard --logdir runs``), ``learning_curve.csv`` / ``.png`` (validation
success, collisions and return against env steps) and ``metrics.json``. ``--resume`` loads the
checkpoint without running code stored in it (``agents.safe_load``); ``--trust-model`` uses SB3's
unpickling instead, which runs code stored in the file: only for files you made. ``--branch`` starts a
new run from another run's checkpoint (weights, step count, VecNormalize state and curriculum level carry
over; the source run is not touched): one start trained on under several configs. Ctrl-C stops the
training at the next env step and saves a checkpoint: ``[train] interrupted at step N: checkpoint saved
to <zip>; continue with --resume <zip>`` (exit code 130). Errors are one line and exit code 2.
"""

from __future__ import annotations

import signal
import sys


def _interrupted(signum: int, frame: object) -> None:
    print("[train] interrupted while starting", file=sys.stderr, flush=True)
    raise SystemExit(130)


if __name__ == "__main__":  # Ctrl-C while the imports below load (seconds): one line, exit code 130
    signal.signal(signal.SIGINT, _interrupted)
    from overtake_env.cli import exit_on_startup_interrupt

    exit_on_startup_interrupt("train")  # the shared handler, which agents.training.main takes down

from agents.training import main, train  # noqa: E402

__all__ = ["main", "train"]

if __name__ == "__main__":
    sys.exit(main(prog="train.py"))
