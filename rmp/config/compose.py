"""Compose the Hydra config tree shipped with rmp (Compose API, version_base 1.3)."""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import re
import threading
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import MissingMandatoryValue, OmegaConfBaseException

from rmp.config import schema
from rmp.config.tree import config_dir
from rmp.config.validate import validate
from rmp.config.values import plain, select
from rmp.control.laws import CONTROLLERS, GAIN_KEYS, LAW_NAMES, REGISTRY
from rmp.errors import UserError, one_line
from rmp.runtime import keep, kept, source_hash

EXPERIMENTS = ("exact", "inexact")  # Section V-A (an integral curve of X) and V-B (another curve)
RAW_KEYS = ("study.lam.curve", "study.lam.joint")  # values in Hydra's sweep syntax, kept as strings


HYDRA_FLAGS = {
    ("--cfg", "-c"): "rmp config OVERRIDES prints the resolved config",
    ("--multirun", "-m"): "rmp sweep sweep.grid.KEY='a,b,c' runs a grid (in parallel, checkpointed)",
    ("--info", "-i"): "rmp config OVERRIDES prints the resolved config; rmp --help lists the commands",
    ("--hydra-help",): "rmp COMMAND --help lists a command's options; overrides are KEY=VALUE",
    ("--config-dir", "-cd", "--config-path", "-cp", "--config-name", "-cn"): (
        "rmp's configs are packaged with it; override any key with KEY=VALUE"
    ),
}


MAX_OVERRIDE = 4096  # characters of one override; a value this long is no config's


def _refuse_flags(overrides: Sequence[str]) -> None:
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


_COMPOSED: dict[str, schema.RmpConfig] = {}  # this process's compositions, by _compose_key
_MEMO = threading.Lock()


def compose(overrides: Sequence[str] = (), config_name: str = "config") -> schema.RmpConfig:
    """The resolved, typed and checked config for ``overrides`` (Hydra override grammar);
    UserError on bad input. A process composes the same overrides of the same tree once and
    returns copies (not overrides with interpolations, which may read the environment)."""
    _refuse_flags(overrides)  # first: the checks below take every override for text
    if any("${" in o for o in overrides):
        return typed(_node(overrides, config_name), config_name)
    key = _compose_key(overrides, config_name)
    with _MEMO:
        made = _COMPOSED.get(key)
    if made is None:
        made = typed(_node(overrides, config_name, key), config_name)
        with _MEMO:
            while len(_COMPOSED) >= 64:
                _COMPOSED.pop(next(iter(_COMPOSED)))
            _COMPOSED[key] = made
    return copy.deepcopy(made)


