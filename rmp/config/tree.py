"""The packaged config tree, found without composing anything (``rmp --help`` lists its groups,
a command's --help the keys of its section)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent.parent


def config_dir() -> Path:
    """The packaged ``rmp/conf`` of an installed wheel, else the checkout's top-level ``conf/``."""
    for candidate in (_PACKAGE / "conf", _PACKAGE.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise RuntimeError(f"rmp's config tree is missing: no conf/config.yaml beside {_PACKAGE}")


def config_groups() -> dict[str, list[str]]:
    """Each config group of the packaged tree and its options (conf/GROUP/OPTION.yaml)."""
    root = config_dir()
    return {
        d.name: sorted(f.stem for f in d.glob("*.yaml"))
        for d in sorted(root.iterdir())
        if d.is_dir() and any(d.glob("*.yaml"))
    }


def section_keys(section: str) -> list[str]:
    """The keys of config section ``section`` (``compare``, ``study.tasks``) as the packaged
    tree's file of its group sets them (the group's only option), for a command's --help."""
    group, *inner = section.split(".")
    node = _only_option(group)
    for part in inner:
        node = node.get(part, {}) if isinstance(node, dict) else {}
    return list(node) if isinstance(node, dict) else []


@lru_cache(maxsize=None)
def _only_option(group: str) -> dict:
    """The packaged file of config group ``group`` when it has one option (else {}), parsed once:
    every study's --help reads conf/study/default.yaml."""
    import yaml

    options = sorted((config_dir() / group).glob("*.yaml"))
    if len(options) != 1:
        return {}
    return yaml.safe_load(options[0].read_text(encoding="utf-8")) or {}


def epilog(*examples: str, groups: bool = True, section: str = "") -> str:
    """A command's help epilog: its examples, the keys of its own config ``section`` and, for a
    command that takes overrides, the config groups with their options."""
    lines = ["Examples:", "", *(f"  {e}" for e in examples)]
    if section:
        keys = section_keys(section)
        if keys:
            lines += [
                "",
                f"This command's keys, {section}.KEY=VALUE (rmp config --section {section.split('.')[0]}):",
                "",
            ]
            lines += [f"  {', '.join(f'{section}.{k}' for k in keys)}"]
    if groups:
        found = config_groups()
        notes = {
            "field": " (field@alt_field=OPTION: the other experiment's field)",
            "gains": " (follows experiment and controller unless chosen)",
        }
        lines += ["", "Config groups, GROUP=OPTION (any key: KEY=VALUE; rmp config prints them all):", ""]
        lines += [f"  {g}: {', '.join(o)}{notes.get(g, '')}" for g, o in found.items() if len(o) > 1]
        lines.append(f"  one option each: {', '.join(g for g, o in found.items() if len(o) == 1)}")
    return "\n".join(lines)
