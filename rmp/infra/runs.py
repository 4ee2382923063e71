"""The runs of ``rmp reference`` and ``rmp simulate``: build each experiment once, fly it, and
hand the results to rmp.output.tables (which only turns them into frames and files)."""

from __future__ import annotations

from typing import Optional, Sequence

from rmp.config.schema import RmpConfig
from rmp.config.values import plain
from rmp.flights.experiment import Experiment, check_memory
from rmp.infra.sweep import success_line
from rmp.output.tables import Stage, reference_outputs, runs_outputs
from rmp.sim.result import Result

REFERENCE_KEYS = (
    "maze",
    "field",
    "alt_field",
    "reference",
    "trajectory",
    "sim",
)  # what a reference is made of


def references(cfg: RmpConfig, experiment: Optional[Experiment] = None) -> Stage:
    """Both references, the quiver grid of X, their comparison and the resolved config."""
    exp = experiment or Experiment.build(cfg)
    return reference_outputs(cfg, exp.maze, exp.field, exp.curves, lambda *args: check_memory(cfg, *args))


def same_references(a: RmpConfig, b: RmpConfig) -> bool:
    """Whether two configs make the same maze, fields and references (one build serves both)."""
    pa, pb = plain(a), plain(b)
    return all(pa[k] == pb[k] for k in REFERENCE_KEYS)


def experiments(cfgs: Sequence[RmpConfig]) -> list[Experiment]:
    """One Experiment per config, the references built once where the configs share them."""
    built: list[Experiment] = []
    for cfg in cfgs:
        shared = next((e for e in built if same_references(e.cfg, cfg)), None)
        built.append(Experiment.build(cfg, shared))
    return built


def simulate(
    cfgs: Sequence[RmpConfig], results: Optional[Sequence[Result]] = None, refs: Optional[Stage] = None
) -> Stage:
    """``rmp simulate``: the closed-loop runs of ``cfgs`` (one per law; ``results`` if already
    flown, ``refs`` the references' outputs if already made) with the paper's CSVs, the
    references, one config per run and summary.json; the terminal says why each run passes or
    fails the sweep's success test."""
    if results is None or refs is None:
        built = experiments(cfgs)
        results = [e.fly() for e in built] if results is None else results
        refs = references(cfgs[0], built[0]) if refs is None else refs
    judged = [
        success_line(
            r.status[0], r.message[0], {k: float(v[0]) for k, v in r.metrics.items()}, c.sweep.success
        )
        for c, r in zip(cfgs, results)
    ]
    return runs_outputs(cfgs, results, refs, judged)
