# The preconditioned law, mu = lam X (Section IV-A, V-A).
name: preconditioned
form: section5        # section5: nu = u_f - T_{p'} e_v (the experiments) | full: eq. preconditioned-control-rewrite
                     # | se3: the same equation on SE(3), metric diag(J, I), X with a heading part (docs/se3.md)
lam: 1.0             # lambda >= 0; the paper fixes 1
tensor: exact        # exact | as_printed (docs/erratum.md)
omega_d: finite_difference   # finite_difference only: the chain rule is not derived for T
# rotation: 0.5      # form=se3 only: X's rotational part, rotation e1 x R^T d(p), turning b1 toward X [1/s] (unset: 0)
heading: paper       # paper: b1_d from e1 x b3 (Section IV) | yaw: b1_d from the reference's yaw psi_d, as Lee et al. (docs/trajectories.md)
max_misalignment: 45.0   # refuse X whose angle to the reference's velocity exceeds this along it [deg] (null: no check; docs/trajectories.md)
