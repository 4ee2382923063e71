# X built from the reference (docs/trajectories.md): the guiding field of a tube around it,
# X(p) = speed p_r'(s) - gain (p - p_r(s)), s the nearest point's parameter. With speed 1 and no
# shift the reference is an integral curve of X (the exact case); a flight that leaves the tube fails.
kind: tube
radius: null              # the tube's radius [m]; null: half the reference's reach; refused when not below the reach
gain: 2.0                 # attraction toward the curve [1/s]
speed: 1.0                # X = speed p_r' on the curve (not 1: the reference is not an integral curve)
shift: [0.0, 0.0, 0.0]    # the tube's curve is the reference moved by this [m] (not 0: the inexact case)
extend: 1.0               # an open reference continues along its Taylor polynomial this long at both ends [s]
