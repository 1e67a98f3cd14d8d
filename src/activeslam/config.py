"""Typed configuration: dataclasses <-> plain dicts <-> YAML, strictly checked.

Every configurable part of the project is a (possibly nested) dataclass with a
docstring per field. :func:`from_dict` builds one from a mapping and rejects an
unknown key (naming the valid ones) or an ill-typed value (naming the field), so
a typo in a YAML file is an error, never silently ignored. :func:`to_dict` and
:func:`save_yaml` write the whole config next to every run.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from activeslam.errors import ConfigError

T = TypeVar("T")

__all__ = [
    "builtin_spec_names",
    "spec_file",
    "from_dict",
    "to_dict",
    "read_yaml",
    "load_yaml",
    "update_from_yaml",
    "save_yaml",
    "replace_from_dict",
]


def to_dict(config: Any) -> dict[str, Any]:
    """Convert a dataclass (recursively) to a dict of plain YAML/JSON types."""
    if not dataclasses.is_dataclass(config):
        raise TypeError(f"expected a dataclass instance, got {type(config).__name__}")
    return _plain(dataclasses.asdict(config))


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return value.item()
    return value


def from_dict(cls: type[T], data: Mapping[str, Any] | None, *, where: str = "") -> T:
    """Build dataclass ``cls`` from ``data``, checking every key and type.

    Args:
        cls: the dataclass type.
        data: a mapping of field names to values; missing fields keep defaults.
        where: a prefix for error messages (a file name or a parent field).

    Raises:
        ConfigError: on an unknown key (the message lists the valid keys) or a
            value whose type does not match the field's annotation.
    """
    data = {} if data is None else data
    prefix = f"{where}: " if where else ""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix}expected a mapping for {cls.__name__}, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"{prefix}unknown key(s) {unknown} for {cls.__name__}; valid keys: {sorted(fields)}"
        )
    kwargs = {}
    for name, value in data.items():
        field_where = f"{where}.{name}" if where else name
        kwargs[name] = _coerce(hints[name], value, field_where)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{prefix}{exc}") from exc


def replace_from_dict(config: T, data: Mapping[str, Any] | None, *, where: str = "") -> T:
    """Return a copy of ``config`` with the (nested) overrides in ``data`` applied."""
    merged = _deep_merge(to_dict(config), dict(data or {}))
    return from_dict(type(config), merged, where=where)


def _deep_merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _coerce(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(arg, value, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(f"{where}: {value!r} does not match {tp}")
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{where}: {value!r} is not one of {list(args)}")
        return value
    if dataclasses.is_dataclass(tp):
        if dataclasses.is_dataclass(value) and isinstance(value, tp):
            return value
        return from_dict(tp, value, where=where)
    if origin in (tuple,):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if not args:
            return tuple(value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{where}: expected {len(args)} items, got {len(value)}")
        return tuple(
            _coerce(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if origin in (list,):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        inner = args[0] if args else Any
        return [_coerce(inner, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if origin in (dict,):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        if len(args) == 2 and dataclasses.is_dataclass(args[1]):  # e.g. dict[str, Variant]
            return {k: _coerce(args[1], v, f"{where}.{k}") for k, v in value.items()}
        return dict(value)
    return _coerce_scalar(tp, value, where)


def _coerce_scalar(tp: Any, value: Any, where: str) -> Any:
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if isinstance(tp, type) and not isinstance(value, tp):
        raise ConfigError(f"{where}: expected {tp.__name__}, got {value!r}")
    return value


def read_yaml(path: str | Path) -> dict[str, Any]:
    """The mapping in a YAML file (empty file: {}); errors name the file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config ({exc.strerror})") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{where}: invalid YAML ({problem})") from None
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: expected a mapping of config keys, got {type(data).__name__}")
    return dict(data)


def load_yaml(cls: type[T], path: str | Path) -> T:
    """Read dataclass ``cls`` from a YAML file; errors name the file and field."""
    return from_dict(cls, read_yaml(path), where=str(path))


def update_from_yaml(config: T, path: str | Path) -> T:
    """``config`` with only the keys the YAML file states replaced (checked, nested)."""
    return replace_from_dict(config, read_yaml(path), where=str(path))


def save_yaml(config: Any, path: str | Path) -> None:
    """Write a dataclass config as YAML (atomically: write then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(yaml.safe_dump(to_dict(config), sort_keys=False))
    tmp.replace(path)


def builtin_spec_names(specs_dir: str | Path) -> list[str]:
    """The names of the built-in specs (the YAML files) in ``specs_dir``."""
    return sorted(p.stem for p in Path(specs_dir).glob("*.yaml"))


def spec_file(spec: str | Path, specs_dir: str | Path) -> Path:
    """A spec argument as a file: a YAML path, or the name of a built-in spec of
    ``specs_dir``; otherwise one line naming the built-in specs."""
    path, names = Path(spec), builtin_spec_names(specs_dir)
    if not path.is_file() and str(spec) in names:
        path = Path(specs_dir) / f"{spec}.yaml"
    if not path.is_file():
        raise ConfigError(f"{spec}: no such spec file (built-in specs: {names})")
    return path
