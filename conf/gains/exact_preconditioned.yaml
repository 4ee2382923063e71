# Section V-A, the sweep's choice for the preconditioned law on the integral curve.
kR: 5.75
kq: 5.75
kv: 5.05
kOmega: 5.05
