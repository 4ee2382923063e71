"""Compose the Hydra config tree shipped with rmp (Compose API, version_base 1.3)."""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import re
import threading
from functools import lru_cache
from typing import Sequence

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import MissingMandatoryValue, OmegaConfBaseException

from rmp.config import schema
from rmp.config.overrides import as_lists, chosen_option, override_key, refuse_flags
from rmp.config.paper import EXPERIMENTS
from rmp.config.tree import config_dir
from rmp.config.validate import validate
from rmp.config.values import plain, select
from rmp.errors import UserError, one_line
from rmp.runtime import keep, kept, read_kept, source_hash

RAW_KEYS = ("study.lam.curve", "study.lam.joint")  # values in Hydra's sweep syntax, kept as strings


_COMPOSED: dict[str, schema.RmpConfig] = {}  # this process's compositions, by _compose_key
_MEMO = threading.Lock()


def compose(overrides: Sequence[str] = (), config_name: str = "config") -> schema.RmpConfig:
    """The resolved, typed and checked config for ``overrides`` (Hydra override grammar);
    UserError on bad input (a vehicle for the ideal body too: :func:`refuse_idle_vehicle`). A
    process composes the same overrides of the same tree once and returns copies (not
    overrides with interpolations, which may read the environment)."""
    refuse_flags(overrides)  # first: the checks below take every override for text
    if any("${" in o for o in overrides):
        return refuse_idle_vehicle(overrides, typed(compose_node(overrides, config_name), config_name))
    key = _compose_key(overrides, config_name)
    with _MEMO:
        made = _COMPOSED.get(key)
    if made is None:
        made = typed(compose_node(overrides, config_name, key), config_name)
        with _MEMO:
            while len(_COMPOSED) >= 64:
                _COMPOSED.pop(next(iter(_COMPOSED)))
            _COMPOSED[key] = made
    return refuse_idle_vehicle(overrides, copy.deepcopy(made))


def refuse_idle_vehicle(overrides: Sequence[str], cfg: schema.RmpConfig, sets_plant: bool = False):
    """``cfg``, unless ``overrides`` give a vehicle (vehicle=NAME, vehicle.KEY=VALUE) that
    nothing flies: the plant is the ideal body, and the caller does not set the plant itself
    (``sets_plant``: rmp study peer flies plant=rotorpy whatever the config says)."""
    given = [o for o in overrides if not o.startswith("~") and override_key(o).partition(".")[0] == "vehicle"]
    if given and not sets_plant and str(cfg.plant.kind) == "ideal":
        raise UserError(
            f"{given[0]}: plant=ideal (the default) is the paper's rigid body and flies no vehicle; "
            "add plant=multirotor (the vehicle in rmp's engines) or plant=rotorpy (rotorpy's simulator)"
        )
    return cfg


def compose_node(
    overrides: Sequence[str] = (), config_name: str = "config", key: str | None = None
) -> DictConfig:
    """Hydra's composition of ``overrides``, resolved (the config as OmegaConf nodes); kept
    beside jax's cache under a key of the overrides, the config tree's files, Hydra's and
    OmegaConf's versions and rmp's source (``key``, when the caller has it), and read back as
    the same nodes (not for overrides with interpolations, which may read the environment). A
    bare value for a list key is a one-element list (``compare.lams=5``)."""
    refuse_flags(overrides)
    overrides = as_lists(overrides)
    interpolated = any("${" in o for o in overrides)
    path = None if interpolated else kept("configs", key or _compose_key(overrides, config_name))
    if (data := read_kept(path)) is not None:
        try:
            node = OmegaConf.create(json.loads(data))
            OmegaConf.set_struct(node, True)
            return node
        except Exception:  # noqa: BLE001 - of another layout: composed again, not trusted
            pass
    node = _hydra_node(overrides, config_name)
    text = json.dumps(OmegaConf.to_container(node))
    if path is not None and "${" not in text and _known_keys(node, config_name):
        keep(path, text.encode())  # (a literal ${ would read back as an interpolation)
    return node


def _known_keys(node: DictConfig, config_name: str) -> bool:
    """Whether the schema has every key of Hydra's ``node`` (read back, the nodes are plain
    mappings, which :func:`_check_keys` cannot hold to the schema: such a node is not kept)."""
    try:
        _check_keys(node, config_name)
    except UserError:
        return False
    return True


