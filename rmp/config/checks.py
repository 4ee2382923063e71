"""The checks every section's validation is made of: a number within bounds, a whole number, one
of a list, an array of a shape, and a walk of nested keys; each a one-line UserError naming the key."""

from __future__ import annotations

import math
from typing import Any, Iterable, Iterator, Mapping, Optional

import numpy as np

from rmp.errors import UserError


def number(
    value: Any, name: str, *, low: Optional[float] = None, strict: bool = True, high: Optional[float] = None
) -> float:
    """``value`` as a finite float within the given bounds, else a UserError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UserError(f"{name} must be a finite number; got {value!r}")
    if low is not None and (value <= low if strict else value < low):
        raise UserError(f"{name} must be {'>' if strict else '>='} {low:g}; got {value!r}")
    if high is not None and value > high:
        raise UserError(f"{name} must be <= {high:g}; got {value!r}")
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
        raise UserError(f"{name} must be one of {', '.join(allowed)}; got {value!r}")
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
        raise UserError(f"{name} must be a {want} array of finite numbers; got {value!r}{why and ': ' + why}")
    return a


def leaves(node: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted key, value) of every leaf of nested mappings."""
    if isinstance(node, Mapping):
        for key, value in node.items():
            yield from leaves(value, f"{prefix}{key}.")
    else:
        yield prefix[:-1], node
