# The hybrid law on the other-curve experiment: the preconditioned law's gains (the paper reports none).
kR: 20.0
kq: 5.75
kv: 10.0
kOmega: 7.525