def _compose_key(overrides: Sequence[str], config_name: str) -> str:
    """The file name of a composition: a digest of everything it is made of."""
    from importlib.metadata import version

    made_of = (list(overrides), config_name, version("hydra-core"), version("omegaconf"))
    digest = hashlib.sha256(repr(made_of).encode())
    digest.update(source_hash().encode())
    root = config_dir()
    for path in sorted(root.rglob("*.yaml")):
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return f"{digest.hexdigest()}.json"


_HYDRA = threading.Lock()  # Hydra's GlobalHydra is one per process: worker threads compose in turn


def _hydra_node(overrides: Sequence[str], config_name: str) -> DictConfig:
    """Hydra's Compose API on the packaged tree, with its errors in one line."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException, OverrideParseException

    schema.register()
    try:
        with _HYDRA, initialize_config_dir(version_base="1.3", config_dir=str(config_dir()), job_name="rmp"):
            cfg = hydra_compose(config_name=config_name, overrides=list(overrides))
        OmegaConf.resolve(cfg)
    except OverrideParseException as exc:
        raise UserError(f"bad override: {message_line(exc)}") from None
    except AssertionError as exc:  # Hydra's own check, e.g. a '+' key under a null node
        raise UserError(
            f"cannot apply the overrides {' '.join(overrides)}: {message_line(exc)} "
            "(a key under a section that is null for this choice?)"
        ) from None
    except (HydraException, OmegaConfBaseException) as exc:
        merged = isinstance(exc.__cause__, OmegaConfBaseException) and "Error merging override" in str(exc)
        cause = exc.__cause__ if merged else exc
        raise UserError(_explain(message_line(cause), config_name, full_key(cause))) from None
    except (ValueError, OverflowError, RecursionError) as exc:  # a value Hydra's grammar cannot hold
        raise UserError(f"bad override: {type(exc).__name__}: {message_line(exc)[:200]}") from None
    except (TypeError, KeyError, AttributeError, IndexError) as exc:  # Hydra's, on shapes it did not foresee
        raise UserError(
            f"cannot apply the overrides {' '.join(overrides)[:200]}: {type(exc).__name__}: "
            f"{message_line(exc)[:200]} (a config group takes an option's name, e.g. gains=exact_euclidean)"
        ) from None
    return cfg


@lru_cache(maxsize=None)
def _schema() -> DictConfig:
    """The schema as OmegaConf's structured config, made once (merge copies it)."""
    return OmegaConf.structured(schema.RmpConfig)


def typed(node: DictConfig, config_name: str = "config") -> schema.RmpConfig:
    """The schema's dataclasses of a composed node (after the checks past the schema's: the keys
    of maze field nodes), with every value checked (rmp.config.validate): the one place where
    a config is checked."""
    _check_keys(node, config_name)
    try:
        cfg = OmegaConf.to_object(OmegaConf.merge(_schema(), node))
    except OmegaConfBaseException as exc:
        key = full_key(exc)
        if isinstance(exc, MissingMandatoryValue) and key in ("field._target_", "alt_field._target_"):
            raise UserError(f"{key} must name a function, e.g. mypackage.fields.swirl; got ???") from None
        raise UserError(_explain(message_line(exc), config_name, key)) from None
    return validate(cfg)


FIELD_SCHEMAS = {"maze": schema.MazeFieldConfig, "tube": schema.TubeFieldConfig}


def _check_keys(node: DictConfig, config_name: str, path: str = "") -> None:
    """Refuse keys the schema does not have (Hydra's ``+key=value`` adds them past struct
    mode); a field node of kind ``maze`` or ``tube`` is held to its schema, a user field is free."""
    kind = OmegaConf.get_type(node)
    field = path in ("field", "alt_field")
    if field and kind is dict and isinstance(node.get("kind"), str) and node.get("kind") in FIELD_SCHEMAS:
        kind = FIELD_SCHEMAS[node.get("kind")]
    if dataclasses.is_dataclass(kind):
        allowed = [f.name for f in dataclasses.fields(kind)]
        extra = [k for k in node.keys() if k not in allowed]
        if extra:
            key = f"{path + '.' if path else ''}{extra[0]}"
            where = f"under '{path}'" if path else "at the top level"
            if key in RENAMED:
                raise UserError(unknown_key(key, config_name))
            raise UserError(f"unknown key '{key}'; keys {where}: {', '.join(allowed)}")
    for key in node.keys():
        child = node._get_node(key)
        if isinstance(child, DictConfig) and not child._is_none() and not child._is_missing():
            _check_keys(child, config_name, f"{path}.{key}" if path else str(key))


def full_key(exc: BaseException) -> str | None:
    found = re.search(r"full_key: (\S+)", str(exc))
    return found.group(1) if found else None


