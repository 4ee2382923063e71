# rmp tune: gains (and lambda) by gradient descent through the jax flight (docs/tune.md).
# Start: the config's gains; rmp tune --gains DIR/best_*.yaml starts from a sweep's best point.
lam: false             # also tune lambda (preconditioned and hybrid laws)
iterations: 25         # L-BFGS-B iterations at most
bounds:
  gains: [0.1, 100.0]  # every gain within [low, high]
  lam: [0.0, 10.0]
smooth:                # soft-max temperatures: max <= soft-max <= max + temperature * log(samples)
  peak: 1.0            # of ||u||^2 in the peak term [units of ||u||^2]
  position: 0.002      # of the settled position error [m]
  attitude: 0.002      # of the settled attitude error ||e_R|| [1]
  clearance: 0.002     # of the soft minimum distance to the walls [m]
penalty: 1000.0        # weight of the squared relative violations of the success test
objective: paper       # paper: ||u||^2_L2 + 1/4 max ||u||^2 (the sweep's) | tracking: plus tracking_weight * the integral of ||e_q||^2 (docs/tune.md)
tracking_weight: 10000.0   # [effort per m^2 s]: 1 cm of RMS error over a 9.4 s flight adds 9.4
