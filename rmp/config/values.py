"""A typed config as data: its plain form (what workers receive and hashes are taken of), back
again without checks, a copy with keys changed (checked), one key's value, YAML."""

from __future__ import annotations

import dataclasses
import json
import typing
from enum import Enum
from functools import lru_cache
from typing import Any, Mapping

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmp.config import schema
from rmp.config.validate import validate
from rmp.errors import UserError, one_line


def plain(cfg: schema.RmpConfig) -> dict:
    """The config as plain data (enums as their values), JSON-ready, in the schema's key order."""
    return _plain(cfg)


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def from_plain(data: Mapping) -> schema.RmpConfig:
    """The typed config of :func:`plain`'s data, which was checked when it was made: a worker's
    task does not re-validate."""
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema.RmpConfig), data))


def canonical_json(cfg: schema.RmpConfig) -> bytes:
    """The bytes the config's hashes are taken of."""
    return json.dumps(plain(cfg), sort_keys=True).encode()


def replaced(cfg: schema.RmpConfig, values: Mapping[str, Any], check: bool = True) -> schema.RmpConfig:
    """``cfg`` with dotted keys set to ``values`` (a sweep's axes, a study's sample), converted to
    the keys' types and checked as a composed config is (a worker, given values its planner
    checked, passes ``check=False``). A value that is already of its key's scalar type (an
    int for a float, an enum's name for an enum) is set directly; any other goes through
    OmegaConf, which converts it or says why not (50 ms a call)."""
    made = cfg
    for key, value in values.items():
        made = _set(made, key.split("."), value)
        if made is None:
            return _converted(cfg, values, check)
    return validate(made) if check else made


def _set(node: Any, parts: list[str], value: Any) -> Any:
    """``node`` with the field at ``parts`` set to ``value`` (dataclasses copied along the path),
    or None where :func:`_scalar` cannot type the value."""
    name = parts[0]
    if not dataclasses.is_dataclass(node) or name not in type_hints(type(node)):
        return None
    if len(parts) > 1:
        inner = _set(getattr(node, name), parts[1:], value)
    else:
        inner = _scalar(type_hints(type(node))[name], value)
    return None if inner is None else dataclasses.replace(node, **{name: inner})


@lru_cache(maxsize=None)
def type_hints(cls: type) -> dict[str, Any]:
    """The evaluated field types of a schema dataclass (cached)."""
    return typing.get_type_hints(cls)


def _scalar(hint: Any, value: Any) -> Any:
    """``value`` as a field of type ``hint`` holds it (float, int, bool, str, an enum, or
    Optional of one), or None where OmegaConf's conversion is needed."""
    if typing.get_origin(hint) is typing.Union:
        options = [h for h in typing.get_args(hint) if h is not type(None)]
        return _scalar(options[0], value) if len(options) == 1 and value is not None else None
    kind = type(value)
    if hint is float and kind in (float, int):
        return float(value)
    if hint in (int, bool, str) and kind is hint:
        return value
    if isinstance(hint, type) and issubclass(hint, Enum) and isinstance(value, str):
        return hint[value] if value in hint.__members__ else None
    return None


def _converted(cfg: schema.RmpConfig, values: Mapping[str, Any], check: bool) -> schema.RmpConfig:
    """:func:`replaced` through OmegaConf's typed nodes."""
    node = OmegaConf.structured(cfg)
    for key, value in values.items():
        try:
            OmegaConf.update(node, key, value, merge=False)
        except OmegaConfBaseException as exc:
            whole = isinstance(value, float) and value.is_integer()  # a grid's 2.0 for an integer key
            if not whole or not _updated(node, key, int(value)):
                raise UserError(f"{key}: {one_line(exc).split(' full_key:')[0]}") from None
    made = OmegaConf.to_object(node)
    return validate(made) if check else made


def _updated(node, key: str, value: Any) -> bool:
    try:
        OmegaConf.update(node, key, value, merge=False)
    except OmegaConfBaseException:
        return False
    return True


def select(cfg: schema.RmpConfig, key: str, default: Any = None) -> Any:
    """The value at a dotted key as plain data (enums as their values), or ``default``."""
    node = cfg
    for part in key.split("."):
        if dataclasses.is_dataclass(node) and part in {f.name for f in dataclasses.fields(node)}:
            node = getattr(node, part)
        elif isinstance(node, Mapping) and part in node:
            node = node[part]
        else:
            return default
    return _plain(node)
