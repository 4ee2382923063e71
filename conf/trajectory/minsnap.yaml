# rotorpy.trajectories.MinSnap(points, v_avg, v_start, v_end): rotorpy's minimum-snap polynomials
# of degree 7 through the waypoints, its time allocation from v_avg (needs cvxopt, in rmp[rotorpy]).
kind: minsnap
points: [[0.0, 0.0, 1.0], [1.5, 0.5, 1.2], [3.0, 0.0, 1.0], [4.5, -0.5, 1.2]]   # [m]
v_avg: 1.0                # [m/s]
velocity: [[0.5, 0.0, 0.0], [0.5, 0.0, 0.0]]   # at the start and at the end [m/s]: a moving reference has a tube field
yaw: zero
knot_dt: 0.02             # [s]
