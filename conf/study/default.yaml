# Studies beyond the paper (docs/studies.md). Axes in Hydra's sweep syntax.
lam:                  # rmp study lambda
  curve: range(0, 5.25, 0.25)    # lambda at each experiment's configured gains (0: the Euclidean law)
  joint: 0, 1, 2, 3, 4, 5        # lambda axis swept jointly with sweep.grid ('' skips the joint sweep)
  chunk_size: 11                 # lambdas per batched simulation along the curve at fixed gains
robustness:           # rmp study robustness: a Monte-Carlo over perturbations (docs/studies.md)
  samples: 100        # draws per experiment; each is flown on every side of the comparison (common random numbers)
  seed: 0             # sample j draws from numpy's default_rng([seed, j]) alone
  protocol: paired    # paired: each draw at lambda = 0 and at each of lams, the same gains (compare.gain_sets), judged with compare.band
                      # own_gains: each law of controllers at its own configured gains (mixes the gains and the preconditioner)
  lams: [1, 5, 10]    # protocol=paired: the preconditioner's lambdas, each against lambda = 0
  controllers: [euclidean, preconditioned]   # protocol=own_gains: any of euclidean, preconditioned, hybrid
  omega_d: [finite_difference]   # each law flown with each: finite_difference, autodiff (sim.engine=jax)
  offset_radius: 0.08 # start: q0 moved by a point uniform in a ball of this radius [m]
  mass: 0.2           # m / m_model uniform in [1 - mass, 1 + mass] (the thrust is f / ratio)
  inertia: 0.2        # each J_ii scaled by a factor uniform in [1 - inertia, 1 + inertia]
  force: 0.5          # constant world-frame disturbance: uniform direction, |d| uniform in [0, force] [m/s^2]
  noise:              # measurement noise, standard deviations, white at the control rate
    position: 0.0     # [m]  (docs/studies.md: position or velocity noise defeats the finite-difference Omega_d, not autodiff)
    velocity: 0.0     # [m/s]
    rates: 0.01       # [rad/s]
    attitude: 0.002   # [rad], R Exp(delta)
  chunk_size: 25      # samples per batched simulation; fixed, so results do not depend on --workers
sensitivity:          # rmp study sensitivity: the paired ablation under what the paper does not report
  samples: 16         # points of the design (a power of 2 for sobol)
  seed: 0
  method: lhs         # lhs (Latin hypercube) | sobol (scrambled)
  lams: [1, 5]        # the ablation's lambdas at each sample (and lambda = 0)
  engine: jax         # jax: the field's parameters are arguments and ...
  horizon_block: 1024 # ... the horizon is padded to a multiple of this, so the samples share a few programs (docs/engine.md)
  share: 0.9          # a claim holds over the design when at least this share of the samples says so (docs/studies.md)
  ranges:             # KEY: [low, high], sampled uniformly; any numeric config key (docs/studies.md)
    field:            # X, the metric's field and the exact reference's (Section V-A gives its shape, not these)
      v0: [0.35, 0.65]          # base speed [m/s]
      alpha: [0.0, 0.4]         # speed-up along the centre line
      gamma: [1.0, 4.0]         # centring gain [1/s]
      sigma: [0.2, 0.4]         # width of the corridor weights [m]
      gate_width: [0.04, 0.12]  # logistic gates [m]
    alt_field:        # the second field, the inexact experiment's reference (Section V-B does not give it)
      v0: [0.45, 0.75]
      alpha: [-0.6, -0.2]
      gamma: [2.0, 6.0]
geodesics:            # rmp study geodesics: where g_lambda-geodesics of X go (the remark after eq. g-lambda; docs/studies.md)
  lams: [0, 1, 3, 10, 30, 100, 300]   # lambda of g_lambda = g - lambda^2 X X^T / (1 + lambda^2 |X|^2)
  starts: 4           # reference.p0 and starts - 1 seeded points inside the maze
  seed: 0             # the starts and the planes of the initial velocities: numpy's default_rng(seed)
  margin: 0.1         # seeded starts at least this far from every wall, floor and ceiling [m]
  angles: [0, 10, 30, 60, 90]   # initial velocity: unit Euclidean speed at this angle to X(start) [deg]
  length: 1.5         # Euclidean arc length flown by each geodesic (or until it leaves the maze) [m]
  spacing: 0.01       # arc length between the points written to geodesic_paths.csv [m]
  rtol: 1.0e-11       # solve_ivp (DOP853) tolerances of the geodesic equation
  atol: 1.0e-12
stability:            # rmp study stability: finite-time Lyapunov exponents along the flight (docs/studies.md)
  lams: [1, 5, 10]    # the preconditioner's lambdas, each against lambda = 0 (the Euclidean law), the same gains (compare.gain_sets)
  window: 0.5         # the windows' length [s]: each window's exponent is the growth rate of the flight map's largest singular value over it
tasks:                # rmp study tasks: the paired ablation over many drawn tasks, and what predicts its answer (docs/studies.md)
  count: 40           # tasks; task j is drawn from numpy's default_rng([seed, j]) alone
  seed: 0
  families: [circle, lissajous, waypoints, maze]   # rotorpy's circle and ellipse, a spline through waypoints, the paper's maze curves
  lams: [2, 5]        # each against lambda = 0, at the same gains (the configured ones)
  duration: 6.0       # each flight [s]: one or two laps of a closed curve, the whole of an open one
  inexact_share: 0.5  # share of tasks whose X is built from a perturbed reference (the maze: experiment=inexact)
  shift: 0.5          # ... the tube's curve moved by up to this share of its radius, in a uniform direction
  speed_error: 0.3    # ... and X = s p_r' with s uniform in [1 - speed_error, 1 + speed_error]
  offset: 0.4         # the start: on the reference, moved by up to this share of the tube's radius (the maze: 0.05 m)
  holdout: 0.5        # share of tasks (the odd ones) the rule is not fitted on, and judged on
  measure: pos_rms    # the measure whose verdict the rule predicts (any of compare's measures)
  chunk_size: 4       # tasks per worker task; fixed, so results do not depend on --workers
  horizon_block: 1024 # the horizon padded to a multiple of this, so that tasks share compiled programs
