# The preconditioned law, mu = lam X (Section IV-A, V-A).
name: preconditioned
law: section5        # section5: nu = u_f - T_{p'} e_v (the experiments) | full: eq. preconditioned-control-rewrite
lam: 1.0             # lambda >= 0; the paper fixes 1
tensor: exact        # exact | as_printed (docs/erratum.md)
omega_d: finite_difference   # finite_difference only: the chain rule is not derived for T
