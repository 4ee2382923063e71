"""The ``rmp`` command line: parse options and overrides, call one function, print.

Shared options are declared once (``typing.Annotated``); the studies that share one shape —
compose a config per experiment, plan, fly on workers, write tables and figures — are
registered from the table STUDIES.
"""

from __future__ import annotations

import functools
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Callable, List, Optional

import typer

from rmp.errors import INTERRUPTED, RunError, UserError, check_interrupt, one_line
from rmp.setup import compose as rconfig

app = typer.Typer(
    no_args_is_help=True,
    help="Riemannian metric preconditioning: experiments of the paper, from config to figures.",
)
study_app = typer.Typer(no_args_is_help=True, help="Studies beyond the paper (docs/studies.md).")
app.add_typer(study_app, name="study")

Overrides = Annotated[
    Optional[List[str]],
    typer.Argument(help="Hydra overrides, e.g. controller=preconditioned gains.kq=5", show_default=False),
]
Out = Annotated[
    Optional[str],
    typer.Option("--out", parser=str, metavar="DIR", help="Output folder (default: new under outputs/)"),
]
Force = Annotated[bool, typer.Option("--force", metavar="", help="Write into a --out that holds other files")]
Quiet = Annotated[
    bool, typer.Option("--quiet", metavar="", help="Print nothing but errors and the output folder")
]
Workers = Annotated[int, typer.Option("--workers", help="Worker processes")]
Executor = Annotated[str, typer.Option("--executor", help="local | dask")]
Address = Annotated[Optional[str], typer.Option("--address", help="Dask scheduler, e.g. tcp://HOST:8786")]
Folder = Annotated[Path, typer.Argument(help="A folder an rmp command wrote")]
EXTRA = {"allow_extra_args": False, "ignore_unknown_options": True}


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"rmp {version('rmp')}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print rmp's version and exit")
    ] = False,
) -> None:
    """Riemannian metric preconditioning: experiments of the paper, from config to figures."""


def epilog(*examples: str, groups: bool = True) -> str:
    """A command's help epilog: its examples and, for a command that takes overrides, the
    config groups with their options."""
    lines = ["Examples:", "", *(f"  {e}" for e in examples)]
    if groups:
        found = rconfig.config_groups()
        notes = {
            "field": " (field@alt_field=OPTION: the other experiment's field)",
            "gains": " (follows experiment and controller unless chosen)",
        }
        lines += ["", "Config groups, GROUP=OPTION (any key: KEY=VALUE; rmp config prints them all):", ""]
        lines += [f"  {g}: {', '.join(o)}{notes.get(g, '')}" for g, o in found.items() if len(o) > 1]
        lines.append(f"  one option each: {', '.join(g for g, o in found.items() if len(o) == 1)}")
    return "\n".join(lines)


