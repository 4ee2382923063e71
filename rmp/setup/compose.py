"""Compose the Hydra config tree shipped with rmp (Compose API, version_base 1.3)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Sequence

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.errors import HydraException, OverrideParseException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmp.errors import UserError

_PACKAGE = Path(__file__).resolve().parent.parent
EXPERIMENTS = ("exact", "inexact")   # Section V-A (an integral curve of X) and V-B (another curve)
RAW_KEYS = ("study.lam.curve", "study.lam.joint")   # values in Hydra's sweep syntax, kept as strings


def config_dir() -> Path:
    """The packaged ``rmp/conf`` of an installed wheel, else the checkout's top-level ``conf/``."""
    for candidate in (_PACKAGE / "conf", _PACKAGE.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise RuntimeError(f"rmp's config tree is missing: no conf/config.yaml beside {_PACKAGE}")


def compose(overrides: Sequence[str] = (), config_name: str = "config") -> DictConfig:
    """The resolved config for ``overrides`` (Hydra override grammar); UserError on bad input."""
    try:
        with initialize_config_dir(version_base="1.3", config_dir=str(config_dir()), job_name="rmp"):
            cfg = hydra_compose(config_name=config_name, overrides=list(overrides))
        OmegaConf.resolve(cfg)
    except OverrideParseException as exc:
        raise UserError(f"bad override: {_one_line(exc)}") from None
    except (HydraException, OmegaConfBaseException) as exc:
        raise UserError(_explain(_one_line(exc), config_name)) from None
    OmegaConf.set_readonly(cfg, True)
    return cfg


def compose_sweep(overrides: Sequence[str], raw: Sequence[str] = ()) -> DictConfig:
    """compose() where ``sweep.grid.KEY=VALUES`` sets a grid axis to the raw sweep string
    (``1,5,9``, ``range(0,5,0.5)``), which Hydra's compose would refuse as a multirun value,
    and ``~sweep.grid[.KEY]`` removes axes; grid overrides apply in order, after the rest.
    The keys in ``raw`` also take their value as a raw string."""
    grid_ops, raw_ops, rest = [], [], []
    for o in overrides:
        key, sep, value = o.lstrip("+").partition("=")
        if key == "~sweep.grid" or key.startswith(("sweep.grid.", "~sweep.grid.")):
            grid_ops.append((key, value.strip().strip("'\"") if sep else None))
        elif key in raw and sep:
            raw_ops.append((key, value.strip().strip("'\"")))
        else:
            rest.append(o)
    cfg = compose(rest)
    if not grid_ops and not raw_ops:
        return cfg
    container = OmegaConf.to_container(cfg)
    for key, value in raw_ops:
        node = container
        *parents, leaf = key.split(".")
        for name in parents:
            node = node[name]
        node[leaf] = value
    grid = dict(container["sweep"].get("grid") or {})
    for key, value in grid_ops:
        if key == "~sweep.grid":
            grid = {}
        elif key.startswith("~"):
            name = key[len("~sweep.grid."):]
            if name not in grid:
                raise UserError(f"cannot remove sweep.grid.{name}: no such axis; axes: {', '.join(grid) or 'none'}")
            del grid[name]
        elif value is None:
            raise UserError(f"{key} needs a value, e.g. {key}='1,5,9'")
        else:
            grid[key[len("sweep.grid."):]] = value
    container["sweep"]["grid"] = grid
    merged = OmegaConf.create(container)
    OmegaConf.set_readonly(merged, True)
    return merged


def chosen_option(overrides: Sequence[str], group: str) -> str | None:
    """The option the last override of config group ``group`` picks ("" for ``~group``), or None."""
    picked = [o.partition("=")[2] for o in overrides if o.partition("=")[0].lstrip("+~") == group]
    return picked[-1] if picked else None


def to_yaml(cfg: DictConfig) -> str:
    """The config as YAML, as Hydra's ``--cfg job`` prints it."""
    return OmegaConf.to_yaml(cfg)


def join_yaml(cfgs: Sequence[DictConfig]) -> str:
    """Several configs as one YAML stream, one document each."""
    return "---\n".join(to_yaml(c) for c in cfgs)


def study_configs(overrides: Sequence[str], default_controller: str, raw: Sequence[str] = RAW_KEYS) -> list[DictConfig]:
    """One composed config per experiment (both unless ``experiment=`` is given), with
    ``controller=default_controller`` unless a controller is chosen."""
    chosen = chosen_option(overrides, "experiment")
    experiments = [chosen] if chosen else list(EXPERIMENTS)
    extra = [] if chosen_option(overrides, "controller") else [f"controller={default_controller}"]
    return [compose_sweep([f"experiment={e}"] + extra + list(overrides), raw=raw) for e in experiments]


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text.split(" full_key:")[0]


def _explain(message: str, config_name: str) -> str:
    """Rewrite Hydra's messages for unknown keys and group options to name what is allowed."""
    key = re.match(r"Could not override '([^']+)'", message)
    if key:
        parent, _, leaf = key.group(1).rpartition(".")
        node = compose((), config_name) if parent == "" else OmegaConf.select(compose((), config_name), parent)
        where = f"under '{parent}'" if parent else "at the top level"
        allowed = ", ".join(node.keys()) if isinstance(node, DictConfig) else "none (not a section)"
        return f"unknown key '{key.group(1)}'; keys {where}: {allowed}"
    option = re.search(r"Could not find '([^']+)/([^']+)' Available options in '[^']+': (.*?) Config search", message)
    if option:
        group, name, allowed = option.groups()
        return f"unknown option '{name}' for '{group}'; allowed: {', '.join(allowed.split())}"
    return message


def gains_overrides(path: Path) -> list[str]:
    """Overrides from a gains file (kR, kq, kv, kOmega and an optional ``overrides`` list)."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise UserError(f"--gains {path}: {' '.join(str(exc).split())}") from None
    keys = ("kR", "kq", "kv", "kOmega")
    if not isinstance(data, dict) or any(k not in data for k in keys):
        raise UserError(f"--gains {path} must map {', '.join(keys)} to numbers")
    extra = data.get("overrides") or []
    return [f"gains.{k}={data[k]!r}" for k in keys] + [str(o) for o in extra]
