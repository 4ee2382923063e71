"""What the paper reports. Its set-up is the packaged config tree (conf/: the body and its
limits, the maze, the references, and in conf/gains/ the gains its sweeps returned); what it
reports of its results, in words and as numbers, is here."""

from __future__ import annotations

from functools import lru_cache

from rmp.config.tree import config_dir
from rmp.config.yaml_files import read_yaml
from rmp.control.laws import GAIN_KEYS, PAPER_LAWS

EXPERIMENTS = ("exact", "inexact")  # Section V-A (an integral curve of X) and V-B (another curve)
PAPER_FRACTION = {  # the share of time in which the preconditioned law had the lower position error
    "exact": "about 2/3 (higher during the first third)",
    "inexact": "about 75 %, the Euclidean law better along the second corridor",
}
PAPER_SHARES = {"exact": (2 / 3, "about 2/3"), "inexact": (0.75, "about 75 %")}  # the same, as numbers


@lru_cache(maxsize=1)
def paper_gains() -> dict[tuple[str, str], tuple[float, float, float, float]]:
    """(experiment, law) -> (k_R, k_q, k_v, k_Omega) that the paper's sweeps returned (Sections
    V-A and V-B), read from conf/gains/{experiment}_{law}.yaml."""
    found = {}
    for e in EXPERIMENTS:
        for law in PAPER_LAWS:
            values = read_yaml(config_dir() / "gains" / f"{e}_{law}.yaml", "conf/gains")
            found[e, law] = tuple(float(values[k]) for k in GAIN_KEYS)
    return found
