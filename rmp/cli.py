"""The ``rmp`` command line: parse options and overrides, call one function, print.

Every option is declared once (OPTIONS, ``typing.Annotated``); every command is a row of
COMMANDS (its options, examples and the function it calls); :func:`make_app` registers them
and a command for each study of rmp.studies.registry (or of the studies it is given).
"""

from __future__ import annotations

import functools
import inspect
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Callable, List, Optional

import typer

from rmp.config.tree import epilog
from rmp.errors import INTERRUPTED, RunError, UserError, check_interrupt, one_line

OVERRIDES_HELP = "Hydra overrides, e.g. controller=preconditioned gains.kq=5"


def rconfig():
    """rmp.config.compose, imported when a command composes (not for --version or --help)."""
    from rmp.config import compose

    return compose


def rsaved():
    """rmp.config.saved (configs and gains from files), imported when a command reads them."""
    from rmp.config import saved

    return saved


def _opt(kind, default, flag: str, help: str, **kw) -> tuple:
    """An option of OPTIONS: (its annotation, its default)."""
    return Annotated[kind, typer.Option(flag, help=help, **kw)], default


FLAG, OUT = {"metavar": ""}, {"parser": str, "metavar": "DIR"}
OPTIONS = {  # name: (annotation, default), each option of every command declared once
    "overrides": (
        Annotated[
            Optional[List[str]], typer.Argument(help=OVERRIDES_HELP, show_default=False, metavar="KEY=VALUE")
        ],
        None,
    ),
    "folder": (Annotated[Path, typer.Argument(help="A folder an rmp command wrote")], ...),
    "out": _opt(Optional[str], None, "--out", "Output folder (default: new under outputs/)", **OUT),
    "paper_out": _opt(str, "outputs/paper", "--out", "Output folder", **OUT),
    "erratum_out": _opt(Optional[str], None, "--out", "Also write DIR/data/erratum.csv", **OUT),
    "gains": _opt(Optional[Path], None, "--gains", "A gains file, e.g. a sweep's best_*.yaml: its gains, "
                  "experiment, law and lambda"),
    "config_file": _opt(Optional[Path], None, "--config", "Re-run saved configs: a config_*.yaml an output "
                        "folder holds, or the folder"),
    "workers": _opt(int, 2, "--workers", "Worker processes"),
    "executor": _opt(str, "local", "--executor", "local | dask"),
    "address": _opt(Optional[str], None, "--address", "Dask scheduler, e.g. tcp://HOST:8786"),
    "hybrid": _opt(bool, False, "--hybrid", "Also sweep and fly the hybrid law, a third curve", **FLAG),
    "section": _opt(Optional[str], None, "--section", "Print one section, e.g. gains"),
    "cfg": _opt(str, "job", "--cfg", "job (what Hydra's --cfg job prints; the only kind)"),
    "log_errors": _opt(bool, False, "--log-errors", "Also the error panels on a log scale (*_log.png)",
                       **FLAG),
    "view3d": _opt(bool, False, "--3d", "Also each experiment's flights in 3-D", **FLAG),
    "experiment": _opt(Optional[str], None, "--experiment", "exact | inexact (default: each the folder "
                       "holds)"),
    "fps": _opt(float, 10.0, "--fps", "Frames per second of simulated time"),
    "force": _opt(bool, False, "--force", "Write into a --out that holds other files", **FLAG),
    "quiet": _opt(bool, False, "--quiet", "Print nothing but errors and the output folder", **FLAG),
}  # fmt: skip
WRITES = ("out", "force", "quiet")
FLIES = ("overrides", "out", "workers", "executor", "address", "force", "quiet")


class _Flags:
    """Help that shows a flag as a flag: typer prints ``<bool>`` beside --help, --version and the
    completion flags, as if they took a value; here they show none."""

    def get_params(self, ctx):
        params = super().get_params(ctx)
        for param in params:
            if getattr(param, "is_flag", False) and param.metavar is None:
                param.metavar = ""
        return params


class FlagCommand(_Flags, typer.core.TyperCommand):
    pass


class FlagGroup(_Flags, typer.core.TyperGroup):
    pass


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"rmp {version('rmp')}")
        raise typer.Exit()


def _main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print rmp's version and exit")
    ] = False,
) -> None:
    """Riemannian metric preconditioning: experiments of the paper, from config to figures."""


