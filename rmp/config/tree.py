"""The packaged config tree, found without composing anything (``rmp --help`` lists its groups)."""

from __future__ import annotations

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
