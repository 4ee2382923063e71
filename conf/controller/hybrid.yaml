# Section V-A's proposal: the Euclidean law until the tracking errors are small, then the
# preconditioned law (mu = lam X), with hysteresis so that it does not chatter (docs/studies.md).
name: hybrid
form: section5        # the preconditioned law's form once it is on (see preconditioned.yaml)
lam: 1.0
tensor: exact
omega_d: finite_difference
switch:
  q_on: 0.02         # on when ||e_q|| < q_on [m] and ||e_v|| < v_on [m/s] ...
  v_on: 0.05
  q_off: 0.05        # ... off again when ||e_q|| > q_off or ||e_v|| > v_off
  v_off: 0.15
  ramp: 0.25        # seconds to fade the preconditioner in or out (0: at once, which saturates the torque)
heading: paper       # paper: b1_d from e1 x b3 (Section IV) | yaw: b1_d from the reference's yaw psi_d, as Lee et al. (docs/trajectories.md)
max_misalignment: 45.0   # as preconditioned.yaml
