"""Config and gains files read as data, never as code: a safe YAML reader that refuses what
no file of rmp's holds (anchors, tags, NUL bytes, deep nesting, more than 1 MiB)."""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import yaml

from rmp.errors import UserError, one_line

MAX_YAML_BYTES = 1 << 20  # a config or gains file larger than 1 MiB is not one rmp wrote


MAX_YAML_DEPTH = 32  # rmp's deepest config section is 4 levels down


MAX_LIST = 10_000  # items of one list: as many as a reference's knots (rmp.world.trajectory.MAX_KNOTS)


MAX_FLOAT = sys.float_info.max


def refuse_beyond_float(number: int, key: str) -> None:
    """Refuse an integer no float holds (one rule for every key: a float key would overflow,
    an int key is a count or seed no check could compare), naming ``key``."""
    if abs(number) > int(MAX_FLOAT):
        digits = len(str(abs(number)))
        raise UserError(f"{key} is a number too large for a float ({digits} digits); at most {MAX_FLOAT:.3g}")


def read_yaml(path: Path, option: str):
    """The data of a YAML file from someone else (``--config``, ``--gains``), read as plain
        data and refused before any parsing work can grow: larger than MAX_YAML_BYTES, any alias
        or anchor (rmp writes none; aliases make a few bytes expand without bound), nesting deeper
        than MAX_YAML_DEPTH, a key given twice, a number in YAML 1.1's base 60 (``1:30``) or octal
    (``010``), lists longer than MAX_LIST, numbers too large for a float or not finite
    (``.nan``, ``.inf``), interpolations (``${...}``)."""
    try:
        size = Path(path).stat().st_size
        if size > MAX_YAML_BYTES:
            raise UserError(f"{option} {path}: {size} bytes, more than a config holds ({MAX_YAML_BYTES})")
        text = Path(path).read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{option} {path}: {one_line(exc)}") from None
    try:
        data = yaml.load(text, Loader=_DataLoader)
    except yaml.YAMLError as exc:
        raise UserError(f"{option} {path}: not YAML: {one_line(exc)[:200]}") from None
    except (ValueError, OverflowError, RecursionError) as exc:
        raise UserError(f"{option} {path}: {one_line(exc)[:200]}") from None
    _plain(data, option, path)
    return data


class _DataLoader(yaml.SafeLoader):
    """YAML's safe loader that refuses aliases and anchors, keys given twice and numbers not
    in decimal, and bounds the nesting and the length of lists."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            raise yaml.YAMLError("aliases (*name) are not allowed")
        if isinstance(parent, yaml.SequenceNode) and index >= MAX_LIST:  # before the rest is parsed
            raise yaml.YAMLError(f"a list of more than {MAX_LIST} items (line {parent.start_mark.line + 1})")
        event = self.peek_event()
        if getattr(event, "anchor", None):
            raise yaml.YAMLError("anchors (&name) are not allowed")
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise yaml.YAMLError(f"nested deeper than {MAX_YAML_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                key = key_node.value
                if isinstance(key_node, yaml.ScalarNode) and key in seen:
                    raise yaml.YAMLError(
                        f"key '{key[:60]}' is given twice (line {key_node.start_mark.line + 1})"
                    )
                seen.add(key)
        return super().construct_mapping(node, deep)

    def construct_yaml_int(self, node):
        return super().construct_yaml_int(_decimal(node))

    def construct_yaml_float(self, node):
        return super().construct_yaml_float(_decimal(node))


_DataLoader.add_constructor("tag:yaml.org,2002:int", _DataLoader.construct_yaml_int)
_DataLoader.add_constructor("tag:yaml.org,2002:float", _DataLoader.construct_yaml_float)


def _decimal(node):
    """``node``, unless it writes a number in YAML 1.1's base 60 (``1:30`` is 90) or octal
    (``010`` is 8), which a reader takes for another number."""
    text = node.value.lstrip("+-")
    if ":" in text or re.fullmatch(r"0[0-7_]+", text):
        raise yaml.YAMLError(
            f"{node.value[:40]} (line {node.start_mark.line + 1}) is a number in base 60 or 8 in YAML 1.1: "
            "write it in decimal"
        )
    return node


def _plain(value, option: str, path: Path, where: str = "") -> None:
    """Refuse what no file of rmp's holds: numbers beyond float, interpolations, non-text keys."""
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                raise UserError(f"{option} {path}: key {key!r} under '{where}' is not a name")
            _plain(item, option, path, f"{where}.{key}" if where else key)
    elif isinstance(value, list):
        for item in value:
            _plain(item, option, path, where)
    elif isinstance(value, int) and not isinstance(value, bool):
        refuse_beyond_float(value, f"{option} {path}: {where}")
    elif isinstance(value, float) and not math.isfinite(value):
        raise UserError(f"{option} {path}: {where} must be a finite number; got {value}")
    elif isinstance(value, str) and "${" in value:
        raise UserError(
            f"{option} {path}: {where} holds an interpolation ({value[:60]}); a saved config is resolved"
        )
