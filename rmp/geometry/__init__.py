"""Pure mathematics: the reward metric and its difference tensor (metric), SO(3) (so3), Taylor
jets (jets) and the frozen-time linearisation of the error dynamics (linearisation)."""

from rmp.geometry.metric import (
    TENSORS,
    F_lambda,
    F_lambda_prime,
    christoffel_difference,
    difference_tensor,
    reward_metric,
)

__all__ = [
    "TENSORS",
    "F_lambda",
    "F_lambda_prime",
    "christoffel_difference",
    "difference_tensor",
    "reward_metric",
]
