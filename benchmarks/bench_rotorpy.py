"""A flight on rotorpy's multirotor (plant=rotorpy), side by side in one run: with the sensors
rmp does not read left unread (what rmp flies), with rotorpy's IMU and motion capture read as
rotorpy.simulate reads them; the same vehicle in rmp's engines (plant=multirotor: numpy, jax for
one flight and per flight in a batch of 64 gain sets), and the ideal body's compiled flight.
Prints seconds, the ratios, whether the two rotorpy flights are the same flight, and how far
plant=multirotor's path lies from plant=rotorpy's.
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
    own = {
        e: Experiment.build(compose(["plant=multirotor", f"sim.engine={e}", *common]))
        for e in ("numpy", "jax")
    }
    batch = np.repeat(
        np.array(
            [
                [
                    own["jax"].gains.kR[0],
                    own["jax"].gains.kq[0],
                    own["jax"].gains.kv[0],
                    own["jax"].gains.kOmega[0],
                ]
            ]
        ),
        64,
        0,
    )
    batch[:, 0] *= np.linspace(0.5, 2.0, 64)
    for fly in (
        lambda: ideal.fly(record=True),
        lambda: own["jax"].fly(record=True),
        lambda: own["jax"].fly(batch, record=False),
    ):
        fly()  # compiled once
    unread, fast = best(lambda: vehicle.fly(record=True), a.repeat)
    unread_class = multirotor.Unread
    multirotor.Unread = Read
    try:
        read, slow = best(lambda: vehicle.fly(record=True), a.repeat)
    finally:
        multirotor.Unread = unread_class
    compiled, _ = best(lambda: ideal.fly(record=True), a.repeat)
    in_numpy, mine = best(lambda: own["numpy"].fly(record=True), a.repeat)
    in_jax, _ = best(lambda: own["jax"].fly(record=True), a.repeat)
    batched, _ = best(lambda: own["jax"].fly(batch, record=False), a.repeat)
    same = np.array_equal(fast.series.p, slow.series.p) and np.array_equal(fast.series.tau, slow.series.tau)
    gap = np.abs(mine.series.p - fast.series.p).max()
    print(f"{a.duration:g} s of the exact experiment, best of {a.repeat}")
    print(f"  plant=rotorpy, unread sensors (rmp)  {unread:8.2f} s")
    print(f"  plant=rotorpy, IMU and mocap read    {read:8.2f} s   ratio {read / unread:.2f}x")
    print(f"  plant=multirotor, numpy engine       {in_numpy:8.3f} s   ratio {unread / in_numpy:.0f}x to it")
    print(f"  plant=multirotor, jax engine         {in_jax:8.3f} s   ratio {unread / in_jax:.0f}x to it")
    print(
        f"  plant=multirotor, jax, 64 per batch  {batched / 64:8.4f} s   "
        f"ratio {64 * unread / batched:.0f}x to it"
    )
    print(f"  ideal body, compiled (jax)           {compiled:8.3f} s   ratio {unread / compiled:.0f}x to it")
    print(f"  the two rotorpy flights are the same flight: {same}")
    print(
        f"  plant=multirotor's path from plant=rotorpy's (RK45 at rtol {vehicle.cfg.plant.rtol:g}): "
        f"{gap:.2g} m"
    )


if __name__ == "__main__":
    main()
