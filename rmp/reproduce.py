"""``rmp reproduce``: the paper's stages in order; stages not built yet say so."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

from omegaconf import DictConfig

from rmp.erratum import erratum_table
from rmp.experiments import reference_stage
from rmp.io import write_csv

NOT_BUILT = (
    "closed-loop runs with the paper's gains (Section V, issue 4)",
    "gain sweeps (Section V-A, issue 5)",
    "figures, animation, REPORT.md and manifest (issue 6)",
)


def run(cfg: DictConfig, out: Path) -> Iterator[str]:
    """Run the built stages of ``cfg`` into ``out``, yielding one progress line per stage."""
    path = write_csv(Path(out) / "data" / "erratum.csv", erratum_table())
    yield f"erratum evidence (docs/erratum.md): {path}"
    stage = reference_stage(cfg, out)
    tf = ", ".join(f"{r.reference} t_f = {r.t_f:.3f} s" for r in stage.summary.itertuples())
    yield f"references and vector field (Section V): {tf}"
    for stage in NOT_BUILT:
        yield f"not built yet: {stage}"
