# Section V-B, the sweep's choice for the Euclidean law on the other curve.
kR: 15.25
kq: 5.75
kv: 7.525
kOmega: 5.05
