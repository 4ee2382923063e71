# Lee et al.'s geometric tracking law: nu = u_f (eq. old-control-rewrite), Section V's "Euclidean".
name: euclidean
omega_d: finite_difference   # finite_difference | analytic (Lee's chain rule; Euclidean only) | autodiff (jax) | none (no feedforward, as rotorpy's SE3Control)
heading: paper       # paper: b1_d from e1 x b3 (Section IV) | yaw: b1_d from the reference's yaw psi_d, as Lee et al. (docs/trajectories.md)
