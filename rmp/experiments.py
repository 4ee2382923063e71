"""The stages of the experiment as functions of a composed config and an output folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig

from rmp.config import to_yaml
from rmp.io import write_csv, write_text
from rmp.settings import build_maze, build_reference, reference_options
from rmp.tables import compare_references, reference_frame, reference_summary, vector_field_frame

# The two experiments' reference CSVs, as the paper's figures name them.
REFERENCE_FILES = {"field": "trajectory.csv", "alt_field": "inexact_trajectory.csv"}


@dataclass(frozen=True)
class ReferenceStage:
    """What ``rmp reference`` computed: the tables it wrote and the printed summaries."""

    summary: pd.DataFrame
    comparison: pd.DataFrame
    files: tuple[Path, ...]


def reference_stage(cfg: DictConfig, out: Path) -> ReferenceStage:
    """Both references, the quiver grid of X and the resolved config, written under ``out``.

    Everything is computed (and validated) before the first file is written.
    """
    maze = build_maze(cfg)
    options = reference_options(cfg)
    curves = {name: build_reference(cfg, name, maze) for name in REFERENCE_FILES}
    tables, rows = {}, []
    for name, curve in curves.items():
        ref = curve.sample(curve.grid(options["csv_dt"]))
        tables[Path("data") / REFERENCE_FILES[name]] = reference_frame(ref)
        rows.append(reference_summary(name, curve, ref, maze))
    tables[Path("data") / "vector_field.csv"] = vector_field_frame(
        curves["field"].field, maze, options["quiver_step"], options["quiver_z"]
    )
    comparison = compare_references(curves["field"], curves["alt_field"], maze, options["csv_dt"])
    tables[Path("data") / "reference_comparison.csv"] = comparison
    files = tuple(write_csv(Path(out) / rel, frame) for rel, frame in tables.items())
    files += (write_text(Path(out) / "config.yaml", to_yaml(cfg)),)
    return ReferenceStage(pd.DataFrame(rows), comparison, files)