def _node(overrides: Sequence[str] = (), config_name: str = "config", key: str | None = None) -> DictConfig:
    """Hydra's composition of ``overrides``, resolved (the config as OmegaConf nodes); kept
    beside jax's cache under a key of the overrides, the config tree's files, Hydra's and
    OmegaConf's versions and rmp's source (``key``, when the caller has it), and read back as
    the same nodes (not for overrides with interpolations, which may read the environment)."""
    _refuse_flags(overrides)
    interpolated = any("${" in o for o in overrides)
    path = None if interpolated else kept("configs", key or _compose_key(overrides, config_name))
    if path is not None and path.exists():
        try:
            node = OmegaConf.create(json.loads(path.read_text()))
            OmegaConf.set_struct(node, True)
            return node
        except Exception:  # noqa: BLE001 - damaged: composed again, not trusted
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
        raise UserError(f"bad override: {_one_line(exc)}") from None
    except AssertionError as exc:  # Hydra's own check, e.g. a '+' key under a null node
        raise UserError(
            f"cannot apply the overrides {' '.join(overrides)}: {_one_line(exc)} "
            "(a key under a section that is null for this choice?)"
        ) from None
    except (HydraException, OmegaConfBaseException) as exc:
        merged = isinstance(exc.__cause__, OmegaConfBaseException) and "Error merging override" in str(exc)
        cause = exc.__cause__ if merged else exc
        raise UserError(_explain(_one_line(cause), config_name, _full_key(cause))) from None
    except (ValueError, OverflowError, RecursionError) as exc:  # a value Hydra's grammar cannot hold
        raise UserError(f"bad override: {type(exc).__name__}: {_one_line(exc)[:200]}") from None
    except (TypeError, KeyError, AttributeError, IndexError) as exc:  # Hydra's, on shapes it did not foresee
        raise UserError(
            f"cannot apply the overrides {' '.join(overrides)[:200]}: {type(exc).__name__}: "
            f"{_one_line(exc)[:200]} (a config group takes an option's name, e.g. gains=exact_euclidean)"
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
        key = _full_key(exc)
        if isinstance(exc, MissingMandatoryValue) and key in ("field._target_", "alt_field._target_"):
            raise UserError(f"{key} must name a function, e.g. mypackage.fields.swirl; got ???") from None
        raise UserError(_explain(_one_line(exc), config_name, key)) from None
    return validate(cfg)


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


GROUP_NAMES = ("experiment.name", "controller.name")  # what a group choice sets, not a key to set


def load(path: Path, overrides: Sequence[str] = (), filled: list | None = None) -> schema.RmpConfig:
    """A saved resolved config (an output folder's ``config_*.yaml``), held to the same schema
    and checks as a composed one, with ``overrides`` KEY=VALUE on top (no group choices: the
    file already made them). Keys the file lacks (one written by an older rmp) take the
    packaged defaults and are appended to ``filled``."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import OverrideParseException

    _refuse_flags(overrides)
    data = read_yaml(path, "--config")
    if not isinstance(data, dict):
        raise UserError(f"--config {path}: not a config (a YAML mapping of rmp's sections)")
    try:
        saved = OmegaConf.create(data)
    except OmegaConfBaseException as exc:
        raise UserError(f"--config {path}: {one_line(exc)}") from None
    try:
        cfg = OmegaConf.merge(OmegaConf.structured(schema.RmpConfig), saved)
        parsed = OverridesParser.create().parse_overrides(list(overrides))
    except OverrideParseException as exc:
        raise UserError(f"bad override: {_one_line(exc)}") from None
    except OmegaConfBaseException as exc:
        raise UserError(f"--config {path}: {_saved_key_error(exc, _full_key(exc))}") from None
    for o in parsed:
        key = o.key_or_group
        if o.is_sweep_override() or o.type.name != "CHANGE" or o.package is not None:
            raise UserError(f"with --config, overrides set keys as KEY=VALUE; got {o.input_line}")
        if key in GROUP_NAMES:
            raise UserError(f"with --config, {key} cannot change: it names the config group the file chose")
        if isinstance(OmegaConf.select(cfg, key), DictConfig):
            raise UserError(
                f"with --config, {o.input_line} would choose a config group, which the file already "
                f"did; set its keys instead, e.g. {key}.KEY=VALUE"
            )
        try:
            OmegaConf.update(cfg, key, o.value(), merge=False)
        except OmegaConfBaseException as exc:
            raise UserError(_saved_key_error(exc, key)) from None
    missing = sorted(OmegaConf.missing_keys(cfg))
    if missing:
        defaults = _node()
        for key in missing:
            value = OmegaConf.select(defaults, key, default=None)
            if value is None or key in GROUP_NAMES:
                raise UserError(f"--config {path}: missing key '{key}', which has no default")
            OmegaConf.update(cfg, key, value, merge=False)
        if filled is not None:
            filled += missing
    try:
        OmegaConf.resolve(cfg)
    except OmegaConfBaseException as exc:
        raise UserError(f"--config {path}: {_one_line(exc)}") from None
    return typed(cfg)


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
            where = f"under '{path}'" if path else "at the top level"
            raise UserError(
                f"unknown key '{path + '.' if path else ''}{extra[0]}'; keys {where}: {', '.join(allowed)}"
            )
    for key in node.keys():
        child = node._get_node(key)
        if isinstance(child, DictConfig) and not child._is_none() and not child._is_missing():
            _check_keys(child, config_name, f"{path}.{key}" if path else str(key))


def _full_key(exc: BaseException) -> str | None:
    found = re.search(r"full_key: (\S+)", str(exc))
    return found.group(1) if found else None


def compose_sweep(overrides: Sequence[str], raw: Sequence[str] = ()) -> schema.RmpConfig:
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
    cfg = _node(rest)
    if not grid_ops and not raw_ops:
        return typed(cfg)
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
    return typed(OmegaConf.create(container))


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
            if isinstance(sweep, RangeSweep) and not sweep.step:
                raise UserError(f"sweep.grid.{key}: {spec} has a step of 0")
            if isinstance(sweep, RangeSweep) and limit is not None:
                n = max(0.0, float(np.ceil((sweep.stop - sweep.start) / sweep.step)))
                if not np.isfinite(n) or n > limit:
                    raise UserError(f"sweep.grid.{key} alone has {n:.3g} values; {raise_limit(limit, n)}")
            values = list(override.sweep_iterator()) if sweep is not None else [override.value()]
        except HydraException as exc:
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


def override_key(override: str) -> str:
    """The key (or config group) an override sets: its text before ``=``, without ``+``/``~``."""
    return override.partition("=")[0].lstrip("+~")


def chosen_option(overrides: Sequence[str], group: str) -> str | None:
    """The option the last override of config group ``group`` picks ("" for ``~group``), or None."""
    picked = [o.partition("=")[2] for o in overrides if override_key(o) == group]
    return picked[-1] if picked else None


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


def study_configs(
    overrides: Sequence[str], default_controller: str, raw: Sequence[str] = RAW_KEYS
) -> list[schema.RmpConfig]:
    """One composed config per experiment (both unless ``experiment=`` is given), with
    ``controller=default_controller`` unless a controller is chosen."""
    chosen = chosen_option(overrides, "experiment")
    maze = chosen_option(overrides, "trajectory") in (None, "maze")  # a trajectory has one experiment
    experiments = [chosen] if chosen else list(EXPERIMENTS) if maze else ["exact"]
    extra = [] if chosen_option(overrides, "controller") else [f"controller={default_controller}"]
    return [compose_sweep([f"experiment={e}"] + extra + list(overrides), raw=raw) for e in experiments]


def _saved_key_error(exc: OmegaConfBaseException, key: str | None) -> str:
    """A schema error at ``key`` of a loaded config: an unknown key with the allowed ones, or
    the key and what is wrong with its value."""
    if key is None or not re.search(r"not in '|Key '[^']+' is not in struct", str(exc)):
        return f"{key}: {_one_line(exc)}" if key else _one_line(exc)
    return unknown_key(key)


def unknown_key(key: str, config_name: str = "config") -> str:
    """'unknown key KEY' with the keys its section has in the default config, and the closest
    key of the whole config (did you mean controller.lam?)."""
    parent = key.rpartition(".")[0]
    cfg = _node((), config_name)
    node = OmegaConf.select(cfg, parent) if parent else cfg
    where = f"under '{parent}'" if parent else "at the top level"
    if isinstance(node, DictConfig) and len(node) == 0:  # a map with no keys by default (vehicle.params)
        return f"unknown key '{key}': '{parent}' has no keys by default; add one with +{key}=VALUE"
    allowed = ", ".join(node.keys()) if isinstance(node, DictConfig) else "none (not a section)"
    closest = _closest(key, cfg)
    return f"unknown key '{key}'; keys {where}: {allowed}" + (f"; did you mean {closest}?" if closest else "")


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


def _one_line(exc: BaseException) -> str:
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
    many = re.search(r"Ambiguous value for argument '([^'=]+)=([^']*)'", message)
    if many:
        name, values = many.groups()
        axis = name.rpartition(".")[2]
        return (
            f"{name}={values} gives several values: to fly each, rmp sweep sweep.grid.{axis}='{values}'; "
            f"to give a list, {name}=[{values}]"
        )
    option = re.search(
        r"Could not find '([^']+)/([^']+)' Available options in '[^']+': (.*?) Config search", message
    )
    if option:
        group, name, allowed = option.groups()
        return f"unknown option '{name}' for '{group}'; allowed: {', '.join(allowed.split())}"
    return f"{full_key}: {message}" if full_key else message


CONTEXT_KEYS = {  # what a gains file's context may say, and the override it becomes
    "experiment": "experiment",
    "controller": "controller",
    "lam": "controller.lam",
}
CONTEXT_RECORDS = ("config_sha256", "rmp_version", "source", "objective")  # recorded, not applied


def simulate_configs(
    overrides: Sequence[str] = (),
    gains: Path | None = None,
    config: Path | None = None,
    default_controller: str | None = None,
) -> tuple[list[schema.RmpConfig], list[str], list[str]]:
    """(configs, overrides, notes) of ``rmp simulate``: the saved ``config`` files (a file, or
    every config*.yaml of a folder) with KEY=VALUE ``overrides``; else ``overrides`` after a
    ``gains`` file's, one config per law unless a controller is chosen (or
    ``default_controller`` is given)."""
    overrides = list(overrides)
    if config is not None:
        if gains is not None:
            raise UserError("--config and --gains: choose one (a saved config already holds its gains)")
        filled: list[str] = []
        paths = _saved_configs(Path(config))
        cfgs = [load(path, overrides, filled) for path in paths]
        if len({c.experiment.name for c in cfgs}) > 1:
            raise UserError(
                f"--config {config} holds configs of several experiments; rmp simulate flies one "
                f"experiment at a time: name one file, e.g. {paths[0]}"
            )
        notes = (
            [
                f"--config {config}: keys it lacks (an older rmp's file) take the defaults: "
                f"{', '.join(sorted(set(filled)))}"
            ]
            if filled
            else []
        )
        return cfgs, overrides, notes
    notes: list[str] = []
    if gains is not None:
        from_file, notes = gains_overrides(gains, overrides)
        overrides = from_file + overrides
    if chosen_option(overrides, "controller") is None and default_controller:
        overrides.append(f"controller={default_controller}")
    if chosen_option(overrides, "controller") is not None:
        return [compose(overrides)], overrides, notes
    return [compose(overrides + [f"controller={c}"]) for c in CONTROLLERS], overrides, notes


def _saved_configs(path: Path) -> list[Path]:
    """``--config``: the file, or every config*.yaml of the folder."""
    if path.is_dir():
        found = sorted(p for p in path.glob("config*.yaml") if p.is_file())
        if not found:
            raise UserError(f"--config {path}: the folder holds no config*.yaml")
        return found
    if not path.is_file():
        raise UserError(f"--config {path}: no such file or folder")
    return [path]


def gains_overrides(path: Path, overrides: Sequence[str] = ()) -> tuple[list[str], list[str]]:
    """(overrides, notes): :func:`gains_values` as Hydra overrides, in front of the user's."""
    values, notes = gains_values(path, overrides)
    return [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items()], notes


