"""Loading a Stable-Baselines3 ``model.zip`` without running code stored in it.

SB3's ``BaseAlgorithm.load`` unpickles (cloudpickle) every entry of the zip's ``data`` JSON that is a
dict with a ``":serialized:"`` key (the policy class, the spaces, the schedules, ...): a crafted file
runs any code it likes on loading. :func:`load_sb3_model` reads the ``data`` JSON itself (zipfile +
json, nothing unpickled) and hands SB3 ``custom_objects`` for EVERY such entry, rebuilt from trusted
sources:

- ``observation_space`` / ``action_space``: :func:`overtake_env.envs.overtake.make_spaces` of the env
  config of the run (its ``config.yaml``) or of the env config the caller passes;
- ``policy_class``: :func:`agents.factory.policy_class_of` the run config (SB3's alias of its
  ``policy``, or a project policy of :mod:`agents.policies`), else ``MlpPolicy`` or the project
  policy the file's readable view names;
- ``policy_kwargs``: as :func:`agents.factory.make_model` builds them from the run config (checked
  against the readable copy SB3 stores beside the pickle), else from that readable copy through a
  whitelist (layer sizes, an activation among torch's, flags and numbers);
- the schedules (``learning_rate``, ``lr_schedule``, ``clip_range``, ``clip_range_vf``,
  ``train_freq``, ``action_noise``): as ``make_model`` builds them from the run config (for
  ``--resume``), else constants (or the stored linear rate), which is what evaluation needs;
- state rebuilt by SB3 itself (``exploration_schedule``, the buffer classes, ``_last_obs``, the
  episode info buffers): ``None``.

Any other ``":serialized:"`` entry is refused (:class:`UntrustedFileError`, naming the file and the
key). The ``.pth`` weights are read by SB3 with ``torch.load(..., weights_only=True)`` (no pickled
code). Stored spaces and policy keywords are compared with the rebuilt ones where the JSON holds a
readable form, and weights that do not fit the rebuilt policy are a one-line error, not a traceback.
``trust=True`` (the ``--trust-model`` flag of ``agents.evaluate`` and ``train.py``) uses SB3's own
load, which runs code stored in the file: only for files you made.
"""

from __future__ import annotations

import inspect
import io
import json
import math
import os
import pickle
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeGuard

from overtake_env.config import ConfigError

if TYPE_CHECKING:  # SB3 (and torch) are imported when a model is loaded
    from stable_baselines3.common.base_class import BaseAlgorithm

__all__ = ["TRUST_HELP", "UntrustedFileError", "check_weights", "guess_algorithm", "inspect_model_file",
           "load_sb3_model", "read_model_data", "safe_custom_objects"]

#: The help text of the ``--trust-model`` flags.
TRUST_HELP = ("load model and normalisation files with SB3's unpickling: runs code stored in the file: "
              "only for files you made")

#: Keys SB3 stores pickled that SB3 rebuilds itself (or that only the training loop fills): ``None``.
REBUILT_BY_SB3 = ("exploration_schedule", "rollout_buffer_class", "replay_buffer_class", "_last_obs",
                  "_last_episode_starts", "_last_original_obs", "ep_info_buffer", "ep_success_buffer")
#: Keys rebuilt from the run config (or as constants) by :func:`safe_custom_objects`.
SCHEDULES = ("learning_rate", "lr_schedule", "clip_range", "clip_range_vf", "train_freq", "action_noise")
#: Keys always replaced (whatever form the file stores them in).
ALWAYS_REPLACED = ("policy_class", "observation_space", "action_space", "policy_kwargs")
#: Keys whose presence identifies the algorithm of a model file.
ALGO_MARKERS = {"ppo": "clip_range", "sac": "target_entropy", "td3": "policy_delay",
                "dqn": "exploration_fraction"}
