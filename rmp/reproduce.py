"""``rmp reproduce``: the paper's stages in order; stages not built yet say so."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

from rmp.erratum import erratum_table
from rmp.io import write_csv

NOT_BUILT = (
    "references and vector field (Section V, issue 3)",
    "closed-loop runs with the paper's gains (Section V, issue 4)",
    "gain sweeps (Section V-A, issue 5)",
    "figures, animation, REPORT.md and manifest (issue 6)",
)


def run(out: Path) -> Iterator[str]:
    """Run the built stages into ``out``, yielding one progress line per stage."""
    path = write_csv(Path(out) / "data" / "erratum.csv", erratum_table())
    yield f"erratum evidence (docs/erratum.md): {path}"
    for stage in NOT_BUILT:
        yield f"not built yet: {stage}"