def user_errors(fn: Callable) -> Callable:
    """A UserError (or the machine's OSError) is one line on stderr and exit code 2, a RunError
    exit 1, an interrupt exit 130; no traceback; the command's writes are confined to its
    folder while it runs."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        from rmp.output import files

        try:
            result = fn(*args, **kwargs)
            check_interrupt()  # a signal whose KeyboardInterrupt a callback swallowed still ends the run
            return result
        except UserError as exc:
            typer.echo(f"rmp: error: {exc}", err=True)
            raise typer.Exit(2) from None
        except RunError as exc:
            typer.echo(f"rmp: error: {exc}", err=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            typer.echo("rmp: interrupted; what finished is kept (the same command resumes a sweep)", err=True)
            _leave_abandoned_flights(130)
            raise typer.Exit(130) from None
        except OSError as exc:  # the machine's answer (no space, no permission), not a bug of the input's
            where = f"{exc.filename}: " if exc.filename else ""
            typer.echo(f"rmp: error: {where}{exc.strerror or one_line(exc)}", err=True)
            raise typer.Exit(2) from None
        finally:
            files.confine(None)

    return wrapper


def _leave_abandoned_flights(code: int) -> None:
    """Exit now, without the interpreter's shutdown, once jax is loaded: an interrupted flight
    or compilation may still run in XLA's threads (rmp.sim.compiled.interruptible), which the
    shutdown cannot unwind. Every file rmp writes is complete or absent already."""
    import os

    if "jax" in sys.modules:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def command_line(ctx: typer.Context) -> list[str]:
    """The running command as rmp parsed it: rmp, the command, each option given, the arguments."""
    words = ["rmp", *ctx.command_path.split()[1:]]
    arguments = []
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if isinstance(param, typer.core.TyperArgument):
            arguments += [str(v) for v in value] if isinstance(value, (list, tuple)) else [str(value)]
        elif value is not None and value != param.default:
            words += [param.opts[0]] if param.is_flag else [param.opts[0], str(value)]
    return words + arguments


def _folder(out, command: str, force: bool) -> Path:
    from rmp.output.files import output_folder

    return output_folder(out, command, force)


def _write(ctx: typer.Context, folder: Path, outputs: dict, overrides) -> list[Path]:
    """Write a command's ``outputs`` and its provenance.json (command line, overrides, versions)."""
    from rmp.output import provenance
    from rmp.output.tables import write_outputs

    return write_outputs(folder, outputs | provenance.output(outputs, command_line(ctx), overrides))


def _say(quiet: bool, *lines: str) -> None:
    if not quiet:
        for line in lines:
            typer.echo(line)


def _wrote(folder: Path, count: int, quiet: bool) -> None:
    """The last line of a command that writes: where (printed under --quiet too)."""
    typer.echo(str(folder) if quiet else f"wrote {count} files under {folder}")


def _check_executor(workers: int, executor: str, address: Optional[str]) -> None:
    """--workers, --executor and --address, checked before anything runs."""
    from rmp.studies.executors import EXECUTORS

    if workers < 1:
        raise UserError(f"--workers must be >= 1; got {workers}")
    if executor not in EXECUTORS:
        raise UserError(f"--executor must be one of {', '.join(EXECUTORS)}; got {executor!r}")
    if executor == "dask" and not address:
        raise UserError("--executor dask needs --address tcp://HOST:PORT")


def _notes(notes: list[str], quiet: bool) -> None:
    for note in notes if not quiet else ():
        typer.echo(f"rmp: note: {note}", err=True)


@app.command(
    context_settings=EXTRA,
    epilog=epilog(
        "rmp config controller=preconditioned controller.lam=2",
        "rmp config --section gains experiment=inexact",
    ),
)
@user_errors
def config(
    overrides: Overrides = None,
    section: Annotated[Optional[str], typer.Option("--section", help="Print one section, e.g. gains")] = None,
    cfg: Annotated[
        str, typer.Option("--cfg", help="job (what Hydra's --cfg job prints; the only kind)")
    ] = "job",
) -> None:
    """Print the resolved config (like Hydra's --cfg job), or one section of it."""
    if cfg != "job":
        raise UserError(
            f"--cfg {cfg}: rmp prints the job's config only (--cfg job); Hydra's own is not rmp's"
        )
    typer.echo(rconfig.to_yaml(rconfig.compose(overrides or []), section), nl=False)


@app.command(context_settings=EXTRA, epilog=epilog("rmp reference --out outputs/ref reference.csv_dt=0.02"))
@user_errors
def reference(
    ctx: typer.Context,
    overrides: Overrides = None,
    out: Out = None,
    force: Force = False,
    quiet: Quiet = False,
):
    """Write both references, the quiver grid of X and config.yaml (Section V)."""
    from rmp.output.tables import reference_stage

    folder = _folder(out, "reference", force)
    stage = reference_stage(rconfig.compose(overrides or []))
    _finish(ctx, stage, folder, quiet, overrides or [])


def _finish(ctx: typer.Context, stage, folder: Path, quiet: bool, overrides) -> None:
    """Write a stage's outputs, print its tables (units in the headers) and where it wrote."""
    written = _write(ctx, folder, stage.outputs, overrides)
    _show(stage, quiet)
    _wrote(folder, len(written), quiet)