def gains_values(path: Path, overrides: Sequence[str] = ()) -> tuple[dict[str, Any], list[str]]:
    """(values by dotted key, notes) of the gains file ``path`` under the user's ``overrides``.

    A gains file is data: kR, kq, kv, kOmega (finite numbers); an optional ``context`` with the
    experiment, the law and lambda it was found for (applied unless ``overrides`` set them,
    which wins with a note) and records (config hash, rmp version, source, objective); an
    optional ``provenance`` mapping of names to numbers or text, reported, never applied
    (README: trust model)."""
    data = read_yaml(path, "--gains")
    if not isinstance(data, dict) or any(k not in data for k in GAIN_KEYS):
        raise UserError(f"--gains {path} must map {', '.join(GAIN_KEYS)} to numbers")
    extra = [k for k in data if k not in GAIN_KEYS + ("context", "provenance")]
    if extra:
        raise UserError(
            f"--gains {path}: unknown key {extra[0]!r}; a gains file holds "
            f"{', '.join(GAIN_KEYS)}, context and provenance only"
        )
    bad = [k for k in GAIN_KEYS if isinstance(data[k], bool) or not isinstance(data[k], (int, float))]
    bad += [k for k in GAIN_KEYS if k not in bad and not math.isfinite(float(data[k]))]
    if bad:
        raise UserError(f"--gains {path}: {bad[0]} must be a finite number; got {data[bad[0]]!r}")
    for section in ("context", "provenance"):
        mapping = data.get(section, {})
        if not isinstance(mapping, dict) or not all(
            isinstance(v, (int, float, str)) and not isinstance(v, bool) for v in mapping.values()
        ):
            raise UserError(f"--gains {path}: {section} must map names to numbers or text")
    context = data.get("context", {})
    unknown = [k for k in context if k not in tuple(CONTEXT_KEYS) + CONTEXT_RECORDS]
    if unknown:
        raise UserError(
            f"--gains {path}: unknown context key {unknown[0]!r}; allowed: "
            f"{', '.join(tuple(CONTEXT_KEYS) + CONTEXT_RECORDS)}"
        )
    for key, allowed in (("experiment", EXPERIMENTS), ("controller", LAW_NAMES)):
        if key in context and context[key] not in allowed:
            raise UserError(f"--gains {path}: context.{key} must be one of {', '.join(allowed)}")
    if "lam" in context and not (isinstance(context["lam"], (int, float)) and context["lam"] >= 0):
        raise UserError(f"--gains {path}: context.lam must be a number >= 0")
    applied, notes = {}, []
    law = chosen_option(overrides, "controller") or context.get("controller")
    for key, target in CONTEXT_KEYS.items():
        if key not in context:
            continue
        mine = [o for o in overrides if override_key(o) == target]
        if mine:
            notes.append(f"--gains {path}: {mine[-1]} wins over the file's {target}={context[key]}")
        elif key != "lam" or (law in REGISTRY and REGISTRY[law].preconditioned):
            applied[target] = context[key]
    return applied | {f"gains.{k}": float(data[k]) for k in GAIN_KEYS}, notes
