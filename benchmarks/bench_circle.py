"""rotorpy's circle on the hummingbird from a start at rest with the identity attitude, side by
side in one run: rotorpy's SE3Control at its own gains (plant=rotorpy, plant.peer=own), rmp's
Euclidean law at those gains (conf/gains/se3control.yaml) with and without its feedforward of Omega_d on
rotorpy's multirotor, and rmp's preconditioned law with X the circle's tube field at lambda = 1
and 5 on the same vehicle in rmp's engine (plant=multirotor). Prints each flight's status, RMS
and largest position error and seconds, and rmp's RMS error over SE3Control's (docs/trajectories.md).
Usage: python benchmarks/bench_circle.py [--vehicle hummingbird|crazyflie]
"""

from __future__ import annotations

import argparse
import time

from rmp.config.compose import compose
from rmp.flights.experiment import Experiment

TASK = ["experiment=exact", "trajectory=circle", "field=tube", "controller.heading=yaw", "gains=se3control"]
TASK += ["experiment.initial.offset=[0,0,0]"]
TASK += ["experiment.initial.attitude=identity", "sim.engine=numpy"]


def flown(*overrides: str) -> tuple[str, float, float, float]:
    start = time.perf_counter()
    result = Experiment.build(compose([*TASK, *overrides])).fly(record=False)
    seconds = time.perf_counter() - start
    return (
        str(result.status[0]),
        float(result.metrics["pos_rms"][0]),
        float(result.metrics["pos_max"][0]),
        seconds,
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--vehicle", default="hummingbird")
    a = parser.parse_args()
    v = f"vehicle={a.vehicle}"
    rows = {
        "SE3Control, its gains (rotorpy)": flown(
            v, "plant=rotorpy", "plant.peer=own", "controller=euclidean"
        ),
        "rmp Euclidean (rotorpy)": flown(v, "plant=rotorpy", "controller=euclidean"),
        "rmp Euclidean, no Omega_d feedforward (rotorpy)": flown(
            v, "plant=rotorpy", "controller=euclidean", "controller.omega_d=none"
        ),
        "rmp Euclidean (multirotor)": flown(v, "plant=multirotor", "controller=euclidean"),
    }
    for lam in (1, 5):
        rows[f"rmp preconditioned, lambda = {lam} (multirotor)"] = flown(
            v, "plant=multirotor", "controller=preconditioned", f"controller.lam={lam}"
        )
    print(f"rotorpy's circle on the {a.vehicle}, start at rest with the identity attitude")
    print(f"{'flight':48s} {'status':10s} {'RMS [m]':>8s} {'max [m]':>8s} {'s':>6s}")
    for name, (status, rms, peak, seconds) in rows.items():
        print(f"{name:48s} {status:10s} {rms:8.4f} {peak:8.4f} {seconds:6.1f}")
    peer = rows["SE3Control, its gains (rotorpy)"][1]
    print(f"rmp Euclidean / SE3Control, RMS position error: {rows['rmp Euclidean (rotorpy)'][1] / peer:.2f}x")


if __name__ == "__main__":
    main()