def user_errors(fn: Callable) -> Callable:
    """A UserError (or the machine's OSError) is one line on stderr and exit code 2, a RunError
    exit 1, an interrupt exit 130; no traceback; the command's writes are confined to its
    folder, which it holds locked (rmp.output.files.hold), while it runs."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        from rmp.output import files

        try:
            result = fn(*args, **kwargs)
            check_interrupt()  # a signal whose KeyboardInterrupt a callback swallowed still ends the run
            return result
        except (UserError, RunError) as exc:
            typer.echo(f"rmp: error: {exc}", err=True)
            raise typer.Exit(2 if isinstance(exc, UserError) else 1) from None
        except KeyboardInterrupt:
            resumes = files.resumable()
            kept = "what finished is kept (the same command resumes it)" if resumes else "nothing was written"
            typer.echo(f"rmp: interrupted; {kept}", err=True)
            files.release()  # before an exit that skips the finally below
            _leave_abandoned_flights(130)
            raise typer.Exit(130) from None
        except OSError as exc:  # the machine's answer (no space, no permission), not a bug of the input's
            where = f"{exc.filename}: " if exc.filename else ""
            typer.echo(f"rmp: error: {where}{exc.strerror or one_line(exc)}", err=True)
            raise typer.Exit(2) from None
        finally:
            files.confine(None)
            files.release()

    return wrapper


def _leave_abandoned_flights(code: int) -> None:
    """Exit now, without the interpreter's shutdown, once jax is loaded: an interrupted flight
    or compilation may still run in XLA's threads (rmp.sim.compiled.interruptible), which the
    shutdown cannot unwind. Every file rmp writes is complete or absent already."""
    import os

    if "jax" in sys.modules:
        if "multiprocessing.util" in sys.modules:  # unlink the pools' semaphores ("leaked semaphore")
            sys.modules["multiprocessing.util"]._run_finalizers(0)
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


@dataclass
class Run:
    """One command's parsed options (each command gives the ones it takes), and what every
    command does with them: its folder, its workers, its notes, its writing and printing."""

    ctx: typer.Context
    overrides: Optional[List[str]] = None
    folder: Optional[Path] = None
    out: Optional[str] = None
    gains: Optional[Path] = None
    config_file: Optional[Path] = None
    workers: int = 2
    executor: str = "local"
    address: Optional[str] = None
    hybrid: bool = False
    section: Optional[str] = None
    cfg: str = "job"
    log_errors: bool = False
    view3d: bool = False
    experiment: Optional[str] = None
    fps: float = 10.0
    force: bool = False
    quiet: bool = False
    drawn: tuple = ()  # what draws and verifies the studies' folders (rmp.studies.registry)

    def __post_init__(self) -> None:
        from rmp.infra.executors import cores

        self.overrides = list(self.overrides or [])
        if self.executor == "local" and self.workers > cores():  # more would only wait for a core
            if getattr(self.ctx.get_parameter_source("workers"), "name", "") == "COMMANDLINE":
                given = str(self.workers)[:24]
                self.notes(
                    [f"--workers {given} is more than this machine's {cores()} cores: running {cores()}"]
                )
            self.workers = cores()

    def output_folder(self, command: str) -> Path:
        from rmp.output.files import output_folder

        return output_folder(self.out, command, self.force)

    def say(self, *lines: str) -> None:
        for line in lines if not self.quiet else ():
            typer.echo(line)

    def notes(self, notes: list[str]) -> None:
        for note in notes if not self.quiet else ():
            typer.echo(f"rmp: note: {note}", err=True)

    def mapper(self):
        from rmp.infra.executors import connect

        return connect(self.executor, self.workers, self.address)

    def finish(self, folder: Path, outputs: dict, overrides, printed=(), figures: bool = False) -> None:
        """Write ``outputs`` and provenance.json (command line, overrides, versions), draw the
        folder's figures when asked, print ``printed`` (units in the headers) and where it wrote."""
        from rmp.output import provenance
        from rmp.output.tables import write_outputs

        meta = provenance.output(outputs, command_line(self.ctx), list(overrides))
        written = write_outputs(folder, outputs | meta)
        if figures:
            from rmp.output.plots import plot_folder

            written += plot_folder(folder, studies=self.drawn)
        self.say(*printed)
        typer.echo(str(folder) if self.quiet else f"wrote {len(written)} files under {folder}")

    def stage(self, folder: Path, stage, overrides, figures: bool = False) -> None:
        """:meth:`finish` for a Stage (its outputs, printed tables and notes)."""
        from rmp.output.terminal import table

        printed = [table(frame, title) + "\n" for title, frame in stage.printed.items()] + list(stage.notes)
        self.finish(folder, stage.outputs, overrides, printed, figures)


