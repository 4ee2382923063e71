"""The sweep syntax of a grid axis (Hydra's: ``1,5,9``, ``range(0,5,0.5)``) as a list of
values, bounded."""

from __future__ import annotations

from typing import Any

import numpy as np

from rmp.errors import UserError, one_line


def parse_axis(key: str, spec: Any, limit: int | None = None) -> list[float]:
    """The values of one axis: Hydra sweep syntax ("1,5,9", "range(0,5,0.5)") or a list; a
    range longer than ``limit`` is refused before its values are made."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import RangeSweep
    from hydra.errors import HydraException

    if isinstance(spec, (list, tuple)):
        values = list(spec)
    else:
        try:
            override = OverridesParser.create().parse_override(f"{key}={spec}")
            sweep = override.value() if override.is_sweep_override() else None
            ends = (sweep.start, sweep.stop, sweep.step) if isinstance(sweep, RangeSweep) else ()
            if not all(np.isfinite(float(v)) for v in ends):
                raise UserError(f"sweep.grid.{key}: {spec!s:.80} must have a finite start, stop and step")
            if isinstance(sweep, RangeSweep) and not sweep.step:
                raise UserError(f"sweep.grid.{key}: {spec} has a step of 0")
            if isinstance(sweep, RangeSweep) and limit is not None:
                n = max(0.0, float(np.ceil((sweep.stop - sweep.start) / sweep.step)))
                if not np.isfinite(n) or n > limit:
                    raise UserError(f"sweep.grid.{key} alone has {n:.3g} values; {raise_limit(limit, n)}")
            values = list(override.sweep_iterator()) if sweep is not None else [override.value()]
        except HydraException as exc:
            if "input" in str(exc) or "expecting" in str(exc):  # the grammar's parse error: say what it takes
                raise UserError(
                    f"sweep.grid.{key}={spec!s:.80} is not an axis: give values between commas "
                    f"(sweep.grid.{key}='1,5,9') or a range (sweep.grid.{key}='range(0,5,0.5)')"
                ) from None
            raise UserError(f"sweep.grid.{key}: {one_line(exc)}") from None
    if not values:
        raise UserError(f"sweep.grid.{key} is empty")
    bad = [v for v in values if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v)]
    if bad:
        raise UserError(f"sweep.grid.{key} must hold numbers; got {bad[0]!r}")
    return [float(v) for v in values]


def raise_limit(limit: int, size: float) -> str:
    """The end of a refusal for a grid of ``size`` points: the limit, and the override that goes
    ahead where that is a grid a machine could fly."""
    if size > 1e12:
        return f"sweep.max_runs is {limit}, and no machine flies that many"
    return f"sweep.max_runs is {limit}: raise it (sweep.max_runs={int(size)}) to go ahead"
