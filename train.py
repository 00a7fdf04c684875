"""Train a Stable-Baselines3 agent on an overtaking environment from a config file.

    python train.py --config configs/train/ppo_rural.yaml [--set key=value ...] [--out runs/]
    python train.py --resume runs/<run>/checkpoints/<file>.zip [--set total_timesteps=200000]

The config is validated completely (train keys, the env config it carries, the SB3 keyword
arguments) before anything is built; a bad key fails at once with a ``ConfigError`` naming it.
The training itself is :func:`agents.training.train`; its run directory ``<out>/<name>/`` holds
``config.yaml``, ``model.zip`` (final), ``best_model.zip`` (best on the validation seeds),
``obs_normalization.npz`` (with ``normalize_observation``), ``checkpoints/``, ``logs/progress.csv``
and TensorBoard events (``tensorboard --logdir runs``), ``learning_curve.csv`` / ``.png`` (validation
success, collisions and return against env steps) and ``metrics.json``. ``--resume`` loads the
checkpoint without running code stored in it (``agents.safe_load``); ``--trust-model`` uses SB3's
unpickling instead, which runs code stored in the file: only for files you made.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agents.factory import fields_doc, find_run_config, load_train_config
from agents.safe_load import TRUST_HELP, UntrustedFileError
from agents.training import train
from overtake_env.config import ConfigError, read_layered

__all__ = ["main", "train"]

ROOT = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0] + "\n\nKeys of a train config (default, meaning):\n"
        + fields_doc(), formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Examples:\n  python train.py --config configs/train/ppo_rural.yaml\n"
               "  python train.py --config configs/train/ppo_rural.yaml --set total_timesteps=10000 "
               "--set env_config.reward.K_overtake=2\n"
               "  python train.py --resume runs/<run>/checkpoints/ppo_25000_steps.zip "
               "--set total_timesteps=100000")
    parser.add_argument("--config", default=None,
                        help="train config: a YAML path or a name under configs/train/ "
                             "(default: ppo_rural_meta)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key (dotted, e.g. env_config.reward.K_goback=2); repeatable")
    parser.add_argument("--out", default=str(ROOT / "runs"), help="parent folder of run directories")
    parser.add_argument("--name", default=None, help="run directory name (default: <config>_<algo>_<time>)")
    parser.add_argument("--resume", default=None, metavar="ZIP",
                        help="continue from a checkpoint; the run's config.yaml is used unless --config is "
                             "given, and the step count carries on (total_timesteps is the overall budget)")
    parser.add_argument("--trust-model", action="store_true",
                        help="--resume: " + TRUST_HELP + " (default: the checkpoint is loaded without "
                             "unpickling, its spaces, policy and schedules rebuilt from the config, its "
                             "VecNormalize state from the .npz the training wrote)")
    parser.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2)")
    args = parser.parse_args(argv)
    try:
        if args.config is None and args.resume is not None:
            run_cfg = find_run_config(args.resume)
            if run_cfg is None:
                raise ConfigError("no config.yaml beside the checkpoint; pass --config", source=args.resume)
            source = str(run_cfg)
        else:
            from overtake_env.config import find_config

            source = str(find_config("train", args.config or "ppo_rural_meta"))
        load_train_config(source, args.overrides)  # fail early, with the file named
        data, _ = read_layered("train", source)
        train({**data, "extends": None}, source=source, overrides=args.overrides, out=args.out,
              run_name=args.name, resume=args.resume, verbose=args.verbose, trust_model=args.trust_model)
    except UntrustedFileError as err:  # --resume of a file that cannot be loaded safely
        print(f"train.py: cannot resume: {err}", file=sys.stderr)
        return 2
    except ConfigError as err:
        print(f"train.py: configuration error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
