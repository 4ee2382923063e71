# Section V-B, the sweep's choice for the preconditioned law on the other curve.
kR: 20.0
kq: 5.75
kv: 10.0
kOmega: 7.525
