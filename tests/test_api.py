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


def test_the_objects_compose_the_config_the_command_line_does():
    from rmp import api
    from rmp.config.values import plain

    law = api.Controller("preconditioned", lam=2.0, form="full", heading="yaw", gains={"kq": 5.0})
    vehicle = api.Vehicle("hummingbird", params={"mass": 0.6}, wind=(1.0, 0.0, 0.0))
    built = api.Experiment("inexact", duration=0.5, engine="numpy", vehicle=vehicle).config(law)
    typed = api.config(  # the same experiment, spelt out as rmp simulate takes it
        "experiment=inexact", "sim.duration=0.5", "sim.engine=numpy", "plant=multirotor",
        "vehicle=hummingbird", "+vehicle.params.mass=0.6", "plant.wind=[1,0,0]",
        "controller=preconditioned", "controller.lam=2", "controller.form=full",
        "controller.heading=yaw", "gains.kq=5",
    )  # fmt: skip
    assert plain(built) == plain(typed)
    assert built.gains.kq == 5.0 and built.gains.kR == 20.0  # the others: the paper's (Section V-B)


def test_the_objects_fly_as_the_strings_do():
    from rmp import api

    objects = api.Experiment("exact", duration=0.3).fly(api.Controller("euclidean", gains={"kv": 3.0}))
    strings = api.fly("experiment=exact", "sim.duration=0.3", "controller=euclidean", "gains.kv=3")
    pd.testing.assert_frame_equal(objects.to_pandas(), strings.to_pandas())


@pytest.mark.parametrize(
    "make, fragment",
    [
        (
            lambda api: api.Experiment().config(api.Controller("lqr")),
            "allowed: euclidean, hybrid, preconditioned",
        ),
        (lambda api: api.Experiment().config(api.Controller(gains={"kr": 1.0})), "did you mean gains.kR?"),
        (lambda api: api.Experiment("other").config(), "experiment"),
        (lambda api: api.Experiment(vehicle=api.Vehicle(params={"mass": 1.0})).config(), "Vehicle('ideal')"),
        (lambda api: api.Experiment(duration="long").config(), "sim.duration"),
    ],
)
def test_bad_objects_raise_the_command_lines_message(make, fragment):
    from rmp import api

    with pytest.raises(UserError, match=fragment.replace("(", r"\(").replace(")", r"\)").replace("?", r"\?")):
        make(api)


def test_the_api_reference_is_built_from_the_docstrings_and_current():
    """docs/build_reference.py --check: docs/reference.md is what the numpydoc docstrings of
    rmp.api and rmp.geometry make, and none lacks its Parameters or Returns section."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    done = subprocess.run(
        [sys.executable, str(root / "docs" / "build_reference.py"), "--check"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert "#### `rmp.api.Experiment.fly`" in (root / "docs" / "reference.md").read_text()
