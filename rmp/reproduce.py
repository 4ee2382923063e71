"""``rmp reproduce``: the paper's stages in order; stages not built yet say so."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

from rmp.config import compose
from rmp.control import CONTROLLERS
from rmp.erratum import erratum_table
from rmp.experiments import simulate_stage, write_outputs
from rmp.io import write_csv

EXPERIMENTS = ("exact", "inexact")
NOT_BUILT = (
    "gain sweeps (Section V-A, issue 5)",
    "figures, animation, REPORT.md and manifest (issue 6)",
)


def run(out: Path) -> Iterator[str]:
    """Run the built stages into ``out``, yielding one progress line per stage."""
    path = write_csv(Path(out) / "data" / "erratum.csv", erratum_table())
    yield f"erratum evidence (docs/erratum.md): {path}"
    for experiment in EXPERIMENTS:
        cfgs = [compose([f"experiment={experiment}", f"controller={c}"]) for c in CONTROLLERS]
        stage = simulate_stage(cfgs)
        outputs = {rel: item for rel, item in stage.outputs.items() if rel.parent.name == "data"}
        outputs[Path(f"summary_{experiment}.json")] = stage.outputs[Path("summary.json")]
        outputs[Path(f"config_{experiment}.yaml")] = stage.outputs[Path("config.yaml")]
        write_outputs(out, outputs)
        runs = stage.printed["runs"]
        line = "; ".join(f"{r.controller} {r.status}, rms position error {r.pos_rms:.4f} m" for r in runs.itertuples())
        yield f"{experiment} experiment with the paper's gains (Section V): {line}"
    for stage in NOT_BUILT:
        yield f"not built yet: {stage}"