def _show(stage, quiet: bool) -> None:
    from rmp.output.terminal import table

    _say(quiet, *(table(frame, title) + "\n" for title, frame in stage.printed.items()), *stage.notes)


@app.command(
    context_settings=EXTRA,
    epilog=epilog("rmp simulate experiment=inexact controller=preconditioned gains.kq=5 --out outputs/sim"),
)
@user_errors
def simulate(
    ctx: typer.Context,
    overrides: Overrides = None,
    out: Out = None,
    gains: Annotated[
        Optional[Path],
        typer.Option(
            "--gains", help="A gains file, e.g. a sweep's best_*.yaml: its gains, experiment, law and lambda"
        ),
    ] = None,
    config_file: Annotated[
        Optional[Path],
        typer.Option(
            "--config", help="Re-run saved configs: a config_*.yaml an output folder holds, or the folder"
        ),
    ] = None,
    force: Force = False,
    quiet: Quiet = False,
) -> None:
    """Fly the closed loop; with no controller= override, both laws (Section V)."""
    from rmp.output.tables import simulate_stage

    cfgs, overrides, notes = rconfig.simulate_configs(overrides or [], gains, config_file)
    _notes(notes, quiet)
    folder = _folder(out, "simulate", force)
    stage = simulate_stage(cfgs)
    _finish(ctx, stage, folder, quiet, overrides)


def _run_sweep(ctx, overrides, out, workers, executor, address, force, quiet) -> None:
    """Sweep a gain grid (Section V-A) in parallel; resumable; writes the table and the best gains."""
    from rmp.output.terminal import progress, table
    from rmp.studies import executors
    from rmp.studies import sweep as rsweep

    _check_executor(workers, executor, address)
    cfg = rconfig.compose_sweep(list(overrides or []))
    plan = rsweep.plan(cfg)
    mapper = executors.connect(executor, workers, address)
    folder = _folder(out, "sweep", force)
    with progress(quiet, f"sweep {cfg.experiment.name} {cfg.controller.name}") as tick:
        say = lambda line: typer.echo(f"rmp: {line}", err=True)  # noqa: E731
        found = rsweep.run(plan, folder, mapper, progress=tick, say=say)
    outputs, top = rsweep.sweep_outputs(plan, found)
    written = _write(ctx, folder, outputs, overrides or [])
    title = f"best five of {int(found['success'].sum())} successful / {len(found)}"
    _say(quiet, table(top, title) if len(top) else f"{title}: none succeeded")
    _wrote(folder, len(written), quiet)


def _with_options(run: Callable, doc: str) -> Callable:
    """A typer command taking the overrides and the shared options of the commands that fly on
    workers (--out, --workers, --executor, --address, --force, --quiet), calling ``run``."""

    def command(
        ctx: typer.Context,
        overrides: Overrides = None,
        out: Out = None,
        workers: Workers = 2,
        executor: Executor = "local",
        address: Address = None,
        force: Force = False,
        quiet: Quiet = False,
    ) -> None:
        run(ctx, overrides, out, workers, executor, address, force, quiet)

    command.__doc__ = doc
    return user_errors(command)


app.command(
    "sweep",
    context_settings=EXTRA,
    epilog=epilog(
        "rmp sweep experiment=inexact controller=preconditioned --out outputs/sw",
        "rmp sweep sweep.grid.kq='1,5,9' sweep.grid.lam='range(0,5,0.5)' controller=preconditioned",
    ),
)(_with_options(_run_sweep, _run_sweep.__doc__))


