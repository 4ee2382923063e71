"""The number format of the figures' CSVs (docs/outputs.md): 10 significant digits, clean
time stamps, zeros written as 0, every field in pgfplots' number grammar; other tables exact."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from rmp.output import files
from tests.conftest import run_rmp

# pgfplots reads plain decimals and exponent forms (pgfmathfloatparsenumber); no nan, inf or hex.
PGF_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def _fields(path):
    lines = path.read_text().splitlines()
    return lines[0].split(","), [line.split(",") for line in lines[1:]]


def test_figure_csvs_round_to_ten_digits_and_write_zero_as_zero(tmp_path):
    k = np.arange(4688)
    frame = pd.DataFrame({"t": k * 0.002, "pos_err": np.pi * 10.0 ** -(k % 15), "vel_err": -2.99e-32 + 0 * k})
    path = files.write_csv(tmp_path / files.run_csv("exact_f10_u100", "euclidean", files.ERRORS), frame)
    _, rows = _fields(path)
    assert rows[9][0] == "0.018" and rows[0] == ["0", "3.141592654", "0"]
    for (t, err, zero), j in zip(rows, k):
        assert float(t) == round(j / 500, 12) and len(t) <= 6  # the sample time itself
        exact = np.pi * 10.0 ** -(j % 15)
        if exact < 1e-12:
            assert err == "0"
        else:  # 10 significant digits
            assert abs(float(err) / exact - 1) < 5e-10
            assert len(err.split("e")[0].lstrip("-").replace(".", "").lstrip("0")) <= 10
        assert zero == "0"
    other = files.write_csv(tmp_path / "sweep_exact_euclidean.csv", frame)
    np.testing.assert_array_equal(pd.read_csv(other).to_numpy(), frame.to_numpy())  # exact round trip


def test_figure_csvs_are_the_text_of_pandas_float_format(tmp_path):
    """rmp formats the floats itself (twice as fast): the bytes are pandas' own float_format's."""
    rng = np.random.default_rng(3)
    special = [np.nan, -0.0, 1e-13, -1e-13, np.inf, -np.inf, 1e300, 5e-324, 123456789012.5, 0.1, -2.5]
    frame = pd.DataFrame(
        {
            "t": np.r_[special, rng.standard_normal(200) * 10.0 ** rng.integers(-15, 15, 200)],
            "law": ["euclidean"] * 211,
            "k": np.arange(211),
            "half": rng.standard_normal(211).astype(np.float16),
        }
    )
    path = tmp_path / files.run_csv("exact_f10_u100", "euclidean", files.ERRORS)
    tidy = frame.assign(t=frame.t.mask(frame.t.abs() < files.FIGURE_ZERO, 0.0))
    expected = tidy.to_csv(index=False, lineterminator="\n", float_format=f"%.{files.FIGURE_DIGITS}g")
    assert files.csv_bytes(path, frame) == expected.encode()


def test_every_field_of_a_runs_figure_csvs_is_a_pgfplots_number(tmp_path):
    run_rmp(["simulate", "--quiet", "--out", str(tmp_path), "experiment=inexact", "sim.duration=1"])
    figure_csvs = [p for p in (tmp_path / "data").glob("*.csv") if files.is_figure_data(p)]
    assert len(figure_csvs) == 8  # 2 references, the quiver, the walls, 2 laws x 2 run files
    for path in figure_csvs:
        header, rows = _fields(path)
        assert all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) for name in header), path
        bad = [v for row in rows for v in row if not PGF_NUMBER.fullmatch(v)]
        assert not bad and all(len(row) == len(header) for row in rows), (path, bad[:3])


def test_a_header_of_control_characters_is_named_in_one_line(tmp_path):
    """A column name that is a form feed (found by the property test) is shown by its repr:
    the error stays one line."""
    from rmp.errors import UserError
    from rmp.output.files import read_table

    path = tmp_path / "bad.csv"
    path.write_text("\x0c\n1\n")
    with pytest.raises(UserError) as found:
        read_table(path, ("t",))
    assert len(str(found.value).splitlines()) == 1 and "'\\x0c'" in str(found.value)
