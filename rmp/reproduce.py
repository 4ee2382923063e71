"""``rmp reproduce``: the whole paper into one folder, stage by stage.

erratum evidence -> the four sweeps (2 experiments x 2 laws) -> the paired ablation
(rmp compare, with the paper's and the selected gains; its flights are also the runs of the
paper's CSVs) -> references and the paper's CSVs -> figures, heatmaps, animation ->
REPORT.md (opening with the ablation's verdict) and manifest.json. Sweeps checkpoint in
DIR/sweeps, so a second run is quick.
"""

from __future__ import annotations

import hashlib
import json
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Optional, Sequence

from rmp.config.compose import compose
from rmp.config.overrides import chosen_option, override_key
from rmp.config.paper import EXPERIMENTS, PAPER_SHARES
from rmp.config.saved import gains_overrides, gains_values
from rmp.config.schema import RmpConfig
from rmp.config.values import plain, replaced
from rmp.control.laws import GAIN_KEYS, PAPER_LAWS
from rmp.errors import UserError, check_interrupt
from rmp.flights.experiment import Experiment, build_maze, build_sim, fly_recorded
from rmp.infra import runs
from rmp.infra.executors import pool_mapper, process_pool
from rmp.infra.sweep import plan, sweep_outputs
from rmp.infra.sweep import run as run_sweep
from rmp.output import ablation_text, files, provenance
from rmp.output.drawers import drawn, listed
from rmp.output.files import write_csv, write_text
from rmp.output.report import report_markdown
from rmp.output.tables import write_outputs
from rmp.runtime import compile_seconds
from rmp.sim.engine import control_grid
from rmp.studies.compare import work as compare
from rmp.studies.erratum import erratum_table
from rmp.studies.registry import DRAWN

DRAWERS = 4  # at most this many processes draw the figures (about ten jobs, each 0.6-1.9 s)


@dataclass
class Timings:
    """Wall time of each stage, in order, and of it the time this process spent tracing and
    compiling jax programs (workers compile their own, not counted)."""

    stages: dict[str, float] = field(default_factory=dict)
    compiling: dict[str, float] = field(default_factory=dict)

    def table(self) -> str:
        total = sum(self.stages.values())

        def row(name, seconds, compiling):
            return f"  {name:<38} {seconds:7.1f} s" + (
                f"  (compiling here {compiling:.1f} s)" if compiling >= 0.05 else ""
            )

        rows = [row(name, seconds, self.compiling.get(name, 0.0)) for name, seconds in self.stages.items()]
        return "\n".join(rows + [row("total", total, sum(self.compiling.values()))])


@contextmanager
def _stage(timings: Timings, name: str, say: Callable[[str], None]) -> Iterator[None]:
    """Announce a stage and record its wall time and its compile time in this process."""
    check_interrupt()
    say(name)
    start, compiled = time.perf_counter(), compile_seconds()
    yield
    timings.stages[name] = time.perf_counter() - start
    timings.compiling[name] = compile_seconds() - compiled
    check_interrupt()


def run(
    out: Path,
    workers: int = 2,
    say: Callable[[str], None] = lambda s: None,
    tick: Optional[Callable[[int, int], None]] = None,
    hybrid: bool = False,
    command: Sequence[str] = ("rmp", "reproduce"),
    overrides: Sequence[str] = (),
) -> tuple[Timings, list[str]]:
    """Reproduce the paper into ``out``; ``say`` announces stages, ``tick`` counts the runs of the
    sweeps and the flights of the ablation; ``hybrid`` adds the hybrid law (docs/studies.md) as
    a third law, swept and flown. Returns the stage times and the verdict in a few lines."""
    out, timings = Path(out), Timings()
    laws = PAPER_LAWS + (("hybrid",) if hybrid else ())
    base = _configs(laws, overrides)
    drawing = min(workers, DRAWERS)
    with process_pool(drawing, engine=False) as drawers:
        for _ in range(drawing if drawers else 0):  # the drawers import while this process plans and flies
            drawers.submit(drawn, None)
        block = _shared_horizon(base)
        base = {e: {c: _padded(cfg, block) for c, cfg in row.items()} for e, row in base.items()}
        plans = {(e, c): plan(cfg) for e, row in base.items() for c, cfg in row.items()}
        with _stage(timings, "erratum evidence", say):
            write_csv(out / files.DATA / files.ERRATUM, erratum_table())
        jax = all(str(cfg.sim.engine) == "jax" for row in base.values() for cfg in row.values())
        with process_pool(workers, threads=jax) as pool:
            mapper = pool_mapper(pool)
            tables = _sweeps(out, plans, mapper, timings, say, tick)
            with _stage(timings, "paired ablation and the paper's runs", say):
                finals = {
                    e: [
                        _padded(_with_best(base[e][c], _best_file(out, e, c), overrides), block) for c in laws
                    ]
                    for e in EXPERIMENTS
                }
                work, tabs, flown, ctx = _ablation(out, base, finals, laws, mapper, tick)
                hybrid_runs = _hybrid_runs(base, finals, pool) if hybrid else {}
                summaries, flights = _paper_runs(out, base, finals, laws, work, flown, hybrid_runs)
        with _stage(timings, "figures, heatmaps and the animation", say):
            _draw(out, pool_mapper(drawers))
    with _stage(timings, "REPORT.md and manifest.json", say):
        write_text(
            out / files.REPORT,
            report_markdown(
                out,
                summaries,
                tables,
                finals,
                tabs,
                ctx,
                flights,
                build_maze(base[EXPERIMENTS[0]][PAPER_LAWS[0]]),
            ),
        )
        configs = sorted(str(p.relative_to(out)) for p in out.glob("**/config*.yaml"))
        record = provenance.record(command, list(overrides), configs)
        write_text(out / files.PROVENANCE, json.dumps(record, indent=2) + "\n")
        write_text(out / files.MANIFEST, json.dumps(manifest(out, finals, record), indent=2) + "\n")
    return timings, ablation_text.terminal_lines(tabs, ctx, str(out / files.REPORT))


