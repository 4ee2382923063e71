"""A config with keys changed (rmp.config.values.replaced): set directly where the value already
has its key's type, through OmegaConf's typed nodes otherwise; both give the same config."""

from __future__ import annotations

import pytest

from rmp.config import values as values_module
from rmp.config.compose import compose
from rmp.config.values import _converted, plain, replaced
from rmp.errors import UserError

TYPED = [  # set on the dataclasses
    {"sim.control_rate": 2000.0, "controller.tensor": "as_printed"},
    {"controller.lam": 2, "gains.kR": 5, "gains.kOmega": 0.5},  # ints for float keys
    {"sim.horizon_block": 1024, "sweep.success.settle_time": 3},
    {"sim.engine": "numpy", "controller.form": "full"},
    {"sim.duration": 1},
]
CONVERTED = [  # through OmegaConf
    {"controller.lam": "1.5"},  # a string for a float
    {"sim.horizon_block": 2.0},  # a grid's whole float for an integer key
    {"controller.rotation": None},
]


@pytest.mark.parametrize("values", TYPED + CONVERTED)
def test_replaced_gives_what_omegaconfs_nodes_give(values, monkeypatch):
    cfg = compose(["controller=preconditioned"])
    typed = _converted(cfg, values, True)
    if values in TYPED:  # and does not go through OmegaConf
        monkeypatch.setattr(values_module, "_converted", lambda *a: pytest.fail("converted by OmegaConf"))
    fast = replaced(cfg, values)
    assert plain(fast) == plain(typed)
    for key in values:
        section, _, name = key.rpartition(".")
        a, b = fast, typed
        for part in section.split("."):
            a, b = getattr(a, part), getattr(b, part)
        assert type(getattr(a, name)) is type(getattr(b, name)), key
    assert plain(cfg) == plain(compose(["controller=preconditioned"]))  # the original unchanged


@pytest.mark.parametrize(
    "values, words",
    [
        ({"controller.tensor": "printed"}, "controller.tensor"),
        ({"gains.kR": -1.0}, "gains.kR"),
        ({"sim.nope": 1.0}, "sim.nope"),
        ({"controller.lam": "many"}, "controller.lam"),
    ],
)
def test_replaced_refuses_what_a_composed_config_refuses(values, words):
    with pytest.raises(UserError, match=words.replace(".", r"\.")):
        replaced(compose(["controller=preconditioned"]), values)
