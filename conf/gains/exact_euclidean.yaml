# Section V-A, the sweep's choice for the Euclidean law on the integral curve.
kR: 5.75
kq: 5.75
kv: 7.525
kOmega: 2.575