def _draw(out: Path, mapper) -> None:
    """The figures of both gain sets' folders and the GIF, one job each, listed and drawn by the
    ``mapper``'s processes (matplotlib keeps state per process), the longest first."""
    folders = [
        (out, "with the gains this reproduction's sweep selects", DRAWN),
        (out / files.PAPER_GAINS, "with the gains the paper reports (Section V)", DRAWN),
    ]
    parts = [jobs for _, jobs in sorted(mapper(folders, listed), key=lambda done: done[0])]
    jobs = [job for _, job in sorted((job for part in parts for job in part), key=lambda job: job[0])]
    for _ in mapper([(out, "exact"), *jobs], drawn):  # the animation, the studies' figures, ...
        check_interrupt()


def _configs(laws: Sequence[str], overrides: Sequence[str]) -> dict[str, dict[str, RmpConfig]]:
    """Every experiment's config for every law, with the user's ``overrides`` (which cannot
    choose an experiment or a law: the reproduction flies them all)."""
    picked = [o for o in overrides if chosen_option([o], "experiment") or chosen_option([o], "controller")]
    if picked:
        raise UserError(f"rmp reproduce flies both experiments and every law; {picked[0]} cannot choose one")
    return {
        e: {c: compose([f"experiment={e}", f"controller={c}", *overrides]) for c in laws} for e in EXPERIMENTS
    }


def _shared_horizon(base: dict[str, dict[str, RmpConfig]]) -> int:
    """On the jax engine with sim.horizon_block unset: the longest experiment's control
    samples, so that both experiments' flights (whose references differ in length) share each
    compiled program, the shorter padded by a few percent (docs/engine.md); else 0."""
    cfgs = [cfg for row in base.values() for cfg in row.values()]
    if any(str(c.sim.engine) != "jax" or c.sim.horizon_block or c.sim.duration is not None for c in cfgs):
        return 0
    samples = []
    for row in base.values():
        cfg = next(iter(row.values()))
        t_f = Experiment.cached(cfg).curve.t_f
        samples.append(len(control_grid(t_f, build_sim(cfg, t_f))))
    return max(samples)


def _padded(cfg: RmpConfig, block: int) -> RmpConfig:
    return replaced(cfg, {"sim.horizon_block": block}) if block else cfg


def _best_file(out: Path, experiment: str, law: str) -> Path:
    return out / files.SWEEPS / f"{experiment}_{law}" / files.best_gains(f"{experiment}_{law}")


def _sweeps(out: Path, plans: dict, mapper, timings: Timings, say, tick) -> dict:
    """The four (six with the hybrid law) gain sweeps, each checkpointed in its folder with its
    table, best gains file and config; their tables by (experiment, law)."""
    tables, done, total = {}, 0, sum(len(p.grid) for p in plans.values())
    for (e, c), sweep in plans.items():
        with _stage(timings, f"sweep {e} {c} ({len(sweep.grid)} runs)", say):
            folder = out / files.SWEEPS / f"{e}_{c}"
            progress = None if tick is None else (lambda d, n, o=done: tick(o + d, total))
            table = run_sweep(sweep, folder, mapper, stale="restart", progress=progress, say=say)
            write_outputs(folder, sweep_outputs(sweep, table)[0])
            tables[(e, c)] = table
            done += len(sweep.grid)
    return tables


