"""Configs and gains from files: a saved config (``--config``) with overrides on top, and a
gains file's keys and context as overrides (``--gains``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple, Sequence

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmp.config import schema
from rmp.config.compose import (
    compose,
    compose_node,
    full_key,
    message_line,
    saved_key_error,
    typed,
)
from rmp.config.overrides import chosen_option, override_key, refuse_flags
from rmp.config.paper import EXPERIMENTS
from rmp.config.yaml_files import read_yaml
from rmp.control.laws import GAIN_KEYS, LAW_NAMES, PAPER_LAWS, REGISTRY
from rmp.errors import UserError, one_line

GROUP_NAMES = ("experiment.name", "controller.name")  # what a group choice sets, not a key to set


def load(path: Path, overrides: Sequence[str] = (), filled: list | None = None) -> schema.RmpConfig:
    """A saved resolved config (an output folder's ``config_*.yaml``), held to the same schema
    and checks as a composed one, with ``overrides`` KEY=VALUE on top (no group choices: the
    file already made them). Keys the file lacks (one written by an older rmp) take the
    packaged defaults and are appended to ``filled``."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import OverrideParseException

    refuse_flags(overrides)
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
        raise UserError(f"bad override: {message_line(exc)}") from None
    except OmegaConfBaseException as exc:
        raise UserError(f"--config {path}: {saved_key_error(exc, full_key(exc))}") from None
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
            raise UserError(saved_key_error(exc, key)) from None
    missing = sorted(OmegaConf.missing_keys(cfg))
    if missing:
        defaults = compose_node()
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
        raise UserError(f"--config {path}: {message_line(exc)}") from None
    return typed(cfg)


CONTEXT_KEYS = {  # what a gains file's context may say, and the override it becomes
    "experiment": "experiment",
    "controller": "controller",
    "lam": "controller.lam",
}


CONTEXT_RECORDS = ("config_sha256", "rmp_version", "source", "objective")  # recorded, not applied


class Composed(NamedTuple):
    """What a command flies: one config per law, the overrides composed (a gains file's
    included) and the notes to print (an override that wins over the file's context)."""

    configs: list[schema.RmpConfig]
    overrides: list[str]
    notes: list[str]


def simulate_configs(
    overrides: Sequence[str] = (),
    gains: Path | None = None,
    config: Path | None = None,
    default_controller: str | None = None,
) -> "Composed":
    """The :class:`Composed` configs of ``rmp simulate``: the saved ``config`` files (a file, or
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
        return Composed(cfgs, overrides, notes)
    notes: list[str] = []
    if gains is not None:
        from_file, notes = gains_overrides(gains, overrides)
        overrides = from_file + overrides
    if chosen_option(overrides, "controller") is None and default_controller:
        overrides.append(f"controller={default_controller}")
    if chosen_option(overrides, "controller") is not None:
        return Composed([compose(overrides)], overrides, notes)
    return Composed([compose(overrides + [f"controller={c}"]) for c in PAPER_LAWS], overrides, notes)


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
    if not isinstance(data, dict):
        raise UserError(f"--gains {path} must map {', '.join(GAIN_KEYS)} to numbers")
    missing = [k for k in GAIN_KEYS if k not in data]
    if missing:
        near = [k for k in data if isinstance(k, str) and k.lower() == missing[0].lower()]
        hint = f" (it has {near[0]!r}: keys are case-sensitive)" if near else ""
        raise UserError(f"--gains {path} has no {missing[0]}{hint}; a gains file maps {', '.join(GAIN_KEYS)}")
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
