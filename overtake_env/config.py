"""Validated, frozen configuration objects loaded from YAML.

Every number a user may change lives in one YAML file under ``configs/`` and is read into a frozen
dataclass. Each field of such a dataclass is declared with :func:`spec`, which carries its default,
its admissible range, its unit and a one-line description. :func:`build` turns a plain mapping (from
``yaml.safe_load``, from Python, or from ``--set key.sub=value`` overrides) into the dataclass and
raises a single :class:`ConfigError` naming the file, the key, the value and what was expected for

- unknown keys (with the closest known key suggested),
- wrong types (``mass: heavy``, a bool where a number is expected, ...),
- values out of range (``mass: -3``), lists of the wrong length,
- cross-field impossibilities, checked by the dataclass's ``_check`` method.

Values are validated when loaded, never later when they would first blow up.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import numbers
import os
import re
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, TypeVar, get_args, get_origin

import numpy as np
import yaml

__all__ = [
    "CONFIG_DIR",
    "ConfigError",
    "ConfigMapping",
    "SafeLoader",
    "apply_overrides",
    "build",
    "config_to_dict",
    "find_config",
    "keys_table",
    "load_yaml",
    "parse_overrides",
    "read_layered",
    "safe_load",
    "spec",
    "with_base",
]

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

#: a config dataclass
T = TypeVar("T", bound="DataclassInstance")


def _config_dir() -> Path:
    """``OVERTAKE_ENV_CONFIGS`` if set; else ``configs/`` of the source checkout this package is
    imported from (a checkout or an editable install: ``pyproject.toml`` beside the package); else
    the copy packaged as ``overtake_env/configs`` (an installed wheel: the same files, mapped from
    the repository's ``configs/`` at build time)."""
    if os.environ.get("OVERTAKE_ENV_CONFIGS"):
        return Path(os.environ["OVERTAKE_ENV_CONFIGS"])
    package = Path(__file__).resolve().parent
    checkout = package.parent / "configs"
    if checkout.is_dir() and (package.parent / "pyproject.toml").is_file():
        return checkout
    return package / "configs"


#: Root of the shipped configuration files (override with ``OVERTAKE_ENV_CONFIGS``).
CONFIG_DIR = _config_dir()


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range.

    :param message: what is wrong, in words.
    :param source: the file (or ``"<dict>"``, ``"--set"``) the value came from.
    :param key: the dotted key, e.g. ``"reward.K_overtake"``.
    :param value: the offending value.
    :param expected: what would have been accepted.
    """

    def __init__(
        self,
        message: str = "",
        *,
        source: str | None = None,
        key: str | None = None,
        value: Any = None,
        expected: str | None = None,
    ) -> None:
        self.message = message
        self.source = source
        self.key = key
        self.value = value
        self.expected = expected
        parts = []
        if source:
            parts.append(f"{source}:")
        if key:
            shown = repr(value)
            if len(shown) > 120:  # a whole file read as one value is not echoed back
                shown = shown[:100] + f"... ({len(shown)} characters)"
            parts.append(f"{key} = {shown}:")
        if message:
            parts.append(message)
        if expected:
            parts.append(f"(expected {expected})")
        super().__init__(" ".join(parts))


class ConfigMapping(Mapping[str, Any]):
    """Read access to a config dataclass as a mapping of its fields, for code written against dict
    configs (highway-env's ``env.unwrapped.config["duration"]``): ``cfg["episode"]["duration"]`` is
    ``cfg.episode.duration``; ``keys()``, ``items()``, ``in``, ``get`` and ``dict(cfg)`` work on the
    fields (one level: a section is itself a ``ConfigMapping``). Read-only, as the dataclass is frozen;
    :meth:`to_dict` is a plain nested copy. Dotted keys (``cfg["episode.duration"]``) are not keys.
    """

    __slots__ = ()

    def __getitem__(self, key: str) -> Any:
        names = _field_names(type(self))
        if key not in names:
            raise KeyError(self._missing_key(key, names))
        return getattr(self, key)

    def __iter__(self) -> typing.Iterator[str]:
        return iter(_field_names(type(self)))

    def __len__(self) -> int:
        return len(_field_names(type(self)))

    def to_dict(self) -> dict[str, Any]:
        """A plain nested dict of every value (lists for tuples), as :func:`config_to_dict`."""
        return config_to_dict(self)

    def _missing_key(self, key: Any, names: tuple[str, ...]) -> str:
        """The message of the ``KeyError`` of an unknown key."""
        head, _, rest = str(key).partition(".")
        if rest and head in names:
            return (f"{key!r}: dotted keys are for overrides; read config[{head!r}][{rest.split('.')[0]!r}]"
                    + "".join(f"[{part!r}]" for part in rest.split(".")[1:]))
        close = difflib.get_close_matches(str(key), list(names), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        return f"{key!r} is not a key of {type(self).__name__}{hint} (keys: {', '.join(names)})"


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def spec(
    default: Any = dataclasses.MISSING,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    length: int | None = None,
    unit: str = "",
    doc: str = "",
) -> Any:
    """Declare a config field with its default, admissible range, unit and description.

    :param default: default value (lists are stored as tuples; mutable defaults are copied).
    :param lo: lower bound (inclusive unless ``lo_open``).
    :param hi: upper bound (inclusive unless ``hi_open``).
    :param length: required length of a list field.
    :param unit: SI unit, shown in errors and docs.
    :param doc: one-line description.
    """
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "length": length,
            "unit": unit, "doc": doc}
    if isinstance(default, list | dict) or dataclasses.is_dataclass(default):
        value = default
        return dataclasses.field(default_factory=lambda: _copy_default(value), metadata=meta)
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _copy_default(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(value)
    if isinstance(value, dict):
        return dict(value)
    return value


def _range_text(meta: Mapping[str, Any]) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    if lo is not None and hi is not None:
        left = "(" if meta.get("lo_open") else "["
        right = ")" if meta.get("hi_open") else "]"
        return f"a value in {left}{lo}, {hi}{right}{unit}"
    if lo is not None:
        return f"a value {'>' if meta.get('lo_open') else '>='} {lo}{unit}"
    if hi is not None:
        return f"a value {'<' if meta.get('hi_open') else '<='} {hi}{unit}"
    return f"a value{unit}"


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp))
    if origin in (tuple, list):
        args = get_args(tp)
        return f"a list of {_type_name(args[0])}" if args else "a list"
    if tp is type(None):
        return "null"
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return f"a mapping ({tp.__name__})"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp)))


def _coerce(tp: Any, value: Any, *, source: str, key: str, meta: Mapping[str, Any]) -> Any:
    """Check ``value`` against the annotation ``tp`` and return it in canonical form."""
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(arg, value, source=source, key=key, meta=meta)
            except ConfigError as err:
                errors.append(err)
        if len(errors) == 1:
            raise errors[0]
        raise ConfigError("wrong type", source=source, key=key, value=value, expected=_type_name(tp))
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError("not a known choice", source=source, key=key, value=value,
                              expected=_type_name(tp))
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if dataclasses.is_dataclass(value) and isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError("wrong type", source=source, key=key, value=value,
                              expected=_type_name(tp))
        return build(tp, value, source=source, prefix=key)
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise ConfigError("wrong type", source=source, key=key, value=value,
                              expected=_type_name(tp))
        length = meta.get("length")
        if length is not None and len(value) != length:
            raise ConfigError(f"list of length {len(value)}", source=source, key=key, value=value,
                              expected=f"a list of exactly {length} numbers")
        item_args = [a for a in get_args(tp) if a is not Ellipsis]
        item_tp = item_args[0] if item_args else Any
        item_meta = {k: v for k, v in meta.items() if k != "length"}
        return tuple(
            _coerce(item_tp, item, source=source, key=f"{key}[{i}]", meta=item_meta)
            if item_tp is not Any else item
            for i, item in enumerate(value)
        )
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError("wrong type", source=source, key=key, value=value, expected="true or false")
        return value
    if tp is int:
        if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError("wrong type", source=source, key=key, value=value,
                                  expected="an integer")
        value = int(value)  # numpy integers too
        _check_range(float(value), source=source, key=key, meta=meta)
        return value
    if tp is float:
        if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):  # numpy numbers too
            raise ConfigError("wrong type", source=source, key=key, value=value, expected="a number")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError("not finite", source=source, key=key, value=value,
                              expected="a finite number")
        _check_range(value, source=source, key=key, meta=meta)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError("wrong type", source=source, key=key, value=value, expected="a string")
        return value
    if tp is Any:
        return value
    if isinstance(tp, type) and isinstance(value, tp):
        return value
    raise ConfigError("wrong type", source=source, key=key, value=value, expected=_type_name(tp))


def _check_range(value: float, *, source: str, key: str, meta: Mapping[str, Any]) -> None:
    lo, hi = meta.get("lo"), meta.get("hi")
    bad = False
    if lo is not None:
        bad |= value <= lo if meta.get("lo_open") else value < lo
    if hi is not None:
        bad |= value >= hi if meta.get("hi_open") else value > hi
    if bad:
        raise ConfigError("out of range", source=source, key=key, value=value,
                          expected=_range_text(meta))


def build(cls: type[T], data: Mapping[str, Any] | None, *, source: str = "<dict>", prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, validating every value.

    :param cls: a dataclass whose fields are declared with :func:`spec`.
    :param data: mapping of key to value; missing keys take their defaults.
    :param source: where the data came from (a file path), named in errors.
    :param prefix: dotted path of this mapping inside a larger config, named in errors.
    :raises ConfigError: on unknown keys, wrong types, values out of range, failed cross-checks.
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError("wrong type", source=source, key=prefix or "<root>", value=data,
                          expected=f"a mapping ({cls.__name__})")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = typing.get_type_hints(cls)
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise ConfigError("unknown key" + (f"; {hint.strip()}" if hint else ""), source=source,
                              key=_join(prefix, key),
                              value=data[key], expected="one of " + ", ".join(sorted(fields)))
    kwargs = {}
    for name, field in fields.items():
        full = _join(prefix, name)
        if name in data:
            kwargs[name] = _coerce(hints[name], data[name], source=source, key=full,
                                   meta=field.metadata)
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError("missing required key", source=source, key=full, value=None,
                              expected=_type_name(hints[name]))
    obj = cls(**kwargs)
    check = getattr(obj, "_check", None)
    if check is not None:
        try:
            check()
        except ConfigError as err:
            if err.source is None:
                raise ConfigError(err.message, source=source, key=_join(prefix, err.key) if err.key else
                                  None, value=err.value, expected=err.expected) from None
            raise
        except ValueError as err:
            raise ConfigError(str(err), source=source) from None
    return obj


def _join(prefix: str, key: Any) -> str:
    return f"{prefix}.{key}" if prefix else str(key)


def load_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a YAML mapping with ``yaml.safe_load``; an empty file gives ``{}``.

    :raises ConfigError: if the file is missing, is not valid YAML or is not a mapping.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"cannot read config file: {err.strerror}", source=str(path)) from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"not UTF-8 text (byte {err.start}: {err.object[err.start:err.start + 1]!r})",
                          source=str(path), expected="a YAML text file") from None
    try:
        data = safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"invalid YAML: {err}", source=str(path)) from None
    except RecursionError:
        raise ConfigError("nested too deeply", source=str(path), expected="a config mapping") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError("the file must hold a mapping of keys to values", source=str(path),
                          key="<root>", value=data, expected="a mapping")
    return data


def find_config(kind: str, name: str | os.PathLike[str]) -> Path:
    """Resolve a config by name (``configs/<kind>/<name>.yaml``) or by path.

    :param kind: sub-folder of ``configs/``: ``vehicles``, ``env``, ``train``, ``sweep``.
    :param name: a bare name such as ``"compact_ev"`` or a path to a YAML file.
    :raises ConfigError: if nothing matches, listing the shipped names.
    """
    candidate = Path(name)
    if candidate.suffix in (".yaml", ".yml") or candidate.exists():
        if candidate.is_file():
            return candidate
        raise ConfigError("no such config file", source=str(candidate))
    path = CONFIG_DIR / kind / f"{name}.yaml"
    if path.is_file():
        return path
    known = sorted(p.stem for p in (CONFIG_DIR / kind).glob("*.yaml"))
    raise ConfigError(f"unknown {kind} config", key=kind, value=str(name),
                      expected="a path to a YAML file or one of " + ", ".join(known))


def read_layered(kind: str, name: str | os.PathLike[str], _seen: tuple[Path, ...] = ()
                 ) -> tuple[dict[str, Any], str]:
    """The raw mapping of a config file with its ``extends:`` chain merged, base first; returns
    (data, source).

    Every file extends ``base`` (``configs/<kind>/base.yaml``, where every key of the kind has its
    value) unless it names another file (``extends: NAME``) or none (``extends: null``); the kind's
    own base extends nothing. A bare name is the file of that name beside the extending file if there
    is one, else the packaged config of that name: a scenario or train config written anywhere can
    ``extends: base``.

    :raises ConfigError: on a missing file, a circular chain or a non-string ``extends``.
    """
    path = find_config(kind, name)
    if path.resolve() in _seen:
        raise ConfigError("circular extends", source=str(path), key="extends", value=str(name))
    data = load_yaml(path)
    packaged_base = path.resolve() == (CONFIG_DIR / kind / "base.yaml").resolve()
    parent = data.pop("extends", None if packaged_base else "base")
    if parent is None:
        return data, str(path)
    if not isinstance(parent, str):
        raise ConfigError("wrong type", source=str(path), key="extends", value=parent,
                          expected=f"the name of another {kind} config (or null)")
    sibling = path.parent / (parent if parent.endswith((".yaml", ".yml")) else f"{parent}.yaml")
    base, _ = read_layered(kind, sibling if sibling.is_file() and sibling.resolve() != path.resolve()
                           else parent, (*_seen, path.resolve()))
    return apply_overrides(base, data), str(path)


def with_base(kind: str, data: Mapping[str, Any]) -> dict[str, Any]:
    """A config mapping not read from a file (``extends`` as in :func:`read_layered`, default
    ``base``) merged over its base."""
    data = dict(data)
    parent = data.pop("extends", "base")
    if parent is None:
        return data
    base, _ = read_layered(kind, parent)
    return apply_overrides(base, data)


class SafeLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``1e-4`` as a float (YAML 1.2), not as the string '1e-4'.

    PyYAML follows YAML 1.1, whose floats need a dot (``1.0e-4``); a learning rate written ``1e-4``
    would otherwise reach SB3 as a string.
    """


SafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def safe_load(text: str) -> Any:
    """``yaml.safe_load`` with :class:`SafeLoader` (floats such as ``1e-4`` included)."""
    return yaml.load(text, Loader=SafeLoader)


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """Parse ``["reward.K_overtake=2", "vehicle_model=full"]`` into a nested dict.

    Values are parsed with ``yaml.safe_load``, so ``2`` is an int, ``2.5`` a float, ``true`` a bool,
    ``[1, 2]`` a list, and anything else a string.

    :raises ConfigError: on an item without ``=`` or with an empty key.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            raise ConfigError("an override must read key.sub=value", source="--set", key=key or item,
                              value=item, expected="key.sub=value")
        try:
            value = safe_load(raw) if raw.strip() else ""
        except yaml.YAMLError:
            value = raw
        _set_dotted(out, key.split("."), value)
    return out


def _set_dotted(target: dict[str, Any], parts: list[str], value: Any) -> None:
    for part in parts[:-1]:
        nxt = target.get(part)
        if not isinstance(nxt, dict):
            nxt = {}
            target[part] = nxt
        target = nxt
    target[parts[-1]] = value


def apply_overrides(
    data: Mapping[str, Any], overrides: Mapping[str, Any] | Sequence[str] | None, _prefix: str = ""
) -> dict[str, Any]:
    """Return ``data`` deep-merged with ``overrides``.

    :param data: the base mapping (not modified).
    :param overrides: a nested mapping, a mapping with dotted keys (``{"reward.K_goback": 1}``) or a
        list of ``key.sub=value`` strings.
    """
    merged = _deep_copy(data)
    if not overrides:
        return merged
    if isinstance(overrides, str):
        overrides = [overrides]
    if not isinstance(overrides, Mapping):
        overrides = parse_overrides(list(overrides))
    for key, value in overrides.items():
        parts = str(key).split(".")
        if not all(parts):
            raise ConfigError(f"key {_prefix + str(key)!r} has an empty part", source="overrides",
                              key=_prefix + str(key), value=value, expected="keys like 'reward.K_goback'")
        if isinstance(value, Mapping):
            node = merged
            for part in parts:
                if not isinstance(node.get(part), dict):
                    node[part] = {}
                node = node[part]
            node.update(apply_overrides(node, value, _prefix=f"{_prefix}{key}."))
        else:
            _set_dotted(merged, parts, value)
    return merged


def _deep_copy(data: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _deep_copy(v) if isinstance(v, Mapping) else v for k, v in data.items()}


def keys_table(cls: type, defaults: Mapping[str, Any], prefix: str = "") -> list[dict[str, str]]:
    """One row per leaf key of the config dataclass ``cls`` (nested sections as ``section.key``):
    ``key``, ``default`` (from the ``defaults`` mapping, e.g. a base YAML), ``unit``, ``range`` and
    ``meaning`` (the field's doc); for the tables of every key in the docs."""
    hints = typing.get_type_hints(cls)
    rows = []
    for f in dataclasses.fields(cls):
        key = prefix + f.name
        tp = hints.get(f.name, f.type)
        value = defaults.get(f.name) if isinstance(defaults, Mapping) else None
        if isinstance(tp, type) and dataclasses.is_dataclass(tp):
            rows += keys_table(tp, value if isinstance(value, Mapping) else {}, key + ".")
            continue
        meta = f.metadata
        bounds = _range_text(meta).removeprefix("a value").strip().removeprefix("in ") if (
            meta.get("lo") is not None or meta.get("hi") is not None) else ""
        if meta.get("unit"):
            bounds = bounds.removesuffix(meta["unit"]).strip()
        choices = get_args(tp) if get_origin(tp) is Literal else ()
        rows.append({"key": key, "default": "" if value is None and f.name not in defaults else
                     json.dumps(value, ensure_ascii=False),
                     "unit": meta.get("unit", ""), "range": bounds or " / ".join(map(str, choices)),
                     "meaning": meta.get("doc", "")})
    return rows


def config_to_dict(obj: Any) -> Any:
    """Plain, YAML-safe representation of a config dataclass (tuples become lists)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: config_to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [config_to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: config_to_dict(v) for k, v in obj.items()}
    return obj