def _config(run: Run) -> None:
    """Print the resolved config (like Hydra's --cfg job), or one section of it."""
    if run.cfg != "job":
        raise UserError(
            f"--cfg {run.cfg}: rmp prints the job's config only (--cfg job); Hydra's own is not rmp's"
        )
    typer.echo(rconfig().to_yaml(rconfig().compose(run.overrides), run.section), nl=False)


def _reference(run: Run) -> None:
    """Write both references, the quiver grid of X and config.yaml (Section V)."""
    from rmp.infra.runs import references

    folder = run.output_folder("reference")
    run.stage(folder, references(rconfig().compose(run.overrides)), run.overrides)


def _simulate(run: Run) -> None:
    """Fly the closed loop; with no controller= override, both laws (Section V)."""
    from rmp.infra.runs import simulate

    cfgs, overrides, notes = rsaved().simulate_configs(run.overrides, run.gains, run.config_file)
    run.notes(notes)
    run.stage(run.output_folder("simulate"), simulate(cfgs), overrides)


def _sweep(run: Run) -> None:
    """Sweep a gain grid (Section V-A) in parallel; resumable; writes the table and the best gains."""
    from rmp.infra import sweep
    from rmp.output.terminal import progress, table

    mapper = run.mapper()
    plan = sweep.plan(rconfig().compose_sweep(run.overrides))
    folder = run.output_folder("sweep")
    with progress(run.quiet, f"sweep {plan.cfg.experiment.name} {plan.cfg.controller.name}") as tick:
        say = lambda line: typer.echo(f"rmp: {line}", err=True)  # noqa: E731
        found = sweep.run(plan, folder, mapper, progress=tick, say=say)
    outputs, top = sweep.sweep_outputs(plan, found)
    title = f"best five of {int(found['success'].sum())} successful / {len(found)}"
    run.finish(
        folder, outputs, run.overrides, [table(top, title) if len(top) else f"{title}: none succeeded"]
    )


def _tune(run: Run) -> None:
    """Tune the gains (and lambda) by gradient descent through the flight, then judge every
    iterate by the sweep's strict success test (docs/tune.md)."""
    from rmp.output.terminal import progress
    from rmp.studies.tune import work as tune

    (cfg,), overrides, notes = rsaved().simulate_configs(run.overrides, run.gains, None, "preconditioned")
    run.notes(notes)
    folder = run.output_folder("tune")
    with progress(run.quiet, f"tune {cfg.experiment.name} {cfg.controller.name}") as tick:
        outputs, message = tune.tune(cfg, tick)
    run.finish(folder, outputs, overrides, [tune.terminal(outputs), message], figures=True)


def _study(study, run: Run) -> None:
    """Compose one config per experiment, plan and check the work before anything runs, fly it
    on local workers or Dask, write its outputs and figures, print its terminal text."""
    from rmp.output.tables import config_outputs
    from rmp.output.terminal import progress

    mapper = run.mapper()
    cfgs = rconfig().study_configs(run.overrides, study.controller, sets_plant=study.sets_plant)
    plan = study.plan(cfgs)
    folder = run.output_folder(study.command)
    with progress(run.quiet, study.command) as tick:
        outputs = study.run(cfgs, plan, folder, mapper, tick)
    outputs |= config_outputs(cfgs, ("experiment",))
    run.finish(folder, outputs, run.overrides, figures=True)
    run.say(study.terminal(cfgs, outputs, folder))  # last: a verdict ends the output


def _diagnose(run: Run) -> None:
    """Frozen-time linearisation of the error dynamics along the reference, per law (Remark of Section IV)."""
    from rmp.studies.diagnose.work import diagnose_stage

    folder = run.output_folder("diagnose")
    stage = diagnose_stage(rconfig().study_configs(run.overrides, "preconditioned"))
    run.stage(folder, stage, run.overrides, figures=True)


def _erratum(run: Run) -> None:
    """Show the evidence of docs/erratum.md: printed vs corrected Lemma against Christoffel symbols."""
    from rmp.output import files
    from rmp.studies.erratum import erratum_table

    folder = run.output_folder("erratum") if run.out is not None else None
    found = erratum_table()
    summary = found.groupby("lam")[[c for c in found.columns if c.endswith("rel_err")]].max()
    typer.echo("relative error of T against the Christoffel symbols of g_mu (200 points; worst of 3 fields):")
    typer.echo(summary.to_string(float_format=lambda v: f"{v:.2e}"))
    if folder is not None:
        from rmp.output import provenance
        from rmp.output.tables import write_outputs

        outputs = {files.DATA / files.ERRATUM: found}
        write_outputs(folder, outputs | provenance.output(outputs, command_line(run.ctx), []))


