# Waypoints at times: the spline of degree 7 through them, which minimises the integral of the
# squared snap (de Boor, ch. XIII), zero acceleration and jerk at the ends (docs/trajectories.md).
kind: waypoints
times: [0.0, 2.0, 4.0, 6.0, 8.0]   # increasing [s]
points: [[0.0, 0.0, 1.0], [1.0, 0.6, 1.1], [2.0, 0.0, 1.2], [3.0, -0.6, 1.1], [4.0, 0.0, 1.0]]   # [m]
velocity: null            # [[start], [end]] [m/s]; null: each end leg's mean velocity (the reference moves from its start)
