"""The fixture study's plan, run and terminal text."""

from __future__ import annotations

from pathlib import Path

import pandas as pd


def plan(cfgs):
    return [(cfg.experiment.name, cfg.sim.duration) for cfg in cfgs]


def study(cfgs, plan, out, mapper, progress=None):
    from tests.study_fixture import SPEEDS

    return {Path(SPEEDS): pd.DataFrame(plan, columns=["experiment", "duration"])}


def terminal(cfgs, outputs, folder: Path) -> str:
    return f"speeds of {len(cfgs)} experiments"