@app.command(
    context_settings=EXTRA,
    epilog=epilog(
        "rmp tune --gains outputs/sw/best_inexact_preconditioned.yaml --out outputs/tuned",
        "rmp tune experiment=exact controller=preconditioned tune.lam=true tune.objective=tracking",
    ),
)
@user_errors
def tune(
    ctx: typer.Context,
    overrides: Overrides = None,
    out: Out = None,
    gains: Annotated[
        Optional[Path], typer.Option("--gains", help="Start from a gains file (its law and lambda too)")
    ] = None,
    force: Force = False,
    quiet: Quiet = False,
) -> None:
    """Tune the gains (and lambda) by gradient descent through the flight, then judge every
    iterate by the sweep's strict success test (docs/tune.md)."""
    from rmp.output.plots import plot_folder
    from rmp.output.terminal import progress, table
    from rmp.studies.tune import COMPARISON
    from rmp.studies.tune import tune as run_tune

    (cfg,), overrides, notes = rconfig.simulate_configs(overrides or [], gains, None, "preconditioned")
    _notes(notes, quiet)
    folder = _folder(out, "tune", force)
    with progress(quiet, f"tune {cfg.experiment.name} {cfg.controller.name}") as tick:
        outputs, message = run_tune(cfg, tick)
    written = _write(ctx, folder, outputs, overrides)
    figures = plot_folder(folder)
    shown = outputs[Path(COMPARISON)].drop(columns=["smooth_objective", "penalty"])
    _say(quiet, table(shown.set_index("point").T.rename_axis("point").reset_index()), message)
    _wrote(folder, len(written) + len(figures), quiet)


@dataclass(frozen=True)
class StudySpec:
    """A command of one shape: a config per experiment (``controller`` unless chosen), the
    work planned and checked by ``module.prepare(cfgs)``, flown by ``module.run(cfgs, work,
    folder, mapper, tick) -> outputs``, written with its figures, and ``shown`` on the
    terminal: the name of a table of the outputs (with its columns), or ``module.FUNCTION``
    (cfgs, outputs, folder) -> text. Every study runs on local workers or a Dask cluster."""

    command: str
    doc: str
    examples: tuple[str, ...]
    controller: str
    module: str
    prepare: str
    run: str
    shown: tuple


STUDIES = (
    StudySpec(
        "compare",
        "The paired ablation: the same gains with the preconditioner at each compare.lams and at lambda = 0.",
        ("rmp compare experiment=inexact compare.lams='[1,3,10]' --out outputs/cmp",),
        "preconditioned",
        "rmp.studies.compare",
        "tasks",
        "compare_study",
        ("terminal",),
    ),
    StudySpec(
        "study lambda",
        "lambda from study.lam.curve at the configured gains, jointly with sweep.grid (study.lam.joint), "
        "and the map of where the preconditioner helps.",
        ("rmp study lambda study.lam.curve='range(0,3,0.5)' study.lam.joint=''",),
        "preconditioned",
        "rmp.studies.lambda_study",
        "lambda_plans",
        "lambda_study",
        ("lambda_study.csv", ["experiment", "lam", "success", "pos_rms", "effort_l2", "objective"]),
    ),
    StudySpec(
        "study robustness",
        "Monte-Carlo over start offsets, mass/inertia errors, a constant force and measurement noise, "
        "per law.",
        ("rmp study robustness study.robustness.samples=200 study.robustness.seed=3",),
        "euclidean",
        "rmp.studies.robustness",
        "robustness_tasks",
        "robustness_study",
        ("robustness_summary.csv", None),
    ),
    StudySpec(
        "study sensitivity",
        "The paired ablation at the samples of a seeded design over what the paper does not report "
        "(the fields' speed, centring, widths, gates; the second field); resumable.",
        (
            "rmp study sensitivity study.sensitivity.samples=64 --out outputs/sens",
            "rmp study sensitivity study.sensitivity.method=sobol "
            "study.sensitivity.ranges.field.v0='[0.3,0.7]'",
        ),
        "preconditioned",
        "rmp.studies.sensitivity",
        "sensitivity_tasks",
        "sensitivity_study",
        (
            "sensitivity_summary.csv",
            [
                "experiment",
                "gain_set",
                "lam",
                "measure",
                "share_better",
                "share_tie",
                "share_worse",
                "verdict",
            ],
        ),
    ),
)