def _reproduce(run: Run) -> None:
    """Reproduce the paper: references, four sweeps, the paired ablation, the paper's CSVs, figures,
    GIF, REPORT.md; overrides change the set-up (the manifest records them)."""
    from rmp.infra.executors import connect
    from rmp.output.terminal import progress
    from rmp.reproduce import run as reproduce

    connect("local", run.workers)  # --workers checked before anything runs
    folder = run.output_folder("reproduce")
    announce = (lambda s: None) if run.quiet else (lambda s: typer.echo(f"stage: {s}", err=True))
    with progress(run.quiet, "the stage's runs") as tick:
        timings, verdict = reproduce(
            folder, run.workers, announce, tick, run.hybrid, command_line(run.ctx), run.overrides
        )
    run.say("stage times:\n" + timings.table(), f"wrote {folder}/REPORT.md, manifest.json, data/, figures/")
    typer.echo("\n".join(verdict) if not run.quiet else str(folder))


def _write_in(folder: Path, command: str) -> None:
    """Hold an existing ``folder`` that ``command`` draws into (not while another command
    writes it) and confine the command's writes to it."""
    from rmp.output import files

    if Path(folder).is_dir():
        files.hold(folder, command)
    files.confine(folder)


def _plot(run: Run) -> None:
    """Draw every figure FOLDER's files allow (runs, references, sweeps, studies) into FOLDER/figures."""
    from rmp.output.plots import plot_folder

    _write_in(run.folder, "plot")
    for path in plot_folder(run.folder, run.log_errors, run.view3d, studies=run.drawn):
        typer.echo(str(path))


def _animate(run: Run) -> None:
    """Write a GIF of the bodies flying the maze, one per law, for each experiment in FOLDER/data."""
    from rmp.output import files
    from rmp.output.animate import animate
    from rmp.output.plots import experiment_stems

    _write_in(run.folder, "animate")
    found = sorted({s.split("_")[0] for s in experiment_stems(Path(run.folder) / files.DATA)})
    if run.experiment is not None and run.experiment not in ("exact", "inexact"):
        raise UserError(f"--experiment must be one of exact, inexact; got {run.experiment!r}")
    for name in [run.experiment] if run.experiment else found or ["exact"]:
        typer.echo(str(animate(run.folder, name, run.fps)))


def _verify(run: Run) -> None:
    """Check a reproduction: its CSVs' schema, figures, every file's sha256, REPORT.md, the verdict."""
    from rmp.output.verify import verify_folder

    for line in verify_folder(run.folder, [d for d in run.drawn if hasattr(d, "command")]):
        typer.echo(line)


@dataclass(frozen=True)
class Command:
    """A command: its name (``study NAME`` under rmp study), the function it calls, its options
    (names of OPTIONS), its help examples and whether it takes overrides."""

    name: str
    call: Callable
    options: tuple[str, ...]
    examples: tuple[str, ...] = ()
    doc: Optional[str] = None
    folder_default: Optional[str] = None
    section: str = ""  # the config section it reads, listed in its --help

    def register(self, app: typer.Typer, study_app: typer.Typer, drawn: tuple) -> None:
        group, name = (
            (study_app, self.name.split()[1]) if self.name.startswith("study ") else (app, self.name)
        )
        takes = "overrides" in self.options
        settings = {"allow_extra_args": False, "ignore_unknown_options": True} if takes else {}
        examples = self.examples or EXAMPLES[self.name]
        group.command(
            name,
            cls=FlagCommand,
            context_settings=settings,
            epilog=epilog(*examples, groups=takes, section=self.section),
        )(self.typer(drawn))

    def typer(self, drawn: tuple) -> Callable:
        """The typer function: ctx and the options' parameters, as OPTIONS declares them."""
        kind = inspect.Parameter.POSITIONAL_OR_KEYWORD
        params = [inspect.Parameter("ctx", kind, annotation=typer.Context)]
        for option in self.options:
            annotation, default = OPTIONS[option]
            if option == "folder" and self.folder_default:
                default = Path(self.folder_default)
            name = {"paper_out": "out", "erratum_out": "out"}.get(option, option)
            params.append(inspect.Parameter(name, kind, annotation=annotation, default=default))
        call = self.call

        def command(ctx: typer.Context, **options) -> None:
            call(Run(ctx, **options, drawn=drawn))

        command.__signature__ = inspect.Signature(params)
        command.__annotations__ = {p.name: p.annotation for p in params}
        command.__doc__ = " ".join((self.doc or call.__doc__).split())
        command.__name__ = self.name.replace(" ", "_")
        return user_errors(command)