def compose_sweep(
    overrides: Sequence[str], raw: Sequence[str] = (), sets_plant: bool = False
) -> schema.RmpConfig:
    """compose() where ``sweep.grid.KEY=VALUES`` sets a grid axis to the raw sweep string
    (``1,5,9``, ``range(0,5,0.5)``), which Hydra's compose would refuse as a multirun value,
    and ``~sweep.grid[.KEY]`` removes axes; grid overrides apply in order, after the rest.
    The keys in ``raw`` also take their value as a raw string; a vehicle for the ideal body is
    refused as by :func:`compose`."""
    grid_ops, raw_ops, rest = [], [], []
    for o in overrides:
        key, sep, value = o.lstrip("+").partition("=")
        if key == "~sweep.grid" or key.startswith(("sweep.grid.", "~sweep.grid.")):
            grid_ops.append((key, value.strip().strip("'\"") if sep else None))
        elif key in raw and sep:
            raw_ops.append((key, value.strip().strip("'\"")))
        else:
            rest.append(o)
    cfg = compose_node(rest)
    if not grid_ops and not raw_ops:
        return refuse_idle_vehicle(rest, typed(cfg), sets_plant)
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
            name = key[len("~sweep.grid.") :]
            if name not in grid:
                raise UserError(
                    f"cannot remove sweep.grid.{name}: no such axis; axes: {', '.join(grid) or 'none'}"
                )
            del grid[name]
        elif value is None:
            raise UserError(f"{key} needs a value, e.g. {key}='1,5,9'")
        else:
            grid[key[len("sweep.grid.") :]] = value
    container["sweep"]["grid"] = grid
    return refuse_idle_vehicle(rest, typed(OmegaConf.create(container)), sets_plant)


def to_yaml(cfg: schema.RmpConfig, section: str | None = None) -> str:
    """The config as YAML, as Hydra's ``--cfg job`` prints it; or only its ``section`` (a dotted
    key, e.g. gains, controller.switch)."""
    node = plain(cfg) if section is None else select(cfg, section, default=KeyError)
    if node is KeyError:
        raise UserError(unknown_key(section))
    if not isinstance(node, dict):
        return f"{node}\n"
    from omegaconf._utils import get_omega_conf_dumper  # OmegaConf.to_yaml's dumper, without the nodes

    return yaml.dump(
        node, Dumper=get_omega_conf_dumper(), default_flow_style=False, allow_unicode=True, sort_keys=False
    )


def with_controller(
    cfg: schema.RmpConfig, controller: str, gains: schema.GainsConfig | None = None
) -> schema.RmpConfig:
    """``cfg`` flying ``controller`` (itself if it already does and no ``gains`` are given), with
    ``gains``, else that law's configured gains for the experiment; the rest as in ``cfg``."""
    if cfg.controller.name == controller and gains is None:
        return cfg
    law = compose([f"experiment={cfg.experiment.name}", f"controller={controller}"])
    return validate(dataclasses.replace(cfg, controller=law.controller, gains=gains or law.gains))


def with_groups(cfg: schema.RmpConfig, choices: dict[str, str]) -> schema.RmpConfig:
    """``cfg`` with each config group of ``choices`` set to its option (the group's section as
    that option's file gives it, e.g. {"trajectory": "circle", "field": "tube"}), the rest as
    in ``cfg``; checked once, after all are set."""
    composed = compose([f"{group}={option}" for group, option in choices.items()])
    return validate(dataclasses.replace(cfg, **{group: getattr(composed, group) for group in choices}))


def study_configs(
    overrides: Sequence[str], default_controller: str, raw: Sequence[str] = RAW_KEYS, sets_plant: bool = False
) -> list[schema.RmpConfig]:
    """One composed config per experiment (both unless ``experiment=`` is given), with
    ``controller=default_controller`` unless a controller is chosen; ``sets_plant``: the study
    chooses the plant itself (a vehicle given with plant=ideal is then no mistake)."""
    chosen = chosen_option(overrides, "experiment")
    maze = chosen_option(overrides, "trajectory") in (None, "maze")  # a trajectory has one experiment
    experiments = [chosen] if chosen else list(EXPERIMENTS) if maze else ["exact"]
    extra = [] if chosen_option(overrides, "controller") else [f"controller={default_controller}"]
    return [compose_sweep([f"experiment={e}", *extra, *overrides], raw, sets_plant) for e in experiments]


