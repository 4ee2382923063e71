# rotorpy.trajectories.TwoDLissajous(A, B, a, b, delta, x_offset, y_offset, height, yaw):
# x = A sin(a t + delta), y = B sin(b t) at a height. a = b with delta = pi/2 is an ellipse (delta = 0:
# a segment flown back and forth, at rest at its ends, which no tube fits); a != b crosses itself,
# and no field on R^3 has a self-crossing curve as an integral curve (field=tube refuses both).
kind: lissajous
A: 1.0
B: 0.8                    # the ellipse turns on a radius of B²/A = 0.64 m at its ends: the tube (0.3 m) fits
a: 1.0                    # [rad/s]
b: 1.0                    # [rad/s]
delta: 1.5707963267948966 # [rad]: pi/2, an ellipse
x_offset: 0.0             # [m]
y_offset: 0.0             # [m]
height: 1.0               # [m]
yaw: zero
duration: 12.566370614359172   # [s]: two whole periods (4 pi), so the curve closes and its tube wraps
knot_dt: 0.02             # [s]
