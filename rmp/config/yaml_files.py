"""Config and gains files read as data, never as code: a safe YAML reader that refuses what
no file of rmp's holds (anchors, tags, NUL bytes, deep nesting, more than 1 MiB)."""

from __future__ import annotations

from pathlib import Path

import yaml

from rmp.errors import UserError, one_line

MAX_YAML_BYTES = 1 << 20  # a config or gains file larger than 1 MiB is not one rmp wrote


MAX_YAML_DEPTH = 32  # rmp's deepest config section is 4 levels down


def read_yaml(path: Path, option: str):
    """The data of a YAML file from someone else (``--config``, ``--gains``), read as plain
    data and refused before any parsing work can grow: larger than MAX_YAML_BYTES, any alias
    or anchor (rmp writes none; aliases make a few bytes expand without bound), nesting deeper
    than MAX_YAML_DEPTH, numbers too large for a float, interpolations (``${...}``)."""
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
    """YAML's safe loader that refuses aliases and anchors and bounds the nesting."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            raise yaml.YAMLError("aliases (*name) are not allowed")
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
    elif isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2**1023:
        raise UserError(f"{option} {path}: {where} is a number too large for a float")
    elif isinstance(value, str) and "${" in value:
        raise UserError(
            f"{option} {path}: {where} holds an interpolation ({value[:60]}); a saved config is resolved"
        )
