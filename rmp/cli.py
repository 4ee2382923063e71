"""The ``rmp`` command line: parse, compose configs, call library functions."""

from __future__ import annotations

import functools
import sys
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import Callable, List, Optional

import typer

from rmp.errors import INTERRUPTED, RunError, UserError, check_interrupt, one_line
from rmp.setup import compose as rconfig

app = typer.Typer(
    no_args_is_help=True,
    help="Riemannian metric preconditioning: experiments of the paper, from config to figures.",
)


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"rmp {version('rmp')}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print rmp's version and exit"
    ),
) -> None:
    """Riemannian metric preconditioning: experiments of the paper, from config to figures."""


OVERRIDES = typer.Argument(
    None, help="Hydra overrides, e.g. controller=preconditioned gains.kq=5", show_default=False
)
EXTRA = {"allow_extra_args": False, "ignore_unknown_options": True}
OUT = typer.Option(
    None, "--out", parser=str, metavar="DIR", help="Output folder (default: new under outputs/)"
)
QUIET = typer.Option(False, "--quiet", metavar="", help="Print nothing but errors")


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
    """Turn a UserError into one line on stderr and exit code 2, with no traceback."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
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
            from rmp.output import files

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


@app.command(context_settings=EXTRA, epilog=epilog("rmp config controller=preconditioned controller.lam=2"))
@user_errors
def config(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """Print the resolved config (like Hydra's --cfg job)."""
    typer.echo(rconfig.to_yaml(rconfig.compose(overrides or [])), nl=False)


def output_folder(out, command: str) -> Path:
    """``--out``, checked at once (a folder, writable), or a new folder under outputs/; every
    write of the command is then confined to it (rmp.output.files.confine)."""
    from rmp.output import files

    if out is not None and str(out) == "":
        raise UserError("--out '' names no folder; give one, e.g. --out outputs/run (or leave --out out)")
    folder = files.ensure_folder(Path(out)) if out is not None else new_output_dir(command)
    files.confine(folder)
    return folder


def new_output_dir(command: str) -> Path:
    """A new folder outputs/{date}_{time}_{command}[_n] for a run without --out."""
    stamp = datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    base = Path("outputs") / f"{stamp}_{command}"
    path, n = base, 1
    while path.exists():
        path, n = base.with_name(f"{base.name}_{n}"), n + 1
    return path


EXECUTOR = typer.Option("local", "--executor", help="local | dask")
ADDRESS = typer.Option(None, "--address", help="Dask scheduler, e.g. tcp://HOST:8786")


def _check_executor(workers: int, executor: str, address: Optional[str]) -> None:
    """--workers, --executor and --address, checked before anything runs."""
    from rmp.studies.executors import EXECUTORS

    _check_workers(workers)
    if executor not in EXECUTORS:
        raise UserError(f"--executor must be one of {', '.join(EXECUTORS)}; got {executor!r}")
    if executor == "dask" and not address:
        raise UserError("--executor dask needs --address tcp://HOST:PORT")


def _check_workers(workers: int) -> int:
    """``--workers``, which must be at least 1."""
    if workers < 1:
        raise UserError(f"--workers must be >= 1; got {workers}")
    return workers


def _table(frame) -> str:
    return frame.to_string(index=False, float_format=lambda v: f"{v:.4g}")


@app.command(context_settings=EXTRA, epilog=epilog("rmp reference --out outputs/ref reference.csv_dt=0.02"))
@user_errors
def reference(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    quiet: bool = QUIET,
) -> None:
    """Write both references, the quiver grid of X and config.yaml (Section V)."""
    from rmp.output.tables import reference_stage

    folder = output_folder(out, "reference")
    _finish(ctx, reference_stage(rconfig.compose(overrides or [])), folder, quiet, overrides or [])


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


def _write(ctx: typer.Context, folder: Path, outputs: dict, overrides) -> list[Path]:
    """Write a command's ``outputs`` and its provenance.json (command line, overrides, versions)."""
    from rmp.output import provenance
    from rmp.output.tables import write_outputs

    return write_outputs(folder, outputs | provenance.output(outputs, command_line(ctx), overrides))


def _finish(ctx: typer.Context, stage, out: Path, quiet: bool, overrides) -> None:
    written = _write(ctx, out, stage.outputs, overrides)
    if not quiet:
        for title, frame in stage.printed.items():
            typer.echo(f"{title}:\n{_table(frame)}\n")
        typer.echo(f"wrote {len(written)} files under {out}")


@app.command(
    context_settings=EXTRA,
    epilog=epilog(
        "rmp simulate experiment=inexact controller=preconditioned gains.kq=5 --out outputs/sim",
    ),
)
@user_errors
def simulate(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    gains: Optional[Path] = typer.Option(
        None,
        "--gains",
        help="A gains file, e.g. a sweep's best_*.yaml: its gains, experiment, law and lambda",
    ),
    config_file: Optional[Path] = typer.Option(
        None,
        "--config",
        help="Re-run saved configs: a config_*.yaml an output folder holds, or the folder (all of them)",
    ),
    quiet: bool = QUIET,
) -> None:
    """Fly the closed loop; with no controller= override, both laws (Section V)."""
    from rmp.output.tables import simulate_stage

    cfgs, overrides, notes = rconfig.simulate_configs(overrides or [], gains, config_file)
    for note in notes if not quiet else ():
        typer.echo(f"rmp: note: {note}", err=True)
    folder = output_folder(out, "simulate")
    _finish(ctx, simulate_stage(cfgs), folder, quiet, overrides)


@app.command(
    context_settings=EXTRA,
    epilog=epilog(
        "rmp sweep experiment=inexact controller=preconditioned --out outputs/sw",
        "rmp sweep sweep.grid.kq='1,5,9' sweep.grid.lam='range(0,5,0.5)' controller=preconditioned",
    ),
)
@user_errors
def sweep(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    workers: int = typer.Option(2, "--workers", help="Worker processes (local executor)"),
    executor: str = EXECUTOR,
    address: Optional[str] = ADDRESS,
    quiet: bool = QUIET,
) -> None:
    """Sweep a gain grid (Section V-A) in parallel; resumable; writes the table and the best gains."""
    from rmp.studies import executors
    from rmp.studies import sweep as rsweep
    from rmp.studies.sweep import sweep_outputs

    _check_executor(workers, executor, address)
    cfg = rconfig.compose_sweep(list(overrides or []))
    plan = rsweep.plan(cfg)
    mapper = executors.connect(executor, workers, address)
    folder = output_folder(out, "sweep")
    with _progress(quiet, f"sweep {cfg.experiment.name} {cfg.controller.name}") as tick:
        table = rsweep.run(
            plan, folder, mapper, progress=tick, say=lambda line: typer.echo(f"rmp: {line}", err=True)
        )
    outputs, top = sweep_outputs(plan, table)
    _write(ctx, folder, outputs, overrides or [])
    if not quiet:
        typer.echo(f"best five of {int(table['success'].sum())} successful / {len(table)}:")
        typer.echo(_table(top) if len(top) else "(none succeeded)")
        typer.echo(f"wrote {', '.join(str(p) for p in outputs)} under {folder}")


@contextmanager
def _progress(quiet: bool, label: str):
    """A rich progress bar with ETA on stderr, or a line per tick where stderr is not a
    terminal (a log file, CI); yields tick(done, total)."""
    if quiet:
        yield None
        return
    from rich.console import Console

    if not Console(stderr=True).is_terminal:
        import time

        start = time.perf_counter()

        def line(done: int, total: int) -> None:
            typer.echo(f"rmp: {label}: {done}/{total} after {time.perf_counter() - start:.1f} s", err=True)

        yield line
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=Console(stderr=True), transient=False) as bar:
        task = bar.add_task(label, total=None)

        def tick(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield tick


@app.command(
    context_settings=EXTRA,
    epilog=epilog(
        "rmp tune --gains outputs/sw/best_inexact_preconditioned.yaml --out outputs/tuned",
        "rmp tune experiment=exact controller=preconditioned tune.lam=true tune.iterations=40",
    ),
)
@user_errors
def tune(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    gains: Optional[Path] = typer.Option(
        None, "--gains", help="Start from a gains file, e.g. a sweep's best_*.yaml (its law and lambda too)"
    ),
    quiet: bool = QUIET,
) -> None:
    """Tune the gains (and lambda) by gradient descent through the flight, then judge every
    iterate by the sweep's strict success test (docs/tune.md)."""
    from rmp.output.plots import plot_folder
    from rmp.studies.tune import COMPARISON
    from rmp.studies.tune import tune as run_tune

    (cfg,), overrides, notes = rconfig.simulate_configs(overrides or [], gains, None, "preconditioned")
    for note in notes if not quiet else ():
        typer.echo(f"rmp: note: {note}", err=True)
    folder = output_folder(out, "tune")
    with _progress(quiet, f"tune {cfg.experiment.name} {cfg.controller.name}") as tick:
        outputs, message = run_tune(cfg, tick)
    _write(ctx, folder, outputs, overrides)
    figures = plot_folder(folder)
    if not quiet:
        shown = outputs[Path(COMPARISON)].drop(columns=["smooth_objective", "penalty"])
        typer.echo(f"{message}\n{_table(shown.set_index('point').T.rename_axis('point').reset_index())}")
        typer.echo(f"wrote {', '.join(p.name for p in outputs)} and {len(figures)} figures under {folder}")


study_app = typer.Typer(no_args_is_help=True, help="Studies beyond the paper (docs/studies.md).")
app.add_typer(study_app, name="study")
WORKERS = typer.Option(2, "--workers", help="Worker processes")


def _study(
    ctx: typer.Context,
    name: str,
    overrides,
    default_controller: str,
    prepare: Callable,
    run: Callable,
    shown: Callable,
    out: Optional[Path],
    workers: int,
    quiet: bool,
    executor: str = "local",
    address: Optional[str] = None,
) -> None:
    """Compose one config per experiment, ``prepare`` the study's work (refusing bad input
    before anything runs), ``run`` it on ``executor`` (local workers or Dask), write its outputs
    and figures, print ``shown``."""
    from rmp.output.plots import plot_folder
    from rmp.output.tables import config_outputs
    from rmp.setup.compose import study_configs
    from rmp.studies.executors import connect

    _check_executor(workers, executor, address)
    cfgs = study_configs(list(overrides or []), default_controller)
    work = prepare(cfgs)
    mapper = connect(executor, workers, address)
    folder = output_folder(out, f"study_{name}")
    with _progress(quiet, f"{name} study") as tick:
        outputs = run(cfgs, work, folder, mapper, tick) | config_outputs(cfgs, ("experiment",))
    _write(ctx, folder, outputs, overrides or [])
    figures = plot_folder(folder)
    if not quiet:
        typer.echo(f"wrote {', '.join(p.name for p in outputs)} and {len(figures)} figures under {folder}")
        result = shown(outputs)
        typer.echo(result if isinstance(result, str) else _table(result))


@study_app.command(
    "lambda",
    context_settings=EXTRA,
    epilog=epilog("rmp study lambda study.lam.curve='range(0,3,0.5)' study.lam.joint=''"),
)
@user_errors
def study_lambda(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    workers: int = WORKERS,
    quiet: bool = QUIET,
) -> None:
    """lambda from study.lam.curve at the configured gains, and jointly with sweep.grid (study.lam.joint)."""
    from rmp.studies.lambda_study import lambda_plans, lambda_study

    _study(
        ctx,
        "lambda",
        overrides,
        "preconditioned",
        lambda_plans,
        lambda_study,
        lambda o: o[Path("lambda_study.csv")][
            ["experiment", "lam", "success", "pos_rms", "effort_l2", "objective"]
        ],
        out,
        workers,
        quiet,
    )


@study_app.command(
    "robustness",
    context_settings=EXTRA,
    epilog=epilog("rmp study robustness study.robustness.samples=200 study.robustness.seed=3"),
)
@user_errors
def study_robustness(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    workers: int = WORKERS,
    quiet: bool = QUIET,
) -> None:
    """Monte-Carlo over start offsets, mass/inertia errors, a constant force and measurement noise, per
    law."""
    from rmp.studies.robustness import robustness_study, robustness_tasks

    _study(
        ctx,
        "robustness",
        overrides,
        "euclidean",
        robustness_tasks,
        lambda cfgs, tasks, folder, mapper, tick: robustness_study(cfgs, tasks, mapper, tick),
        lambda o: o[Path("robustness_summary.csv")],
        out,
        workers,
        quiet,
    )


@study_app.command(
    "sensitivity",
    context_settings=EXTRA,
    epilog=epilog(
        "rmp study sensitivity study.sensitivity.samples=64 --out outputs/sens",
        "rmp study sensitivity study.sensitivity.method=sobol study.sensitivity.ranges.field.v0='[0.3,0.7]'",
    ),
)
@user_errors
def study_sensitivity(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    workers: int = WORKERS,
    executor: str = EXECUTOR,
    address: Optional[str] = ADDRESS,
    quiet: bool = QUIET,
) -> None:
    """The paired ablation at the samples of a seeded design over what the paper does not report
    (the fields' speed, centring, widths, gates; the second field); resumable."""
    from rmp.output import files
    from rmp.studies.sensitivity import sensitivity_study, sensitivity_tasks

    _study(
        ctx,
        "sensitivity",
        overrides,
        "preconditioned",
        sensitivity_tasks,
        sensitivity_study,
        lambda o: o[Path(files.SENSITIVITY_SUMMARY)][
            [
                "experiment",
                "gain_set",
                "lam",
                "measure",
                "share_better",
                "share_tie",
                "share_worse",
                "verdict",
            ]
        ],
        out,
        workers,
        quiet,
        executor,
        address,
    )


@app.command(
    context_settings=EXTRA,
    epilog=epilog("rmp compare experiment=inexact compare.lams='[1,3,10]' --out outputs/cmp"),
)
@user_errors
def compare(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    workers: int = WORKERS,
    quiet: bool = QUIET,
) -> None:
    """The paired ablation: the same gains with the preconditioner at each compare.lams and at lambda = 0."""
    from rmp.output import files
    from rmp.output.verdict import terminal_lines
    from rmp.studies import compare as cp

    def run(cfgs, work, folder, mapper, tick):
        tabs, _ = cp.run(cfgs, work, mapper, tick)
        settings = cp.context(cfgs)
        lines.extend(terminal_lines(tabs, settings, str(folder / files.COMPARE_MD)))
        return cp.outputs(tabs, settings)

    lines: list[str] = []
    _study(
        ctx,
        "compare",
        overrides,
        "preconditioned",
        cp.tasks,
        run,
        lambda o: "\n".join(lines),
        out,
        workers,
        quiet,
    )


@app.command(
    context_settings=EXTRA,
    epilog=epilog("rmp diagnose experiment=inexact diagnose.gains=own --out outputs/why"),
)
@user_errors
def diagnose(
    ctx: typer.Context,
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    quiet: bool = QUIET,
) -> None:
    """Frozen-time linearisation of the error dynamics along the reference, per law (Remark of Section IV)."""
    from rmp.output.plots import plot_folder
    from rmp.setup.compose import study_configs
    from rmp.studies.diagnose import diagnose_stage

    folder = output_folder(out, "diagnose")
    stage = diagnose_stage(study_configs(list(overrides or []), "preconditioned"))
    _finish(ctx, stage, folder, quiet, overrides or [])
    figures = plot_folder(folder)
    if not quiet:
        typer.echo(f"and {len(figures)} figures under {folder / 'figures'}")


@app.command(epilog=epilog("rmp erratum --out outputs/erratum", groups=False))
@user_errors
def erratum(
    ctx: typer.Context,
    out: Optional[Path] = typer.Option(
        None, "--out", parser=str, metavar="DIR", help="Also write DIR/data/erratum.csv"
    ),
) -> None:
    """Show the evidence of docs/erratum.md: printed vs corrected Lemma against Christoffel symbols."""
    from rmp.output import files
    from rmp.studies.erratum import erratum_table

    if out is not None:
        out = output_folder(out, "erratum")
    table = erratum_table()
    summary = table.groupby("lam")[[c for c in table.columns if c.endswith("rel_err")]].max()
    typer.echo("relative error of T against the Christoffel symbols of g_mu (200 points; worst of 3 fields):")
    typer.echo(summary.to_string(float_format=lambda v: f"{v:.2e}"))
    if out is not None:
        _write(ctx, out, {files.DATA / files.ERRATUM: table}, [])


@app.command(
    epilog=epilog(
        "rmp reproduce --out outputs/paper --workers 2",
        "rmp reproduce --hybrid --out outputs/paper3",
        groups=False,
    )
)
@user_errors
def reproduce(
    ctx: typer.Context,
    out: Path = typer.Option(Path("outputs/paper"), "--out", help="Output folder"),
    workers: int = typer.Option(2, "--workers", help="Worker processes"),
    hybrid: bool = typer.Option(
        False, "--hybrid", metavar="", help="Also sweep and fly the hybrid law, a third curve"
    ),
    quiet: bool = typer.Option(False, "--quiet", metavar="", help="Print less"),
) -> None:
    """Reproduce the paper: references, four sweeps, four runs, CSVs, figures, GIF, REPORT.md."""
    from rmp.studies.reproduce import run

    _check_workers(workers)
    output_folder(out, "reproduce")
    with _progress(quiet, "sweep runs") as tick:
        timings, verdict = run(
            out,
            workers,
            say=(lambda s: None) if quiet else (lambda s: typer.echo(f"stage: {s}", err=True)),
            tick=tick,
            hybrid=hybrid,
            command=command_line(ctx),
        )
    if not quiet:
        typer.echo("stage times:\n" + timings.table())
        typer.echo(f"wrote {out}/REPORT.md, {out}/manifest.json, {out}/data, {out}/figures")
        typer.echo("\n".join(verdict))


@app.command(epilog=epilog("rmp plot outputs/sim --log-errors", groups=False))
@user_errors
def plot(
    folder: Path = typer.Argument(..., help="A folder with data/*.csv (and sweep CSVs)"),
    log_errors: bool = typer.Option(False, "--log-errors", metavar="", help="Error panels on a log scale"),
    view3d: bool = typer.Option(False, "--3d", metavar="", help="Also each experiment's flights in 3-D"),
) -> None:
    """Draw the paper's figures for every law FOLDER/data holds (and sweep heatmaps) into FOLDER/figures."""
    from rmp.output import files
    from rmp.output.plots import plot_folder

    files.confine(folder)
    for path in plot_folder(folder, log_errors, view3d):
        typer.echo(str(path))


@app.command(epilog=epilog("rmp animate outputs/sim --experiment inexact --fps 20", groups=False))
@user_errors
def animate(
    folder: Path = typer.Argument(..., help="A folder with data/*.csv"),
    experiment: str = typer.Option("exact", "--experiment", help="exact | inexact"),
    fps: float = typer.Option(10.0, "--fps", help="Frames per second of simulated time"),
) -> None:
    """Write a GIF of the bodies flying the maze, one per law in FOLDER/data, into FOLDER/figures."""
    from rmp.output import files
    from rmp.output.animate import animate as make_gif

    files.confine(folder)
    if experiment not in ("exact", "inexact"):
        raise UserError(f"--experiment must be one of exact, inexact; got {experiment!r}")
    typer.echo(str(make_gif(folder, experiment, fps)))


@app.command(epilog=epilog("rmp verify outputs/paper", groups=False))
@user_errors
def verify(
    folder: Path = typer.Argument(Path("outputs/paper"), help="A folder written by rmp reproduce"),
) -> None:
    """Check a reproduction: the paper's CSV schema, figures, GIF, REPORT.md and manifest hashes."""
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