def _run_study(spec: StudySpec, ctx, overrides, out, workers, executor, address, force, quiet) -> None:
    """Compose one config per experiment, plan and check the work before anything runs, fly it
    on local workers or Dask, write its outputs and figures, print what the spec shows."""
    import importlib

    from rmp.output.plots import plot_folder
    from rmp.output.tables import config_outputs
    from rmp.output.terminal import progress, table
    from rmp.studies.executors import connect

    _check_executor(workers, executor, address)
    module = importlib.import_module(spec.module)
    cfgs = rconfig.study_configs(list(overrides or []), spec.controller)
    work = getattr(module, spec.prepare)(cfgs)
    mapper = connect(executor, workers, address)
    folder = _folder(out, spec.command, force)
    with progress(quiet, spec.command) as tick:
        outputs = getattr(module, spec.run)(cfgs, work, folder, mapper, tick)
    outputs |= config_outputs(cfgs, ("experiment",))
    written = _write(ctx, folder, outputs, overrides or [])
    figures = plot_folder(folder)
    _wrote(folder, len(written) + len(figures), quiet)
    name, *columns = spec.shown  # last: a verdict ends the output
    if name.endswith(".csv"):
        frame = outputs[Path(name)]
        _say(quiet, table(frame[columns[0]] if columns[0] else frame))
    else:
        _say(quiet, getattr(module, name)(cfgs, outputs, folder))


def _register(spec: StudySpec) -> None:
    """A typer command for ``spec`` (rmp NAME, or rmp study NAME)."""
    words = spec.command.split()
    group, name = (study_app, words[1]) if words[0] == "study" else (app, spec.command)
    command = _with_options(functools.partial(_run_study, spec), spec.doc)
    group.command(name, context_settings=EXTRA, epilog=epilog(*spec.examples))(command)


for _spec in STUDIES:
    _register(_spec)


@app.command(
    context_settings=EXTRA,
    epilog=epilog("rmp diagnose experiment=inexact diagnose.gains=own --out outputs/why"),
)
@user_errors
def diagnose(
    ctx: typer.Context,
    overrides: Overrides = None,
    out: Out = None,
    force: Force = False,
    quiet: Quiet = False,
):
    """Frozen-time linearisation of the error dynamics along the reference, per law (Remark of Section IV)."""
    from rmp.output.plots import plot_folder
    from rmp.studies.diagnose import diagnose_stage

    folder = _folder(out, "diagnose", force)
    stage = diagnose_stage(rconfig.study_configs(list(overrides or []), "preconditioned"))
    written = _write(ctx, folder, stage.outputs, overrides or []) + plot_folder(folder)
    _show(stage, quiet)
    _wrote(folder, len(written), quiet)


@app.command(epilog=epilog("rmp erratum --out outputs/erratum", groups=False))
@user_errors
def erratum(
    ctx: typer.Context,
    out: Annotated[
        Optional[str],
        typer.Option("--out", parser=str, metavar="DIR", help="Also write DIR/data/erratum.csv"),
    ] = None,
    force: Force = False,
) -> None:
    """Show the evidence of docs/erratum.md: printed vs corrected Lemma against Christoffel symbols."""
    from rmp.output import files
    from rmp.studies.erratum import erratum_table

    folder = _folder(out, "erratum", force) if out is not None else None
    found = erratum_table()
    summary = found.groupby("lam")[[c for c in found.columns if c.endswith("rel_err")]].max()
    typer.echo("relative error of T against the Christoffel symbols of g_mu (200 points; worst of 3 fields):")
    typer.echo(summary.to_string(float_format=lambda v: f"{v:.2e}"))
    if folder is not None:
        _write(ctx, folder, {files.DATA / files.ERRATUM: found}, [])