EXAMPLES = {
    "config": ("rmp config controller=preconditioned controller.lam=2",
               "rmp config --section gains experiment=inexact"),
    "reference": ("rmp reference --out outputs/ref reference.csv_dt=0.02",),
    "simulate": ("rmp simulate experiment=inexact controller=preconditioned gains.kq=5 --out outputs/sim",),
    "sweep": ("rmp sweep experiment=inexact controller=preconditioned --out outputs/sw",
              "rmp sweep sweep.grid.kq='1,5,9' sweep.grid.lam='range(0,5,0.5)' controller=preconditioned"),
    "tune": ("rmp tune --gains outputs/sw/best_inexact_preconditioned.yaml --out outputs/tuned",
             "rmp tune experiment=exact controller=preconditioned tune.lam=true tune.objective=tracking"),
    "diagnose": ("rmp diagnose experiment=inexact diagnose.gains=own --out outputs/why",),
    "erratum": ("rmp erratum --out outputs/erratum",),
    "reproduce": ("rmp reproduce --out outputs/paper --workers 2",
                  "rmp reproduce --hybrid --out outputs/paper3",
                  "rmp reproduce field.v0=0.6 --out outputs/paper_v06"),
    "plot": ("rmp plot outputs/sim --log-errors",),
    "animate": ("rmp animate outputs/sim --fps 20",),
    "verify": ("rmp verify outputs/paper",),
}  # fmt: skip
COMMANDS = (
    Command("config", _config, ("overrides", "section", "cfg")),
    Command("reference", _reference, ("overrides", *WRITES)),
    Command("simulate", _simulate, ("overrides", "out", "gains", "config_file", "force", "quiet")),
    Command("sweep", _sweep, FLIES, section="sweep"),
    Command("tune", _tune, ("overrides", "out", "gains", "force", "quiet"), section="tune"),
    Command("diagnose", _diagnose, ("overrides", *WRITES), section="diagnose"),
    Command("erratum", _erratum, ("erratum_out", "force")),
    Command("reproduce", _reproduce, ("overrides", "paper_out", "workers", "hybrid", "force", "quiet")),
    Command("plot", _plot, ("folder", "log_errors", "view3d")),
    Command("animate", _animate, ("folder", "experiment", "fps")),
    Command("verify", _verify, ("folder",), folder_default="outputs/paper"),
)


def make_app(studies: tuple | None = None, drawn: tuple | None = None) -> typer.Typer:
    """The ``rmp`` application: every command of COMMANDS and one for each of ``studies``;
    ``rmp plot`` and ``rmp verify`` know the studies of ``drawn`` (by default the registry's)."""
    if studies is None or drawn is None:
        from rmp.studies import registry

        studies, drawn = registry.STUDIES, registry.DRAWN
    app = typer.Typer(
        cls=FlagGroup,
        no_args_is_help=True,
        help="Riemannian metric preconditioning: experiments of the paper, from config to figures.",
    )
    app.callback()(_main)
    study_app = typer.Typer(
        cls=FlagGroup, no_args_is_help=True, help="Studies beyond the paper (docs/studies.md)."
    )
    app.add_typer(study_app, name="study")
    for command in COMMANDS:
        command.register(app, study_app, drawn)
    for study in studies:
        call = functools.partial(_study, study)
        Command(study.command, call, FLIES, study.examples, study.doc, section=study.section).register(
            app, study_app, drawn
        )
    return app


app = make_app()


def quiet_interrupts(unraisable) -> None:
    """sys.unraisablehook: an interrupt that lands in a callback the interpreter runs and ignores
    (jax's garbage-collection callback) prints nothing, since INTERRUPTED, set first, ends the
    run with its one line; anything else is reported as Python reports it."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt) and INTERRUPTED.is_set():
        return
    sys.__unraisablehook__(unraisable)


def main() -> None:
    """Console-script entry point. SIGTERM (what timeout, kill and batch schedulers send) and
    SIGHUP (a closed terminal) are handled like Ctrl-C: workers are ended, finished work kept.
    The cycle collector runs less often, and not at all over what a finished command leaves to
    the exit (docs/engine.md)."""
    import gc
    import signal

    from rmp.runtime import collect_less, quiet_numpy

    collect_less()
    quiet_numpy()

    def interrupted(_signum, _frame):
        INTERRUPTED.set()
        raise KeyboardInterrupt

    for hang_up in ("SIGTERM", "SIGHUP"):  # SIGHUP: the terminal closed
        if hasattr(signal, hang_up):
            signal.signal(getattr(signal, hang_up), interrupted)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, interrupted)
    sys.unraisablehook = quiet_interrupts
    try:
        sys.exit(app())
    finally:
        gc.freeze()  # the exit frees these objects without searching them for cycles (0.25 s)
