"""The ``rmp`` command line: parse, compose configs, call library functions."""

from __future__ import annotations

import functools
import sys
from datetime import datetime
from pathlib import Path
from typing import Callable, List, Optional

import typer

from rmp import config as rconfig
from rmp.errors import UserError

app = typer.Typer(
    no_args_is_help=True,
    add_completion=False,
    help="Riemannian metric preconditioning: experiments of the paper, from config to figures.",
)

OVERRIDES = typer.Argument(None, help="Hydra overrides, e.g. controller=preconditioned gains.kq=5", show_default=False)
EXTRA = {"allow_extra_args": False, "ignore_unknown_options": True}
OUT = typer.Option(None, "--out", help="Output folder (default: new under outputs/)")
QUIET = typer.Option(False, "--quiet", help="Print nothing but errors")


def user_errors(fn: Callable) -> Callable:
    """Turn a UserError into one line on stderr and exit code 2, with no traceback."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except UserError as exc:
            typer.echo(f"rmp: error: {exc}", err=True)
            raise typer.Exit(2) from None

    return wrapper


@app.command(context_settings=EXTRA)
@user_errors
def config(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """Print the resolved config (like Hydra's --cfg job)."""
    typer.echo(rconfig.to_yaml(rconfig.compose(overrides or [])), nl=False)


def new_output_dir(command: str) -> Path:
    """A new folder outputs/{date}_{time}_{command}[_n] for a run without --out."""
    stamp = datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    base = Path("outputs") / f"{stamp}_{command}"
    path, n = base, 1
    while path.exists():
        path, n = base.with_name(f"{base.name}_{n}"), n + 1
    return path


def _table(frame) -> str:
    return frame.to_string(index=False, float_format=lambda v: f"{v:.4g}")


@app.command(context_settings=EXTRA)
@user_errors
def reference(
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    quiet: bool = QUIET,
) -> None:
    """Write both references, the quiver grid of X and config.yaml (Section V)."""
    from rmp.experiments import reference_stage

    stage = reference_stage(rconfig.compose(overrides or []))
    _finish(stage, out or new_output_dir("reference"), quiet)


def _finish(stage, out: Path, quiet: bool) -> None:
    from rmp.experiments import write_outputs

    files = write_outputs(out, stage.outputs)
    if not quiet:
        for title, frame in stage.printed.items():
            typer.echo(f"{title}:\n{_table(frame)}\n")
        typer.echo(f"wrote {len(files)} files under {out}")


@app.command(context_settings=EXTRA)
@user_errors
def simulate(
    overrides: Optional[List[str]] = OVERRIDES,
    out: Optional[Path] = OUT,
    quiet: bool = QUIET,
) -> None:
    """Fly the closed loop; with no controller= override, both laws (Section V)."""
    from rmp.control import CONTROLLERS
    from rmp.experiments import simulate_stage

    overrides = list(overrides or [])
    chosen = [o for o in overrides if o.split("=")[0].lstrip("+~") == "controller"]
    runs = [overrides] if chosen else [overrides + [f"controller={c}"] for c in CONTROLLERS]
    stage = simulate_stage([rconfig.compose(o) for o in runs])
    _finish(stage, out or new_output_dir("simulate"), quiet)


@app.command()
@user_errors
def erratum(
    out: Optional[Path] = typer.Option(None, "--out", help="Also write DIR/data/erratum.csv"),
) -> None:
    """Show the evidence of docs/erratum.md: printed vs corrected Lemma against Christoffel symbols."""
    from rmp.erratum import erratum_table
    from rmp.io import write_csv

    table = erratum_table()
    summary = table.groupby("lam")[[c for c in table.columns if c.endswith("rel_err")]].max()
    typer.echo("relative error of T against the Christoffel symbols of g_mu (200 points; worst of 3 fields):")
    typer.echo(summary.to_string(float_format=lambda v: f"{v:.2e}"))
    if out is not None:
        write_csv(out / "data" / "erratum.csv", table)


@app.command()
@user_errors
def reproduce(
    out: Path = typer.Option(Path("outputs/paper"), "--out", help="Output folder"),
    quiet: bool = typer.Option(False, "--quiet", help="Print less"),
) -> None:
    """Run every stage of the paper that is built so far, into DIR (default outputs/paper)."""
    from rmp.reproduce import run

    for line in run(out):
        if not quiet or line.startswith("not built"):
            typer.echo(line)


def main() -> None:
    """Console-script entry point."""
    sys.exit(app())
