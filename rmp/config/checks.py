"""The checks every section's validation is made of: a number within bounds, a whole number, one
of a list, an array of a shape, and a walk of nested keys; each a one-line UserError naming the key."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Iterator, Mapping, Optional

import numpy as np

from rmp.config.yaml_files import MAX_LIST, refuse_beyond_float
from rmp.errors import UserError

SHOWN = 80  # characters of a value an error echoes


def shown(value: Any) -> str:
    """``value`` as an error echoes it: its repr, cut to SHOWN characters."""
    text = repr(value)
    return text if len(text) <= SHOWN else f"{text[: SHOWN - 3]}... ({len(text)} characters)"


def representable(node: Any, key: str = "") -> None:
    """Refuse, naming the key, what no check below can take: an integer too large for a float (in
    any numeric key) and a list of more than MAX_LIST items (before its items are looked at)."""
    if dataclasses.is_dataclass(node):
        node = {f.name: getattr(node, f.name) for f in dataclasses.fields(node)}
    if isinstance(node, Mapping):
        for name, value in node.items():
            representable(value, f"{key}.{name}" if key else str(name))
    elif isinstance(node, (list, tuple)):
        if len(node) > MAX_LIST:
            raise UserError(f"{key} holds {len(node)} items; a list holds at most {MAX_LIST}")
        for value in node:
            representable(value, key)
    elif isinstance(node, int) and not isinstance(node, bool):
        refuse_beyond_float(node, key)


def number(
    value: Any, name: str, *, low: Optional[float] = None, strict: bool = True, high: Optional[float] = None
) -> float:
    """``value`` as a finite float within the given bounds, else a UserError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UserError(f"{name} must be a finite number; got {shown(value)}")
    if low is not None and (value <= low if strict else value < low):
        raise UserError(f"{name} must be {'>' if strict else '>='} {low:g}; got {shown(value)}")
    if high is not None and value > high:
        raise UserError(f"{name} must be <= {high:g}; got {shown(value)}")
    return float(value)


def whole(value: Any, name: str, low: float = 0, strict: bool = True) -> int:
    """``value`` as a whole number > ``low`` (>= when not ``strict``)."""
    x = number(value, name, low=low, strict=strict)
    if x != int(x):
        raise UserError(f"{name} must be a whole number; got {x:g}")
    return int(x)


def choice(value: Any, name: str, allowed: Iterable[str]) -> str:
    allowed = tuple(allowed)
    if value not in allowed:
        raise UserError(f"{name} must be one of {', '.join(allowed)}; got {shown(value)}")
    return value


def array(value: Any, name: str, shape: tuple[int, ...], why: str = "") -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (-1 for any length); ``why`` says, after
    the message, where the shape comes from and what to change."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        a = None
    ok = a is not None and a.ndim == len(shape) and all(s in (-1, n) for s, n in zip(shape, a.shape))
    if not ok or not np.all(np.isfinite(a)):
        want = "x".join("n" if s == -1 else str(s) for s in shape)
        raise UserError(
            f"{name} must be a {want} array of finite numbers; got {shown(value)}{why and ': ' + why}"
        )
    return a


def memory(limit_gb: float, key: str, value: float, floats: float) -> None:
    """Refuse work that would hold more than ``limit_gb`` (sim.max_memory_gb) of float64 values,
    naming the key (and its ``value``) that makes it large and the estimate."""
    need = floats * 8 / 1e9
    if not need <= limit_gb:
        raise UserError(
            f"{key} = {value:g} would need about {need:.3g} GB of arrays; sim.max_memory_gb is "
            f"{limit_gb:g}: raise it (sim.max_memory_gb={need * 1.5:.3g}) to go ahead"
        )


def leaves(node: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted key, value) of every leaf of nested mappings."""
    if isinstance(node, Mapping):
        for key, value in node.items():
            yield from leaves(value, f"{prefix}{key}.")
    else:
        yield prefix[:-1], node
