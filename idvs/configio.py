"""Typed YAML config: frozen dataclasses filled from YAML with errors that name the file and field.

Every stage has its own config dataclass; defaults live in `configs/*.yaml`. `load(cls, path)` rejects
unknown keys and wrong types, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")

REPO_ROOT = Path(__file__).resolve().parent.parent
CONFIG_DIR = REPO_ROOT / "configs"


class ConfigError(ValueError):
    """A config file or field is malformed. The message names the file and the field."""


def require(ok: bool, message: str) -> None:
    """A config invariant (``__post_init__``): raise ConfigError(message) unless `ok` (an ``assert`` would
    vanish under ``python -O``). ``from_dict`` prefixes the file and the section."""
    if not ok:
        raise ConfigError(message)


def read_yaml(path: str | Path) -> Any:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        with open(path) as f:
            return yaml.safe_load(f)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}:{where} invalid YAML ({getattr(e, 'problem', e)})") from None


def _coerce(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{where}: expected one of {list(args)}, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _coerce(a, value, where)
            except ConfigError as e:
                errors.append(str(e))
        raise ConfigError(errors[0] if errors else f"{where}: invalid value {value!r}")
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        return from_dict(tp, value, where)
    if origin in (list, tuple):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {type(value).__name__}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise ConfigError(f"{where}: expected {len(args)} items, got {len(value)}")
            return tuple(_coerce(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        item = args[0] if args else Any
        out = [_coerce(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(out) if origin is tuple else out
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        kt, vt = args if args else (Any, Any)
        return {_coerce(kt, k, where): _coerce(vt, v, f"{where}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def from_dict(cls: type[T], data: dict, where: str = "") -> T:
    """Build dataclass `cls` from a mapping; unknown keys and wrong types raise ConfigError."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {unknown}; known: {sorted(fields)}")
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _coerce(hints[name], value, f"{where}.{name}" if where else name)
    try:
        return cls(**kwargs)
    except TypeError as e:
        raise ConfigError(f"{where}: {e}") from None
    except (ValueError, AssertionError) as e:  # __post_init__ invariants
        raise ConfigError(f"{where}: invalid {cls.__name__}: {e}") from None


def load(cls: type[T], path: str | Path, section: str | None = None) -> T:
    """Load dataclass `cls` from YAML file `path` (optionally one top-level `section` of it)."""
    data = read_yaml(path)
    if section is not None:
        if not isinstance(data, dict) or section not in data:
            raise ConfigError(f"{path}: missing section '{section}'")
        data = data[section]
    return from_dict(cls, data, where=f"{path}" + (f":{section}" if section else ""))


def named_config(name_or_path: str | Path, folder: Path, what: str) -> Path:
    """A config by name (``folder/<name>.yaml``) or by path (anything ending in .yaml / .yml, used as is);
    an unknown name raises ConfigError listing the known ones."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        return p
    path = folder / f"{name_or_path}.yaml"
    if not path.is_file():
        known = sorted(q.stem for q in folder.glob("*.yaml"))
        raise ConfigError(f"unknown {what} '{name_or_path}' (no {path}); known: {known}")
    return path


def read_extends(path: Path, resolve: Callable[[str], Path], _seen: tuple[Path, ...] = ()) -> tuple[Any, str]:
    """The YAML at `path` with a top-level ``extends: NAME`` resolved: the data of ``resolve(NAME)`` (itself
    possibly extending another) with this file's keys laid over it (``deep_merge``). A relative ``.yaml`` path is
    read beside the extending file when it is there (an A/B arm next to its base). Returns (data, where); a
    file that is not a mapping comes back as read, for the caller to reject with what it expected."""
    if path.resolve() in _seen:
        raise ConfigError(f"{path}: 'extends' loops back to itself ({' -> '.join(str(q) for q in _seen)})")
    data = read_yaml(path)
    if not isinstance(data, dict) or "extends" not in data:
        return data, str(path)
    data = dict(data)
    parent = str(data.pop("extends"))
    beside = path.parent / parent  # an absolute `parent` stays itself
    base = beside if beside.suffix in (".yaml", ".yml") and beside.is_file() else resolve(parent)
    base_data, where = read_extends(base, resolve, (*_seen, path.resolve()))
    if not isinstance(base_data, dict):
        raise ConfigError(f"{where}: expected a mapping (extended by {path})")
    return deep_merge(base_data, data), f"{where} + {path.name}"


def deep_merge(base: Any, over: Any) -> Any:
    """`over` laid over `base`: mappings merge key by key (recursively), anything else is replaced."""
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            out[k] = deep_merge(base[k], v) if k in base else v
        return out
    return over


def load_preset(cls: type[T], base: Path, preset: str | Path, section: str | None = None) -> T:
    """A named preset as an overlay over one default file (RVT-style experiment overlays).

    ``preset`` is ``"default"`` or the file's own default name (``base`` alone), a name ``N`` (the overlay
    ``<base stem>_N.yaml`` beside ``base``, holding only the keys that differ), or a path to a full YAML file.
    """
    preset_s = str(preset)
    p = Path(preset_s)
    if p.suffix in (".yaml", ".yml"):
        return load(cls, p, section)
    data = read_yaml(base)
    default_name = data.get("preset", "default") if isinstance(data, dict) else "default"
    where = f"{base}"
    if preset_s not in ("default", default_name):
        over = base.with_name(f"{base.stem}_{preset_s}.yaml")
        if not over.is_file():
            known = sorted(q.stem[len(base.stem) + 1:] for q in base.parent.glob(f"{base.stem}_*.yaml"))
            raise ConfigError(f"{base}: unknown preset '{preset_s}'; known: {[default_name, *known]}")
        data = deep_merge(data, read_yaml(over) or {})
        where = f"{base} + {over.name}"
    if isinstance(data, dict):
        data = {k: v for k, v in data.items() if k != "preset"}
    if section is not None:
        if not isinstance(data, dict) or section not in data:
            raise ConfigError(f"{where}: missing section '{section}'")
        data = data[section]
    return from_dict(cls, data, where=where + (f":{section}" if section else ""))


def to_dict(obj: Any) -> Any:
    """Dataclass (nested) -> plain YAML-able structure."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list | tuple):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj
