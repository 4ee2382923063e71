"""Cost of the closed-form difference tensor against the Christoffel-symbol check, side by side."""

from __future__ import annotations

import time

import numpy as np

from rmp.geometry.metric import christoffel_difference, difference_tensor
from rmp.studies.erratum import RandomField


def best_of(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    rng = np.random.default_rng(0)
    print(
        f"{'points':>8} {'exact [us/pt]':>14} {'printed [us/pt]':>16} {'christoffel [us/pt]':>20} "
        f"{'ratio':>7}"
    )
    for points in (1, 625, 100_000):
        field = RandomField.draw(rng, 3, 1.0)
        p, x, y = (rng.normal(size=(points, 3)) for _ in range(3))
        mu, dmu = field(p), field.jacobian(p)
        t_exact = best_of(lambda: difference_tensor(mu, dmu, x, y))
        t_printed = best_of(lambda: difference_tensor(mu, dmu, x, y, form="as_printed"))
        t_check = best_of(lambda: christoffel_difference(field.metric, p, x, y))
        us = 1e6 / points
        print(
            f"{points:>8} {t_exact * us:>14.3f} {t_printed * us:>16.3f} {t_check * us:>20.3f}"
            f" {t_check / t_exact:>6.1f}x"
        )


if __name__ == "__main__":
    main()
