"""A field of your own for rmp: follow the paper's three corridors at a set speed.

Use it with ``rmp simulate field=python field._target_=rmp.examples.maze_follower.corridors``
from the repository's root (see the README). Written with the array namespace of its input
(numpy, or jax.numpy under the jax engine), so both engines differentiate it exactly: the
jax engine by automatic differentiation (any jax.numpy function may be used), the numpy
engine by complex steps and Taylor jets (arithmetic and exp, sin, cos, tanh, sqrt only).
"""

from rmp.geometry.arrays import namespace


def corridors(x, y, z, speed=0.5, centring=2.0, sharpness=12.0):
    """(X_x, X_y, X_z): up corridor 1 (x = 1/2), left along corridor 2 (y = 1/4), up
    corridor 3 (x = -3/4), each pulling towards its centre line; smooth switches between."""
    xp = namespace(x)

    def step(u):
        return 0.5 * (1 + xp.tanh(sharpness * u))

    up1 = (-centring * (x - 0.5), speed + 0 * x)
    left = (-speed + 0 * x, -centring * (y - 0.25))
    up3 = (-centring * (x + 0.75), speed + 0 * x)
    in_1 = step(0.05 - y)  # before the first turn
    in_3 = step(-0.6 - x) * (1 - in_1)  # past the second turn
    in_2 = (1 - in_1) * (1 - in_3)
    return tuple(in_1 * a + in_2 * b + in_3 * c for a, b, c in zip(up1, left, up3)) + (0 * z,)
