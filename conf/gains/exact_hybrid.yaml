# The hybrid law on the integral-curve experiment: the preconditioned law's gains (the paper reports none).
kR: 5.75
kq: 5.75
kv: 5.05
kOmega: 5.05
