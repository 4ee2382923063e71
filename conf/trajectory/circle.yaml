# rotorpy.trajectories.ThreeDCircularTraj(center, radius, freq, yaw): x = c + r cos(2 pi f t),
# y = c + r sin(2 pi f t) per axis (docs/trajectories.md). No maze: no walls to hit.
kind: circle
center: [0.0, 0.0, 1.0]   # [m]
radius: [1.0, 1.0, 0.0]   # per axis [m]
freq: [0.2, 0.2, 0.0]     # per axis [Hz]
yaw: zero                 # zero | sinusoid (rotorpy's yaw_bool) | forward (along the velocity)
duration: 10.0            # [s]
knot_dt: 0.02             # rotorpy's flat outputs sampled this often: Hermite polynomials of degree 9 between [s]
