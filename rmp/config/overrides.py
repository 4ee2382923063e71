"""Overrides as rmp takes them: Hydra's own flags refused, a bound on their length and depth,
the key an override sets, the option a group is given."""

from __future__ import annotations

import dataclasses
import re
import typing
from typing import Any, Sequence

from rmp.config.yaml_files import MAX_YAML_DEPTH, refuse_beyond_float
from rmp.errors import UserError

HYDRA_FLAGS = {
    ("--cfg", "-c"): "rmp config OVERRIDES prints the resolved config",
    ("--multirun", "-m"): "rmp sweep sweep.grid.KEY='a,b,c' runs a grid (in parallel, checkpointed)",
    ("--info", "-i"): "rmp config OVERRIDES prints the resolved config; rmp --help lists the commands",
    ("--hydra-help",): "rmp COMMAND --help lists a command's options; overrides are KEY=VALUE",
    ("--config-dir", "-cd", "--config-path", "-cp", "--config-name", "-cn"): (
        "rmp's configs are packaged with it; override any key with KEY=VALUE"
    ),
}


LONG_INT = re.compile(r"[+-]?\d{309,}")  # an integer literal of as many digits as float's largest
MAX_OVERRIDE = 4096  # characters of one override; a value this long is no config's


def refuse_flags(overrides: Sequence[str]) -> None:
    """Hydra's own command-line flags, which rmp does not take, answered with rmp's equivalent;
    and overrides no config could hold: longer than MAX_OVERRIDE, keys deeper than
    MAX_YAML_DEPTH."""
    for o in overrides:
        if not isinstance(o, str):
            raise UserError(f"an override is KEY=VALUE text; got {o!r:.80}")
        if len(o) > MAX_OVERRIDE:
            raise UserError(f"override {o[:40]}... is {len(o)} characters long; at most {MAX_OVERRIDE}")
        if o.partition("=")[0].count(".") >= MAX_YAML_DEPTH:
            raise UserError(f"override key {o[:40]}... is nested deeper than {MAX_YAML_DEPTH} levels")
        key, _, value = o.partition("=")
        for digits in LONG_INT.findall(value):  # before Hydra converts it (an OverflowError there)
            refuse_beyond_float(int(digits), key.lstrip("+~"))
        if key.lstrip("+~") == "hydra" or key.lstrip("+~").startswith("hydra."):
            raise UserError(
                f"{key.lstrip('+~')}: Hydra's own settings do nothing in rmp; a command writes where --out "
                f"says (--out {value or 'DIR'})"
            )
    for o in overrides:
        if not o.startswith("-"):
            continue
        flag = o.split("=")[0]
        answer = next((a for flags, a in HYDRA_FLAGS.items() if flag in flags), None)
        if answer:
            raise UserError(f"{flag} is Hydra's flag, not rmp's: {answer}")
        raise UserError(
            f"unknown option {flag}: overrides are KEY=VALUE; rmp COMMAND --help lists the options"
        )


def _hint(key: str) -> Any:
    """The typed schema's type of the dotted ``key`` (Optional[...] unwrapped), or None where
    the schema does not type it."""
    from rmp.config import schema
    from rmp.config.values import type_hints

    node: Any = schema.RmpConfig
    for part in key.split("."):
        hints = type_hints(node) if dataclasses.is_dataclass(node) else {}
        if part not in hints:
            return None
        node = hints[part]
        if typing.get_origin(node) is typing.Union:  # Optional[...]
            node = next(a for a in typing.get_args(node) if a is not type(None))
    return node


def _nested_floats(hint: Any) -> bool:
    """Whether ``hint`` is a list of lists of floats (maze.boxes), whose ints OmegaConf refuses."""
    inner = typing.get_args(hint)[0] if typing.get_origin(hint) is list else None
    return typing.get_origin(inner) is list and typing.get_args(inner) == (float,)


WHOLE = re.compile(r"(?<![\w.])([+-]?\d+)(?![\w.])")  # an int literal, not part of a float or a name


def as_lists(overrides: Sequence[str]) -> list[str]:
    """Overrides with a bare value for a list key given as a one-element list
    (``compare.lams=5`` is ``compare.lams=[5]``), and the ints of a list of lists of floats as
    floats (``maze.boxes=[[-3,3,-3,3]]``: OmegaConf converts them in a flat list only)."""
    out = []
    for o in overrides:
        key, sep, value = o.partition("=")
        hint = _hint(key) if sep and key[:1] not in "~+" and "${" not in value else None
        bare = sep and value.strip() and value.strip()[0] not in "[(" and "," not in value and value != "null"
        if hint is not None and _nested_floats(hint):
            o = f"{key}={WHOLE.sub(lambda m: m.group(1) + '.0', value)}"
        out.append(f"{key}=[{value}]" if bare and typing.get_origin(hint) is list else o)
    return out


def override_key(override: str) -> str:
    """The key (or config group) an override sets: its text before ``=``, without ``+``/``~``."""
    return override.partition("=")[0].lstrip("+~")


def chosen_option(overrides: Sequence[str], group: str) -> str | None:
    """The option the last override of config group ``group`` picks ("" for ``~group``), or None."""
    picked = [o.partition("=")[2] for o in overrides if override_key(o) == group]
    return picked[-1] if picked else None