#: Readable attributes of a stored space compared with the rebuilt one.
SPACE_ATTRS = ("_shape", "dtype", "n", "start")
#: ``policy_kwargs`` a model file may hold without a run config: flags and numbers.
_BOOL_KWARGS = ("ortho_init", "use_sde", "full_std", "use_expln", "squash_output", "share_features_extractor",
                "normalize_images")
_NUMBER_KWARGS = ("log_std_init", "n_critics")


class UntrustedFileError(ConfigError):
    """A model or statistics file holds something that could only be loaded by unpickling it (running
    code stored in the file), or does not fit the trusted configuration it is loaded with."""


def _trust_hint() -> str:
    return "pass --trust-model to load a file from a source you trust with SB3's unpickling"


def _is_serialized(item: Any) -> TypeGuard[dict[str, Any]]:
    return isinstance(item, dict) and ":serialized:" in item


def _readable(item: Any) -> dict[str, Any]:
    """The readable first-level view SB3 stores beside a pickled object (or a plain JSON dict)."""
    if isinstance(item, dict):
        return {k: v for k, v in item.items() if not k.startswith(":")}
    return {}


def _readable_of(obj: Any) -> dict[str, Any]:
    """The view SB3's ``data_to_json`` would store of ``obj`` (JSON values as they are, others as str)."""
    items = obj.items() if isinstance(obj, dict) else vars(obj).items() if hasattr(obj, "__dict__") else ()
    out = {}
    for key, value in items:
        try:
            out[key] = json.loads(json.dumps(value))  # as read back from the file: tuples as lists
        except TypeError:
            out[key] = str(value)
    return out