def _ablation(out: Path, base: dict, finals: dict, laws: Sequence[str], mapper, tick=None) -> tuple:
    """The paired ablation with the paper's and the selected gains, written to ``out``: one
    batch per experiment, all four gain sets at every lambda with each tensor (the Euclidean runs
    are its lambda = 0 flights, the preconditioned ones its lambda = 1), ``tick`` counting its
    flights. (tasks, tables, Results by task, verdict context)."""
    pre_cfgs = [base[e]["preconditioned"] for e in EXPERIMENTS]
    selected = {
        e: {f"selected_{c}": _gain_row(cfg) for c, cfg in zip(laws, finals[e]) if c in PAPER_LAWS}
        for e in EXPERIMENTS
    }
    work = compare.plan(pre_cfgs, selected)
    tabs, flown = compare.run(pre_cfgs, work, mapper, tick)
    ctx = compare.context(pre_cfgs, PAPER_SHARES)
    write_outputs(out, compare.outputs(tabs, ctx))
    return work, tabs, flown, ctx


def _hybrid_runs(base: dict, finals: dict, pool) -> dict:
    """Per experiment, the hybrid law flown with its selected gains and with the configured ones."""
    jobs = [(finals[e][-1], [_gain_row(finals[e][-1]), _gain_row(base[e]["hybrid"])]) for e in EXPERIMENTS]
    done = pool.map(fly_recorded, *zip(*jobs)) if pool else (fly_recorded(*job) for job in jobs)
    return dict(zip(EXPERIMENTS, done))


def _paper_runs(out: Path, base: dict, finals: dict, laws, work, flown, hybrid_runs) -> tuple[dict, dict]:
    """The paper's CSVs, with the selected gains (``out``) and the paper's (``out``/paper_gains):
    the ablation's flights (the hybrid law's own), with the references. (summary.json's content
    by (experiment, 0 selected | 1 paper's), every run's table by path)."""
    references = runs.references(base[EXPERIMENTS[0]][PAPER_LAWS[0]])
    summaries, tables = {}, {}
    for e in EXPERIMENTS:
        for folder, cfgs, which in (
            (out, finals[e], 0),
            (out / files.PAPER_GAINS, [base[e][c] for c in laws], 1),
        ):
            results = [
                hybrid_runs[e].take(which)
                if cfg.controller.name == "hybrid"
                else compare.flown_result(
                    work,
                    flown,
                    e,
                    _gain_row(cfg),
                    0.0 if cfg.controller.name == "euclidean" else cfg.controller.lam,
                    cfg.controller.tensor,
                )
                for cfg in cfgs
            ]
            stage = runs.simulate(cfgs, results, references)
            outputs = {rel: item for rel, item in stage.outputs.items() if rel.parent.name == "data"}
            tables |= {folder / rel: item for rel, item in outputs.items() if not isinstance(item, str)}
            outputs[Path(files.experiment_summary(e))] = stage.outputs[Path(files.SUMMARY)]
            outputs |= {rel: text for rel, text in stage.outputs.items() if files.is_config(rel)}
            write_outputs(folder, outputs)
            summaries[(e, which)] = stage.summary
    return summaries, tables


def _gain_row(cfg: RmpConfig) -> list[float]:
    return [float(getattr(cfg.gains, k)) for k in GAIN_KEYS]


def _with_best(cfg: RmpConfig, best: Path, overrides: Sequence[str] = ()) -> RmpConfig:
    """``cfg`` (composed with the user's ``overrides``) with the sweep's selected gains (and its
    lambda, when the file holds one), or the paper's when no point succeeded: the config
    ``--gains`` would compose, the user's overrides of those keys winning."""
    if not best.exists():
        return cfg
    chosen = [f"experiment={cfg.experiment.name}", f"controller={cfg.controller.name}"]
    if any("${" in o for o in overrides):  # an interpolation may read the gains: Hydra resolves it
        return compose(gains_overrides(best, chosen)[0] + chosen + list(overrides))
    mine = {override_key(o) for o in overrides}
    return replaced(cfg, {k: v for k, v in gains_values(best, chosen)[0].items() if k not in mine})


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def manifest(out: Path, finals, record: dict) -> dict:
    """The provenance ``record``, the resolved configs, the sha256 of every CSV and of every
    other file of the folder (the report, the configs, the figures), checkpoints aside."""
    written = files.manifested(out)
    return {
        **record,
        "configs": {
            f"{cfg.experiment.name}_{cfg.controller.name}": plain(cfg)
            for e in EXPERIMENTS
            for cfg in finals[e]
        },
        "csv_sha256": {str(p.relative_to(out)): _sha256(p) for p in written if p.suffix == ".csv"},
        "file_sha256": {str(p.relative_to(out)): _sha256(p) for p in written if p.suffix != ".csv"},
    }
