"""A flight on rotorpy's multirotor (plant=rotorpy), side by side in one run: with the sensors
rmp does not read left unread (what rmp flies), with rotorpy's IMU and motion capture read as
rotorpy.simulate reads them, and the ideal body's compiled flight of the same experiment.
Prints seconds, the ratios, and whether the two rotorpy flights are the same flight.
Usage: python benchmarks/bench_rotorpy.py [--duration 3] [--repeat 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rmp.config.compose import compose
from rmp.flights.experiment import Experiment
from rmp.sim import multirotor


class Read:
    """rotorpy's own IMU and motion capture in the place of the unread sensor."""

    with_artifacts = False

    def __init__(self):
        from rotorpy.sensors.external_mocap import MotionCapture
        from rotorpy.sensors.imu import Imu

        self.imu, self.mocap = Imu(), MotionCapture(500)

    def measurement(self, *args, **kwargs) -> dict:
        if "with_artifacts" in kwargs:
            return self.mocap.measurement(*args, **kwargs)
        return self.imu.measurement(*args, **kwargs)


def best(fly, repeat: int):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fly()
        times.append(time.perf_counter() - start)
    return min(times), result


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--repeat", type=int, default=2)
    a = parser.parse_args()
    common = ["controller=euclidean", "experiment.initial.attitude=heading", f"sim.duration={a.duration}"]
    vehicle = Experiment.build(compose(["plant=rotorpy", "sim.engine=numpy", *common]))
    ideal = Experiment.build(compose(["sim.engine=jax", *common]))
    ideal.fly(record=True)  # compiled once
    unread, fast = best(lambda: vehicle.fly(record=True), a.repeat)
    unread_class = multirotor.Unread
    multirotor.Unread = Read
    try:
        read, slow = best(lambda: vehicle.fly(record=True), a.repeat)
    finally:
        multirotor.Unread = unread_class
    compiled, _ = best(lambda: ideal.fly(record=True), a.repeat)
    same = np.array_equal(fast.series.p, slow.series.p) and np.array_equal(fast.series.tau, slow.series.tau)
    print(f"{a.duration:g} s of the exact experiment, best of {a.repeat}")
    print(f"  plant=rotorpy, unread sensors (rmp)  {unread:8.2f} s")
    print(f"  plant=rotorpy, IMU and mocap read    {read:8.2f} s   ratio {read / unread:.2f}x")
    print(f"  ideal body, compiled (jax)           {compiled:8.3f} s   ratio {unread / compiled:.0f}x to it")
    print(f"  the two rotorpy flights are the same flight: {same}")


if __name__ == "__main__":
    main()
