# rmp diagnose: the frozen-time linearisation along the reference (docs/studies.md).
dt: 0.01          # sampling of the reference [s]
gains: same       # same: both laws with the preconditioned law's gains | own: each law its configured gains
tol: 0.01         # |change of the spectral abscissa| below this [1/s]: neither helps nor hurts
simulate: true    # also fly both laws and compare where each tracks better
