"""``rmp study peer``: rmp's Euclidean law beside rotorpy's own Lee et al. controller
(SE3Control) on rotorpy's vehicle (docs/vehicle.md)."""

from rmp.infra.study import Study, Table
from rmp.output.files import PEER, PEER_TRACES

STUDY = Study(
    package=__name__,
    tables=(Table(PEER_TRACES, ("t", "pos_err")), Table(PEER)),
    drawn=((PEER_TRACES, "peer"),),
    command="study peer",
    doc="rmp's Euclidean law beside rotorpy's own Lee et al. controller (SE3Control, its gains and "
    "rmp's matched) on rotorpy's vehicle, the same reference and start (docs/vehicle.md).",
    examples=("rmp study peer vehicle=crazyflie", "rmp study peer experiment=exact plant.wind='[1,0,0]'"),
    controller="euclidean",
    sets_plant=True,
)
