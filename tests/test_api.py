"""The Python API of the README: compose, fly, a DataFrame and a figure in four lines."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from rmp.errors import UserError
from tests.conftest import run_rmp


def test_four_lines_give_a_frame_and_the_papers_figure(tmp_path):
    from rmp import api

    flights = api.fly("experiment=inexact", "gains.kq=5", "sim.duration=1")
    frame = flights.to_pandas()
    fig = flights.plot()

    assert list(frame["law"].unique()) == ["euclidean", "preconditioned"] == flights.laws
    assert {"t", "q_x", "pos_err", "vel_err", "u_norm", "f", "tau_x", "r33"} <= set(frame.columns)
    ref = pd.read_csv(flights.save(tmp_path / "saved")[1])  # data/inexact_trajectory.csv
    for law, run in frame.groupby("law"):  # pos_err is |q - q_ref| where both are sampled
        on_grid = run[np.round(run["t"] / 0.002).astype(int) % 5 == 0]  # the reference's 0.01 s
        q_ref = ref.set_index(ref["t"].round(6)).loc[on_grid["t"].round(6), ["q_ref_x", "q_ref_y", "q_ref_z"]]
        gap = np.linalg.norm(on_grid[["q_x", "q_y", "q_z"]].to_numpy() - q_ref.to_numpy(), axis=1)
        np.testing.assert_allclose(on_grid["pos_err"], gap, rtol=1e-8, atol=1e-9)
    xy = fig.axes[0]
    assert {"Euclidean", "Precond."} <= {line.get_label() for line in xy.lines}
    assert list(flights.summary()["controller"]) == ["euclidean", "preconditioned"]
    record = json.loads((tmp_path / "saved" / "provenance.json").read_text())
    assert record["command"] == "rmp.api.fly experiment=inexact gains.kq=5 sim.duration=1"
    run_rmp(["plot", str(tmp_path / "saved")])  # the saved folder is a simulate folder


def test_the_api_and_the_command_line_fly_the_same_run(tmp_path):
    from rmp import api

    args = ["controller=euclidean", "sim.duration=0.5"]
    run_rmp(["simulate", "--quiet", "--out", str(tmp_path), *args])
    written = pd.read_csv(tmp_path / "data" / "exact_f10_u100_euclidean_errors_control.csv")
    flown = api.fly(*args).to_pandas()
    np.testing.assert_allclose(flown[written.columns].to_numpy(), written.to_numpy(), rtol=1e-9, atol=1e-12)
    assert api.config(*args).controller.name == "euclidean"


def test_bad_input_raises_the_command_lines_message():
    from rmp import api

    with pytest.raises(UserError, match="unknown key 'gains.kx'; keys under 'gains'"):
        api.fly("gains.kx=1")