def saved_key_error(exc: OmegaConfBaseException, key: str | None) -> str:
    """A schema error at ``key`` of a loaded config: an unknown key with the allowed ones, or
    the key and what is wrong with its value."""
    if key is None or not re.search(r"not in '|Key '[^']+' is not in struct", str(exc)):
        return f"{key}: {message_line(exc)}" if key else message_line(exc)
    return unknown_key(key)


RENAMED = {  # old key -> (new key, what it holds): an old key is refused with its new name
    "controller.law": ("controller.form", "the form of the preconditioning term: section5, full or se3"),
}


def unknown_key(key: str, config_name: str = "config") -> str:
    """'unknown key KEY' with the keys its section has in the default config, and the closest
    key of the whole config (did you mean controller.lam?); a renamed key, with its new name."""
    if key in RENAMED:
        new, holds = RENAMED[key]
        return f"{key} is now {new} ({holds}; the law is controller.name, chosen by controller=NAME)"
    parent = key.rpartition(".")[0]
    cfg = compose_node((), config_name)
    node = OmegaConf.select(cfg, parent) if parent else cfg
    where = f"under '{parent}'" if parent else "at the top level"
    if isinstance(node, DictConfig) and len(node) == 0:  # a map with no keys by default (vehicle.params)
        return f"unknown key '{key}': '{parent}' has no keys by default; add one with +{key}=VALUE"
    allowed = ", ".join(node.keys()) if isinstance(node, DictConfig) else "none (not a section)"
    closest = _closest(key, cfg)
    return f"unknown key '{key}'; keys {where}: {allowed}" + (f"; did you mean {closest}?" if closest else "")


def _unknown(key: str, config_name: str = "config") -> bool:
    """Whether the default config has no key ``key``."""
    return OmegaConf.select(compose_node((), config_name), key, default=KeyError) is KeyError


def _closest(key: str, cfg: DictConfig) -> str | None:
    """The config's key closest to ``key`` (difflib), by the whole dotted path or by its last
    part; the sections flown come first, so lam means controller.lam."""
    import difflib

    def paths(node, prefix=""):
        for name, value in node.items():
            yield f"{prefix}{name}"
            if isinstance(value, dict):
                yield from paths(value, f"{prefix}{name}.")

    found = list(paths(OmegaConf.to_container(cfg, resolve=False)))
    by_last = {}
    for path in found:
        by_last.setdefault(path.rpartition(".")[2], path)
    same = [path for path in found if path.lower() == key.lower()]  # gains.kr: gains.kR
    if same:
        return same[0]
    whole = difflib.get_close_matches(key, found, n=1, cutoff=0.75)
    if whole:
        return whole[0]
    last = difflib.get_close_matches(key.rpartition(".")[2], list(by_last), n=1, cutoff=0.6)
    return by_last[last[0]] if last else None


def message_line(exc: BaseException) -> str:
    text = one_line(exc)
    return text.split(" full_key:")[0]


def _explain(message: str, config_name: str, full_key: str | None = None) -> str:
    """Rewrite Hydra's messages for unknown keys, wrong types and group options to name the key
    and what is allowed."""
    key = re.match(r"Could not override '([^']+)'", message)
    if key:
        return unknown_key(key.group(1), config_name)
    enum = re.search(r"Invalid value '([^']*)', expected one of \[([^\]]*)\]", message)
    if enum and full_key:
        listed = re.fullmatch(r"(.+)\[\d+\]", full_key)  # an item of a typed list
        if listed:
            return f"{listed.group(1)} must list some of {enum.group(2)}; got {enum.group(1)!r}"
        return f"{full_key} must be one of {enum.group(2)}; got {enum.group(1)!r}"
    many = re.search(r"Ambiguous value for argument '([^'=]+)=([^']*)'", message) or re.search(
        r"Sweep parameters '([^'=]+)=([^']*)' requires --multirun", message
    )
    if many:
        name, values = many.groups()
        if _unknown(name.lstrip("+~"), config_name):  # a typo first: the sweep syntax is not the problem
            return unknown_key(name.lstrip("+~"), config_name)
        axis = name.rpartition(".")[2]
        listed = values if "," in values and "(" not in values else "a,b,c"
        return (
            f"{name}={values} gives several values: to fly each, rmp sweep sweep.grid.{axis}='{values}'; "
            f"to give a list, {name}=[{listed}]"
        )
    option = re.search(
        r"Could not find '([^']+)/([^']+)' Available options in '[^']+': (.*?) Config search", message
    )
    if option:
        group, name, allowed = option.groups()
        return f"unknown option '{name}' for '{group}'; allowed: {', '.join(allowed.split())}"
    return f"{full_key}: {message}" if full_key else message