@app.command(
    context_settings=EXTRA,
    epilog=epilog(
        "rmp reproduce --out outputs/paper --workers 2",
        "rmp reproduce --hybrid --out outputs/paper3",
        "rmp reproduce field.v0=0.6 --out outputs/paper_v06",
    ),
)
@user_errors
def reproduce(
    ctx: typer.Context,
    overrides: Overrides = None,
    out: Annotated[
        str, typer.Option("--out", parser=str, metavar="DIR", help="Output folder")
    ] = "outputs/paper",
    workers: Workers = 2,
    hybrid: Annotated[
        bool, typer.Option("--hybrid", metavar="", help="Also sweep and fly the hybrid law, a third curve")
    ] = False,
    force: Force = False,
    quiet: Quiet = False,
) -> None:
    """Reproduce the paper: references, four sweeps, the paired ablation, the paper's CSVs, figures,
    GIF, REPORT.md; overrides change the set-up (the manifest records them)."""
    from rmp.output.terminal import progress
    from rmp.studies.reproduce import run

    _check_executor(workers, "local", None)
    folder = _folder(out, "reproduce", force)
    with progress(quiet, "sweep runs") as tick:
        timings, verdict = run(
            folder,
            workers,
            say=(lambda s: None) if quiet else (lambda s: typer.echo(f"stage: {s}", err=True)),
            tick=tick,
            hybrid=hybrid,
            command=command_line(ctx),
            overrides=list(overrides or []),
        )
    _say(
        quiet, "stage times:\n" + timings.table(), f"wrote {folder}/REPORT.md, manifest.json, data/, figures/"
    )
    typer.echo("\n".join(verdict) if not quiet else str(folder))


@app.command(epilog=epilog("rmp plot outputs/sim --log-errors", groups=False))
@user_errors
def plot(
    folder: Folder,
    log_errors: Annotated[
        bool,
        typer.Option("--log-errors", metavar="", help="Also the error panels on a log scale (*_log.png)"),
    ] = False,
    view3d: Annotated[
        bool, typer.Option("--3d", metavar="", help="Also each experiment's flights in 3-D")
    ] = False,
) -> None:
    """Draw every figure FOLDER's files allow (runs, references, sweeps, studies) into FOLDER/figures."""
    from rmp.output import files
    from rmp.output.plots import plot_folder

    files.confine(folder)
    for path in plot_folder(folder, log_errors, view3d):
        typer.echo(str(path))


@app.command(epilog=epilog("rmp animate outputs/sim --fps 20", groups=False))
@user_errors
def animate(
    folder: Folder,
    experiment: Annotated[
        Optional[str], typer.Option("--experiment", help="exact | inexact (default: each the folder holds)")
    ] = None,
    fps: Annotated[float, typer.Option("--fps", help="Frames per second of simulated time")] = 10.0,
) -> None:
    """Write a GIF of the bodies flying the maze, one per law, for each experiment in FOLDER/data."""
    from rmp.output import files
    from rmp.output.animate import animate as make_gif
    from rmp.output.plots import experiment_stems

    files.confine(folder)
    found = sorted({s.split("_")[0] for s in experiment_stems(Path(folder) / files.DATA)})
    if experiment is not None and experiment not in ("exact", "inexact"):
        raise UserError(f"--experiment must be one of exact, inexact; got {experiment!r}")
    for name in [experiment] if experiment else found or ["exact"]:
        typer.echo(str(make_gif(folder, name, fps)))


@app.command(epilog=epilog("rmp verify outputs/paper", groups=False))
@user_errors
def verify(folder: Annotated[Path, typer.Argument(help="A reproduction's folder")] = Path("outputs/paper")):
    """Check a reproduction: its CSVs' schema, figures, every file's sha256, REPORT.md, the verdict."""
    from rmp.output.verify import verify_folder

    for line in verify_folder(folder):
        typer.echo(line)


def main() -> None:
    """Console-script entry point. SIGTERM (what timeout, kill and batch schedulers send) is
    handled like Ctrl-C: workers are ended, finished work kept."""
    import signal

    def interrupted(_signum, _frame):
        INTERRUPTED.set()
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupted)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, interrupted)
    sys.exit(app())
