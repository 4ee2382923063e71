"""Property-based tests (hypothesis) of what comes from someone else: random overrides, YAML
documents as --config and --gains, CSV contents for plot, arguments of the Python API. Each
answer is exit 0 or 2; a 2 is one line on stderr with no traceback; nothing is written
outside --out (issue 22's contract, docs/reliability.md)."""

from __future__ import annotations

import string
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from rmp.cli import app

RUNS = settings(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
KEYS = [
    "gains.kq", "gains.kR", "controller.lam", "sim.duration", "sim.control_rate", "sim.substeps",
    "experiment.name", "reference.p0", "field.v0", "saturation.f_max", "sweep.grid.kq", "compare.lams",
    "study.sensitivity.samples", "hydra.run.dir", "gains", "controller", "field._target_", "a.b.c",
]  # fmt: skip
NUMBERS = st.one_of(
    st.integers(-(10**400), 10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["1e309", "-0"]),
)
TEXT = st.text(alphabet=string.printable, max_size=40)
VALUES = st.one_of(
    NUMBERS.map(str),
    TEXT,
    st.lists(NUMBERS.map(str), max_size=4).map(lambda v: "[" + ",".join(v) + "]"),
    st.sampled_from(["${gains.kR}", "${oc.decode:1}", "range(0,10,0)", "1,2", "null", "'", "[[[", "~"]),
)
OVERRIDE = st.one_of(
    st.tuples(st.sampled_from(KEYS), VALUES).map(lambda kv: f"{kv[0]}={kv[1]}"),
    st.tuples(st.sampled_from(["+", "~", "++"]), st.sampled_from(KEYS), VALUES).map(
        lambda t: f"{t[0]}{t[1]}={t[2]}"
    ),
    TEXT,
)


def _invoke(args, cwd: Path):
    """Run ``rmp ARGS`` in this process from ``cwd``; check the contract; return the result."""
    import os

    before = sorted(str(p) for p in cwd.rglob("*"))
    here = os.getcwd()
    os.chdir(cwd)
    try:
        result = CliRunner().invoke(app, [str(a) for a in args])
    finally:
        os.chdir(here)
    assert result.exit_code in (0, 2), (args, result.exit_code, result.output, result.exception)
    assert "Traceback" not in result.output, result.output
    if result.exit_code == 2:
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    out = cwd / "out"
    after = [p for p in sorted(str(p) for p in cwd.rglob("*")) if p not in before]
    assert all(Path(p).is_relative_to(out) for p in after), after  # nothing outside --out
    return result


@settings(RUNS, max_examples=100)
@given(st.lists(OVERRIDE, min_size=1, max_size=4))
def test_random_overrides_compose_or_are_one_line(tmp_path_factory, overrides):
    _invoke(["config", *overrides], tmp_path_factory.mktemp("cfg"))


SCALARS = st.one_of(st.none(), st.booleans(), NUMBERS, TEXT)
DOCUMENTS = st.recursive(
    SCALARS,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(TEXT, inner, max_size=4)),
    max_leaves=12,
)
GAINS = st.fixed_dictionaries(
    {k: st.one_of(st.floats(0, 30), NUMBERS, TEXT) for k in ("kR", "kq", "kv", "kOmega")},
    optional={"context": st.dictionaries(st.sampled_from(["experiment", "controller", "lam", "x"]), SCALARS)},
)


@settings(RUNS, max_examples=40)
@given(st.one_of(DOCUMENTS, GAINS), st.sampled_from(["--gains", "--config"]))
def test_random_yaml_documents_are_refused_in_one_line_or_fly(tmp_path_factory, document, option):
    cwd = tmp_path_factory.mktemp("yaml")
    path = cwd / "received.yaml"
    try:
        path.write_text(yaml.safe_dump(document))
    except (yaml.YAMLError, ValueError, OverflowError):
        path.write_text(str(document))
    _invoke(
        ["simulate", option, "received.yaml", "sim.engine=numpy", "sim.duration=0.02", "--out", "out"], cwd
    )


CSV = st.one_of(
    st.text(alphabet=string.printable, max_size=200),
    st.lists(st.lists(st.one_of(NUMBERS.map(str), TEXT), min_size=2, max_size=4), max_size=5).map(
        lambda rows: "t,q_x,q_y\n" + "\n".join(",".join(r) for r in rows)
    ),
)


@settings(RUNS, max_examples=40)
@given(
    CSV, st.sampled_from(["exact_f10_u100_euclidean_trajectory.csv", "trajectory.csv", "vector_field.csv"])
)
def test_random_csv_contents_are_plotted_or_refused_in_one_line(tmp_path_factory, text, name):
    cwd = tmp_path_factory.mktemp("csv")
    data = cwd / "out" / "data"
    data.mkdir(parents=True)
    (data / name).write_text(text)
    (data / "exact_f10_u100_euclidean_errors_control.csv").write_text(
        "t,pos_err,vel_err,u_norm,f\n0,1,1,1,1\n"
    )
    _invoke(["plot", "out"], cwd)


@settings(RUNS, max_examples=60)
@given(st.one_of(SCALARS, st.lists(SCALARS, max_size=3), st.dictionaries(TEXT, SCALARS, max_size=2)))
def test_the_api_refuses_random_arguments_with_a_user_error(value):
    from rmp import api
    from rmp.errors import UserError

    for call in (lambda: api.config(value), lambda: api.fly(value, "sim.duration=0.02", "sim.engine=numpy")):
        try:
            call()
        except UserError:
            pass
        except Exception as exc:  # noqa: BLE001 - the contract: a UserError or an answer
            pytest.fail(f"{type(exc).__name__}: {exc} for {value!r}")


def _numeric_keys() -> list[str]:
    """Every numeric key of the default config (lists as a whole), and some of the vehicles'
    parameters."""
    from rmp.config.checks import leaves
    from rmp.config.compose import compose
    from rmp.config.values import plain

    keys = [
        k
        for k, v in leaves(plain(compose([])))
        if isinstance(v, (int, float, list)) and not isinstance(v, bool)
    ]
    return keys + [f"+vehicle.params.{k}" for k in ("mass", "Ixx", "k_eta", "tau_m", "rotor_speed_max")]


EXTREMES = st.sampled_from(
    ["1e308", "-1e308", "1e-308", "-1", "0", "nan", "inf", "-inf", "7" * 400, "-" + "7" * 400]
)
NUMERIC = st.builds(
    lambda key, value, plant: [f"{key}={value}", *plant],  # a bare value for a list key is a list of it
    st.sampled_from(_numeric_keys()),
    EXTREMES,
    st.sampled_from([[], ["plant=multirotor"], ["plant=rotorpy", "vehicle=crazyflie"]]),
)


def _within(seconds: float, args, cwd: Path):
    """:func:`_invoke` that must answer within ``seconds``."""
    import time

    start = time.perf_counter()
    _invoke(args, cwd)
    assert time.perf_counter() - start < seconds, args


@settings(RUNS, max_examples=8)  # a composition each: the slow variant below flies more
@given(NUMERIC)
def test_every_numeric_key_at_its_extremes_composes_or_is_one_line(tmp_path_factory, overrides):
    _within(10, ["config", *overrides], tmp_path_factory.mktemp("num"))


@pytest.mark.slow
@settings(RUNS, max_examples=20)
@given(NUMERIC)
def test_every_numeric_key_at_its_extremes_flies_or_is_one_line(tmp_path_factory, overrides):
    args = ["simulate", *overrides, "sim.engine=numpy", "sim.duration=0.02", "--out", "out"]
    _within(10, args, tmp_path_factory.mktemp("fly"))
