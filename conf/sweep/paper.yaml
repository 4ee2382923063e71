# The gain sweep of Section V-A (docs/sweep.md). Axes in Hydra's sweep syntax; a key names a
# config path (gains.kq) or, when unique, its last part (kq, lam, f_max).
grid:
  kR: 1, 5.75, 10.5, 15.25, 20          # linspace(1, 20, 5)
  kq: 1, 5.75, 10.5, 15.25, 20          # linspace(1, 20, 5)
  kv: 0.1, 2.575, 5.05, 7.525, 10       # linspace(0.1, 10, 5)
  kOmega: 0.1, 2.575, 5.05, 7.525, 10   # linspace(0.1, 10, 5)
chunk_size: 64        # runs per batched simulation (625 = 9 x 64 + 49, the last padded to 64); fixed, so results do not depend on --workers
max_runs: 1000000     # refuse larger grids (the message gives the size and an estimate of the time)
effort: thrust_and_torque   # ||u||^2 = f^2 + ||tau||^2 | torque: ||tau||^2
success:              # "gains that successfully solve the tracking problem"
  final_tol: 0.05     # final position error [m]
  settle_time: 3.0    # from this time on ...
  settle_tol: 0.05    # ... the position error stays below this [m]
  settle_att_tol: 0.1 # ... and the attitude error ||e_R|| below this (Lee's e_R, |e_R| = sin(theta): 0.1 is about 5.7 degrees)
  body_radius: 0.05   # never closer than this to a wall [m]