def read_model_data(raw: bytes, path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``data`` JSON of a model zip's bytes, parsed without unpickling anything.

    :raises UntrustedFileError: not a zip, no ``data`` entry or not a JSON object.
    """
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as archive:
            text = archive.read("data").decode()
    except zipfile.BadZipFile:
        raise UntrustedFileError("not a zip file", source=str(path), expected="an SB3 model .zip") from None
    except KeyError:
        raise UntrustedFileError("no 'data' entry in the zip", source=str(path),
                                 expected="an SB3 model .zip") from None
    except UnicodeDecodeError:
        raise UntrustedFileError("the 'data' entry is not text", source=str(path),
                                 expected="SB3's JSON") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise UntrustedFileError(f"the 'data' entry is not JSON ({err})", source=str(path),
                                 expected="SB3's JSON") from None
    if not isinstance(data, dict):
        raise UntrustedFileError("the 'data' entry is not a JSON object", source=str(path),
                                 expected="SB3's JSON") from None
    return data


def guess_algorithm(data: Mapping[str, Any]) -> str | None:
    """``ppo``, ``sac``, ``td3`` or ``dqn`` from the keys of a model's ``data`` (None: none fits)."""
    found = [algo for algo, key in ALGO_MARKERS.items() if key in data]
    return found[0] if len(found) == 1 else None


def _activations() -> dict[str, type]:
    import torch

    nn = torch.nn
    return {str(c): c for c in (nn.Tanh, nn.ReLU, nn.ELU, nn.LeakyReLU, nn.GELU, nn.SiLU, nn.Sigmoid,
                                nn.Identity)}


def _layers(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(v, int) and not isinstance(v, bool) and v > 0
                                           for v in value)


def _policy_kwargs_from_file(stored: Mapping[str, Any], path: str) -> dict[str, Any]:
    """``policy_kwargs`` from the readable copy in the file, through a whitelist of what this
    project's models use (no class is looked up by name but torch's activations)."""
    out: dict[str, Any] = {}
    activations = _activations()
    for key, value in stored.items():
        if key == "net_arch" and (_layers(value) or (isinstance(value, dict) and value
                                                     and all(_layers(v) for v in value.values()))):
            out[key] = value
        elif key == "activation_fn" and isinstance(value, str) and value in activations:
            out[key] = activations[value]
        elif key in _BOOL_KWARGS and isinstance(value, bool):
            out[key] = value
        elif (key in _NUMBER_KWARGS and isinstance(value, (int, float)) and not isinstance(value, bool)
              and math.isfinite(value)):
            out[key] = int(value) if key == "n_critics" else float(value)
        else:
            raise UntrustedFileError(
                "a policy keyword that cannot be rebuilt without unpickling", source=path,
                key=f"policy_kwargs.{key}", value=value,
                expected="net_arch (layer sizes), activation_fn (a torch.nn activation), "
                         f"{', '.join(_BOOL_KWARGS + _NUMBER_KWARGS)}; or {_trust_hint()}")
    return out


def _check_readable(stored: Mapping[str, Any], rebuilt: Any, keys: Any, path: str, key: str,
                    source: str) -> None:
    """The readable attributes ``keys`` stored in the file must equal those of the rebuilt object."""
    mine = _readable_of(rebuilt)
    for attr in keys:
        if attr in stored and attr in mine and stored[attr] != mine[attr]:
            raise UntrustedFileError(f"the model was saved with another {key} than {source} gives",
                                     source=path, key=f"{key}.{attr.lstrip('_')}", value=stored[attr],
                                     expected=f"{mine[attr]!r} (from {source})")


def _constant(readable_schedule: Any, default: float | None) -> float | None:
    """The value of a stored ``FloatSchedule(ConstantSchedule(val=x))`` (its readable repr), else
    ``default``."""
    match = re.fullmatch(r"ConstantSchedule\(val=([-+0-9.eE]+)\)", str(readable_schedule))
    if match:
        value = float(match.group(1))
        if math.isfinite(value):
            return value
    return default


def _default(algo_cls: type[BaseAlgorithm], name: str) -> Any:
    params = inspect.signature(algo_cls.__init__).parameters
    return params[name].default if name in params else None


def _schedules(data: Mapping[str, Any], algo_cls: type[BaseAlgorithm], cfg: Any, action_space: Any
               ) -> dict[str, Any]:
    """The schedule-like entries: from the run config as ``make_model`` builds them, else constants."""
    from stable_baselines3.common.utils import FloatSchedule

    from .factory import LinearSchedule

    out: dict[str, Any] = {}
    if cfg is not None:
        from .factory import algo_kwargs_of

        kwargs = algo_kwargs_of(cfg, action_space)
        lr: Any = kwargs.get("learning_rate", float(_default(algo_cls, "learning_rate")))
        out["clip_range"] = kwargs.get("clip_range", _default(algo_cls, "clip_range"))
        out["clip_range_vf"] = kwargs.get("clip_range_vf", _default(algo_cls, "clip_range_vf"))
        out["train_freq"] = kwargs.get("train_freq", _default(algo_cls, "train_freq"))
        out["action_noise"] = kwargs.get("action_noise")
    else:
        stored = data.get("learning_rate")
        readable = _readable(stored)
        if isinstance(stored, (int, float)) and not isinstance(stored, bool):
            lr = float(stored)
        elif (_is_serialized(stored) and str(stored.get(":type:", "")).endswith(".LinearSchedule'>")
              and isinstance(readable.get("initial"), (int, float)) and math.isfinite(readable["initial"])):
            lr = LinearSchedule(float(readable["initial"]))
        else:
            lr = float(_default(algo_cls, "learning_rate") or 3e-4)
        out["clip_range"] = _constant(_readable(data.get("clip_range")).get("value_schedule"),
                                      _default(algo_cls, "clip_range") or 0.2)
        out["clip_range_vf"] = _constant(_readable(data.get("clip_range_vf")).get("value_schedule"), None)
        out["train_freq"] = _default(algo_cls, "train_freq") or 1
        out["action_noise"] = None  # exploration noise: not used by a deterministic policy
    out["learning_rate"] = lr
    out["lr_schedule"] = FloatSchedule(lr)
    return out


def safe_custom_objects(data: Mapping[str, Any], path: str | os.PathLike[str], algo_cls: type[BaseAlgorithm],
                        run_config: Any = None, env_config: Any = None, source: str | None = None
                        ) -> dict[str, Any]:
    """SB3 ``custom_objects`` replacing every pickled entry of a model's ``data`` with an object
    rebuilt from trusted sources (see the module docstring).

    :param data: the parsed ``data`` JSON (:func:`read_model_data`).
    :param path: the model file (named in errors).
    :param algo_cls: the SB3 algorithm class.
    :param run_config: the run's :class:`~agents.factory.TrainConfig` (its env, policy, schedules).
    :param env_config: the :class:`~overtake_env.envs.EnvConfig` to rebuild the spaces from when
        there is no run config.
    :param source: where the configuration came from (named in errors).
    :raises UntrustedFileError: an entry that cannot be rebuilt, no configuration, or a stored space
        or policy keyword that differs from the rebuilt one.
    """
    from overtake_env.envs.overtake import make_spaces

    path = str(path)
    if "env" in data:  # SB3 never saves it; a string would be given to gymnasium.make (imports a module)
        raise UntrustedFileError("SB3 does not save an env in a model", source=path, key="env",
                                 value=data["env"], expected="no such entry")
    if run_config is not None:
        from .factory import env_config_of

        env_config = env_config_of(run_config)
        source = source or "the run config"
    elif env_config is None:
        raise UntrustedFileError(
            "no config.yaml of its run beside the model (or one folder up) and no env config given: the "
            "spaces and policy cannot be rebuilt from a trusted source", source=path,
            expected=f"the run's config.yaml, or {_trust_hint()}")
    source = source or "the env config"
    action_space, observation_space = make_spaces(env_config)
    from .factory import policy_class_of, policy_kwargs_of
    from .policies import POLICIES

    policy = run_config.policy if run_config is not None else "MlpPolicy"
    if policy not in algo_cls.policy_aliases:
        raise UntrustedFileError(f"not a policy of {algo_cls.__name__}", source=source, key="policy",
                                 value=policy, expected="one of " + ", ".join(algo_cls.policy_aliases))
    stored_kwargs = _readable(data.get("policy_kwargs"))
    if run_config is not None:
        policy_kwargs = policy_kwargs_of(run_config)
        _check_readable(stored_kwargs, policy_kwargs, list(policy_kwargs), path, "policy_kwargs", source)
        extra = {k: v for k, v in stored_kwargs.items() if k not in policy_kwargs}
        policy_kwargs = {**_policy_kwargs_from_file(extra, path), **policy_kwargs}
    else:
        policy_kwargs = _policy_kwargs_from_file(stored_kwargs, path)
    for key, space in (("observation_space", observation_space), ("action_space", action_space)):
        _check_readable(_readable(data.get(key)), space, SPACE_ATTRS, path, key, source)
    if run_config is not None:
        policy_class = policy_class_of(run_config)
    else:  # a project policy named in the readable view of the stored class, else SB3's alias
        named = [cls for name, cls in POLICIES.items() if f"{name}." in json.dumps(data.get("policy_class"))]
        policy_class = named[0] if named else algo_cls.policy_aliases[policy]
    rebuilt: dict[str, Any] = {"policy_class": policy_class,
                               "observation_space": observation_space, "action_space": action_space,
                               "policy_kwargs": policy_kwargs}
    schedules = _schedules(data, algo_cls, run_config, action_space)
    custom: dict[str, Any] = {}
    for key, item in data.items():
        if key in ALWAYS_REPLACED:
            custom[key] = rebuilt[key]
        elif key in SCHEDULES and (run_config is not None or _is_serialized(item)):
            custom[key] = schedules[key]  # with a run config: the config's schedules, as for a new model
        elif _is_serialized(item):
            if key not in REBUILT_BY_SB3:
                raise UntrustedFileError(
                    "a pickled entry that cannot be rebuilt from a trusted source (unpickling it would run "
                    "code stored in the file)", source=path, key=key, value=item.get(":type:", "?"),
                    expected="only the entries " + ", ".join(ALWAYS_REPLACED + SCHEDULES + REBUILT_BY_SB3)
                             + f"; or {_trust_hint()}")
            custom[key] = None
    return custom


#: What SB3 and torch raise for weights that do not fit the policy, or for a damaged file: a bad
#: ``.pth`` member (``torch.load(weights_only=True)``: ``UnpicklingError``), a truncated one
#: (``RuntimeError`` of torch's zip reader, ``EOFError``), a bad CRC (``BadZipFile``).
LOAD_ERRORS: tuple[type[BaseException], ...] = (RuntimeError, ValueError, LookupError, AssertionError,
                                                TypeError, pickle.UnpicklingError, EOFError,
                                                zipfile.BadZipFile)
#: a trusted load also reads the file itself
_READ_ERRORS: tuple[type[BaseException], ...] = (*LOAD_ERRORS, OSError)


def check_weights(raw: bytes, path: str) -> None:
    """Every ``.pth`` member of the model zip ``raw`` must read with ``torch.load(weights_only=True)``
    (tensors and plain containers only): a damaged one raises whatever its bytes lead torch to
    (``UnpicklingError``, ``IndexError``, ``UnicodeDecodeError``, a negative seek, ...), which is
    reported here as one error naming the member, before SB3 loads anything.

    :raises UntrustedFileError: a member is damaged (or its CRC does not match).
    """
    import warnings

    import torch

    with zipfile.ZipFile(io.BytesIO(raw)) as archive:
        for name in archive.namelist():
            if not name.endswith(".pth"):
                continue
            try:
                with warnings.catch_warnings():  # e.g. "Detected pickle protocol 153" of random bytes
                    warnings.simplefilter("ignore")
                    torch.load(io.BytesIO(archive.read(name)), map_location="cpu", weights_only=True)
            except Exception as err:  # any error of a damaged member
                detail = " ".join(str(err).split()).split(". ")[0][:120]
                raise UntrustedFileError(f"the member {name} of the zip is damaged ({type(err).__name__}: "
                                         f"{detail})", source=path,
                                         expected="an SB3 model .zip as the training saved it") from None


def _load_error(err: BaseException, path: str, source: str) -> UntrustedFileError:
    """One line for what SB3 / torch raise when the weights do not fit the rebuilt policy."""
    text = str(err)
    match = re.search(r"size mismatch for ([\w.]+): copying a param with shape torch\.Size\(\[([^\]]*)\]\) "
                      r"from checkpoint, the shape in current model is torch\.Size\(\[([^\]]*)\]\)", text)
    if match:
        return UntrustedFileError(
            f"the stored weights do not fit the policy rebuilt from {source}", source=path,
            key=match.group(1), value=f"shape ({match.group(2)})", expected=f"shape ({match.group(3)})")
    missing = re.search(r"(Missing|Unexpected) key\(s\) in state_dict: ([^\n]*)", text)
    if missing:
        return UntrustedFileError(
            f"the stored weights do not fit the policy rebuilt from {source}: {missing.group(1).lower()} "
            f"parameters {missing.group(2)[:200]}", source=path)
    if isinstance(err, pickle.UnpicklingError):  # torch.load(weights_only=True) of a damaged member
        return UntrustedFileError("the weights in the zip (policy.pth, policy.optimizer.pth or "
                                  "pytorch_variables.pth) are damaged or hold more than tensors", source=path,
                                  expected="an SB3 model .zip as the training saved it")
    if isinstance(err, (EOFError, zipfile.BadZipFile)) or "PytorchStreamReader failed" in text:
        detail = " ".join(text.split()).split(". ")[0][:120]  # torch's first sentence
        return UntrustedFileError(f"a member of the zip is truncated or damaged ({detail})", source=path,
                                  expected="an SB3 model .zip as the training saved it")
    first = " ".join(text.split())[:300]
    return UntrustedFileError(f"cannot load the model with the policy rebuilt from {source}: "
                              f"{type(err).__name__}: {first}", source=path)


def inspect_model_file(path: str | os.PathLike[str], algo_cls: type[BaseAlgorithm] | None = None,
                       run_config: Any = None, env_config: Any = None, source: str | None = None
                       ) -> tuple[bytes, type[BaseAlgorithm], dict[str, Any]]:
    """Read a model zip once and decide, without unpickling anything, how to load it safely.

    :returns: the file's bytes, the algorithm class (``algo_cls``, else read from the file's keys) and
        the ``custom_objects`` of :func:`safe_custom_objects`.
    :raises UntrustedFileError: no such file, not an SB3 zip, another algorithm than ``algo_cls``, or
        see :func:`safe_custom_objects`.
    """
    from .factory import ALGORITHMS

    path = Path(path)
    if not path.is_file():
        raise UntrustedFileError("no such model file", source=str(path), expected="an SB3 model .zip")
    raw = path.read_bytes()  # read once: what is inspected is what SB3 loads
    data = read_model_data(raw, path)
    guessed = guess_algorithm(data)
    if algo_cls is None:
        if guessed is None:
            raise UntrustedFileError("cannot tell which algorithm made the model", source=str(path),
                                     expected="a PPO, SAC, TD3 or DQN model, or the run's config.yaml")
        algo_cls = ALGORITHMS[guessed]
    elif guessed is not None and ALGORITHMS[guessed] is not algo_cls:
        raise UntrustedFileError(f"the file holds a {guessed.upper()} model", source=str(path),
                                 key="algo", value=algo_cls.__name__.lower(), expected=guessed)
    source = source or ("the run config" if run_config is not None else "the env config")
    return raw, algo_cls, safe_custom_objects(data, path, algo_cls, run_config, env_config, source)


def load_sb3_model(path: str | os.PathLike[str], algo_cls: type[BaseAlgorithm] | None = None,
                   run_config: Any = None, env: Any = None, device: str = "cpu", trust: bool = False,
                   env_config: Any = None, source: str | None = None) -> Any:
    """Load an SB3 model zip without unpickling anything from it (see the module docstring).

    :param path: the ``.zip``.
    :param algo_cls: the SB3 algorithm class (None: from the keys of the file's data).
    :param run_config: the run's :class:`~agents.factory.TrainConfig` (spaces, policy, schedules).
    :param env: the vector env to continue training on (``--resume``), or None.
    :param device: torch device.
    :param trust: use SB3's own load (unpickles: runs code stored in the file).
    :param env_config: the env config to rebuild the spaces from when there is no run config.
    :param source: where the configuration came from (named in errors).
    :raises UntrustedFileError: see :func:`inspect_model_file`; weights that do not fit.
    """
    if trust:
        if algo_cls is None:
            raise UntrustedFileError("which algorithm made the model is not known", source=str(path),
                                     expected="the run's config.yaml")
        # the policy class from the run config when there is one: a class the file names by module
        # (``agents.policies.BoundedMeanPolicy`` from a checkout) is not importable from the wheel
        # (``overtake_env.agents.policies``), and the run config is the trusted source of it anyway
        if run_config is not None:
            from .factory import policy_class_of

            trusted: dict[str, Any] | None = {"policy_class": policy_class_of(run_config)}
        else:
            trusted = None
        try:
            check_weights(Path(path).read_bytes(), str(path))
            return algo_cls.load(Path(path), env=env, device=device, custom_objects=trusted)
        except _READ_ERRORS as err:  # a corrupt or truncated file, trusted or not
            raise _load_error(err, str(path), "SB3's own load (--trust-model)") from None
    raw, algo_cls, custom = inspect_model_file(path, algo_cls, run_config, env_config, source)
    check_weights(raw, str(path))
    try:
        return algo_cls.load(io.BytesIO(raw), env=env, device=device, custom_objects=custom)
    except UntrustedFileError:
        raise
    except LOAD_ERRORS as err:
        raise _load_error(err, str(path), source or ("the run config" if run_config is not None
                                                     else "the env config")) from None
